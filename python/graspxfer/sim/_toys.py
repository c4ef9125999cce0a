"""The two toy families of the demo objects (toy_manipulator, toy_humanoid): their parameters,
template and mesh with taught grasps (used by graspxfer.sim.objects)."""

from __future__ import annotations

import numpy as np

from .meshes import (
    Mesh,
    _box,
    _cylinder,
    _merge,
    _pose,
    _rot,
    _sphere,
    _tube,
    _unit,
)
from .objects import (
    GRIPPER_CLEARANCE,
    _GraspPlan,
)


def _manipulator_params(rng: np.random.Generator) -> dict[str, float]:
    p = dict(
        base_radius=rng.uniform(0.025, 0.04),
        base_height=rng.uniform(0.012, 0.025),
        link_width=rng.uniform(0.014, 0.022),
        l1=rng.uniform(0.03, 0.05),
        l2=rng.uniform(0.05, 0.075),
        l3=rng.uniform(0.04, 0.06),
        w2=rng.uniform(0.8, 1.0),
        w3=rng.uniform(0.75, 0.95),
        flipped=0.0,
    )
    for _ in range(100):
        p.update(
            q1=rng.uniform(-np.pi, np.pi),
            q2=np.deg2rad(rng.uniform(-70, 70)),
            q3=np.deg2rad(rng.uniform(-120, 120)),
            q4=np.deg2rad(rng.uniform(-90, 90)),
        )
        if _manipulator_ok(p):
            return p
    p.update(q1=0.0, q2=0.4, q3=1.4, q4=0.5)
    return p


_MANIPULATOR_TEMPLATE = dict(
    base_radius=0.032,
    base_height=0.018,
    link_width=0.018,
    l1=0.04,
    l2=0.062,
    l3=0.05,
    w2=0.9,
    w3=0.85,
    q1=0.0,
    q2=np.deg2rad(25),
    q3=np.deg2rad(80),
    q4=np.deg2rad(30),
    flipped=0.0,
)


def _manipulator_frames(p: dict[str, float]) -> list[np.ndarray]:
    """Frames of link 1, 2, 3 and the end effector; each link runs along its local +z."""
    T1 = _pose(_rot([0, 0, 1], p["q1"]), [0, 0, p["base_height"]])
    T2 = T1 @ _pose(_rot([0, 1, 0], p["q2"]), [0, 0, p["l1"]])
    T3 = T2 @ _pose(_rot([0, 1, 0], p["q3"]), [0, 0, p["l2"]])
    T4 = T3 @ _pose(_rot([0, 1, 0], p["q4"]), [0, 0, p["l3"]])
    return [T1, T2, T3, T4]


def _manipulator_ok(p: dict[str, float]) -> bool:
    T1, T2, T3, T4 = _manipulator_frames(p)
    w = p["link_width"]
    k = np.linspace(0, 1, 8)[:, None]
    axis = lambda T, ln: T[:3, 3] + k * ln * T[:3, 2]  # noqa: E731
    link1 = axis(T1, p["l1"])
    far = np.vstack([axis(T3, p["l3"]), axis(T4, 0.025)])
    if np.min(np.vstack([axis(T2, p["l2"]), far])[:, 2]) < w:
        return False
    if np.min(np.linalg.norm(far[:, None] - link1[None], axis=-1)) < 1.5 * w:
        return False
    inside_base = (np.linalg.norm(far[:, :2], axis=1) < p["base_radius"] + w) & (far[:, 2] < p["base_height"] + w)
    allpts = np.vstack([link1, axis(T2, p["l2"]), far])
    return bool(not inside_base.any() and allpts[:, 2].max() < 0.23)


def _build_manipulator(p: dict[str, float], up: float) -> tuple[Mesh, list[_GraspPlan]]:
    rb, hb, w = p["base_radius"], p["base_height"], p["link_width"]
    frames = _manipulator_frames(p)
    widths = [w, w * p["w2"], w * p["w2"] * p["w3"]]
    lengths = [p["l1"], p["l2"], p["l3"]]
    parts = [
        _cylinder(rb, 0.0, hb, np.eye(4), k=28),
        _box([0.01, 0.012, 0.6 * hb], _pose(t=[rb, 0, 0.3 * hb + 0.001])),
        _cylinder(0.75 * w, hb - 0.001, hb + 0.006, np.eye(4)),
    ]
    to_y = _pose(_rot([1, 0, 0], -np.pi / 2))  # cylinder along the joint (local y) axis
    for i, (T, wi, li) in enumerate(zip(frames[:3], widths, lengths)):
        parts.append(_box([wi, wi, li + 0.002], T @ _pose(t=[0, 0, li / 2])))
        if i > 0:
            parts.append(_cylinder(0.65 * widths[i - 1], -0.65 * widths[i - 1], 0.65 * widths[i - 1], T @ to_y))
    T4, we = frames[3], widths[2]
    parts.append(_cylinder(0.6 * we, -0.6 * we, 0.6 * we, T4 @ to_y))
    parts.append(_box([1.4 * we, 0.8 * we, 0.008], T4 @ _pose(t=[0, 0, 0.004])))
    for sgn in (-1, 1):
        parts.append(_box([0.3 * we, 0.6 * we, 0.016], T4 @ _pose(t=[sgn * 0.55 * we, 0, 0.015])))
    ez = np.array([0.0, 0.0, 1.0])
    plans: list[_GraspPlan] = []
    for i, (T, wi, li) in enumerate(zip(frames[:3], widths, lengths)):
        centre = T[:3, :3] @ [0, 0, li / 2] + T[:3, 3]
        y, x = T[:3, 1], T[:3, 0]
        cands = [(centre, y, -up * ez), (centre, y, x), (centre, y, -x)]
        if i == 0:
            cands = [(centre, y, x), (centre, y, -x), (centre, T[:3, 0], y)]
        plans.append((f"link{i + 1}", ("link",), wi + 2 * GRIPPER_CLEARANCE, cands))
    return _merge(parts), plans


def _humanoid_params(rng: np.random.Generator) -> dict[str, float]:
    p = dict(
        scale=rng.uniform(0.72, 1.1),
        torso=rng.uniform(0.9, 1.1),
        width=rng.uniform(0.85, 1.15),
        depth=rng.uniform(0.9, 1.1),
        head=rng.uniform(0.9, 1.05),
        arm=rng.uniform(0.9, 1.1),
        leg=rng.uniform(0.9, 1.1),
        flipped=float(rng.random() < 0.3),
    )
    for side in ("l", "r"):
        p[f"{side}_abduct"] = np.deg2rad(rng.uniform(5, 110))
        p[f"{side}_lift"] = np.deg2rad(rng.uniform(0, 40))
        p[f"{side}_elbow"] = np.deg2rad(rng.uniform(0, 80))
        p[f"{side}_hip"] = np.deg2rad(rng.uniform(0, 35))
        p[f"{side}_flex"] = np.deg2rad(rng.uniform(0, 55))
        p[f"{side}_knee"] = rng.uniform(0, 1)  # fraction of the bend that keeps the foot up
    return p


_HUMANOID_TEMPLATE = dict(
    scale=0.95,
    torso=1.0,
    width=1.0,
    depth=1.0,
    head=1.0,
    arm=1.0,
    leg=1.0,
    flipped=0.0,
    l_abduct=np.deg2rad(40),
    r_abduct=np.deg2rad(40),
    l_lift=np.deg2rad(10),
    r_lift=np.deg2rad(10),
    l_elbow=np.deg2rad(20),
    r_elbow=np.deg2rad(20),
    l_hip=np.deg2rad(12),
    r_hip=np.deg2rad(12),
    l_flex=0.0,
    r_flex=0.0,
    l_knee=0.0,
    r_knee=0.0,
)


def _limb_plan(
    name: str, limb: str, start: np.ndarray, end: np.ndarray, direction: np.ndarray, radius: float, up: float
) -> _GraspPlan:
    """The humanoid's top grasp on a limb segment (a tube of `radius` from start to end along the
    unit `direction`): at its middle, closing across it level with the table, approaching down."""
    ez = np.array([0.0, 0.0, 1.0])
    return (
        name,
        (limb, "limb", "top"),
        2 * radius + 2 * GRIPPER_CLEARANCE,
        [(0.5 * (start + end), _unit(np.cross(direction, ez)), -up * ez)],
    )


def _build_humanoid(p: dict[str, float], up: float) -> tuple[Mesh, list[_GraspPlan]]:
    """A toy lying on its back (up = +1) or front (up = -1): head towards +x, left towards +y."""
    s = p["scale"]
    lt, wt, dt = 0.065 * s * p["torso"], 0.045 * s * p["width"], 0.028 * s * p["depth"]
    rh = 0.015 * s * p["head"]
    ra, la = 0.0065 * s, 0.038 * s * p["arm"]
    rl, ll = 0.0095 * s, 0.044 * s * p["leg"]
    zc = dt / 2
    ez = np.array([0.0, 0.0, 1.0])
    parts = [
        _box([lt, wt, dt], _pose(t=[0, 0, zc])),
        _box([0.4 * lt, 0.85 * wt, 0.9 * dt], _pose(t=[-0.62 * lt, 0, zc])),
        _cylinder(0.4 * rh, 0, 0.012 * s, _pose(_rot([0, 1, 0], np.pi / 2), [lt / 2 - 0.002, 0, zc])),
        _sphere(rh, [lt / 2 + 0.008 * s + rh, 0, zc]),
    ]
    plans: list[_GraspPlan] = [
        (
            "torso",
            ("torso", "top"),
            wt + 2 * GRIPPER_CLEARANCE,
            [(np.array([x, 0, zc]), np.array([0, 1.0, 0]), -up * ez) for x in (0.0, -0.3 * lt, 0.3 * lt)],
        ),
        (
            "head",
            ("head", "top"),
            2 * rh + 2 * GRIPPER_CLEARANCE,
            [(np.array([lt / 2 + 0.008 * s + rh, 0, zc]), np.array([0, 1.0, 0]), -up * ez)],
        ),
    ]
    for side, sy in (("l", 1.0), ("r", -1.0)):
        name = "left" if sy > 0 else "right"
        # Arm: abduction away from the body axis, a lift off the table, an elbow that raises the
        # forearm further (a lying toy's elbow bends away from the table).
        lift_dir = up * ez
        sh = np.array([0.38 * lt, sy * (wt / 2 + ra), zc])
        ab, lift = p[f"{side}_abduct"], p[f"{side}_lift"]
        u = np.array([-np.cos(ab) * np.cos(lift), sy * np.sin(ab) * np.cos(lift), up * np.sin(lift)])
        el = sh + la * u
        f = _rot(np.cross(u, lift_dir), p[f"{side}_elbow"]) @ u
        hand = el + 0.9 * la * f
        parts += [
            _tube(np.array([sh, el]), ra, k=12),
            _sphere(1.05 * ra, el, k=12),
            _tube(np.array([el, hand]), 0.9 * ra, k=12),
            _sphere(1.35 * ra, hand, k=12),
            _sphere(1.1 * ra, sh, k=12),
        ]
        plans.append(_limb_plan(f"{name}_upper_arm", "arm", sh, el, u, ra, up))
        # Leg: hip abduction, flexion off the table, a knee bend back towards the table that stops
        # before the ankle would go below a shin radius above it.
        hip = np.array([-0.72 * lt, sy * 0.24 * wt, zc])
        ha, fl = p[f"{side}_hip"], p[f"{side}_flex"]
        v = np.array([-np.cos(ha) * np.cos(fl), sy * np.sin(ha) * np.cos(fl), up * np.sin(fl)])
        knee = hip + ll * v
        bend_axis = _unit(np.cross(v, -lift_dir))
        table_z = 0.0 if up > 0 else dt
        reach = 0.0
        for kb in np.linspace(0, np.deg2rad(100), 21):
            ankle = knee + 0.95 * ll * (_rot(bend_axis, kb) @ v)
            if up * (ankle[2] - table_z) >= 0.85 * rl:
                reach = kb
        w = _rot(bend_axis, reach * p[f"{side}_knee"]) @ v
        ankle = knee + 0.95 * ll * w
        parts += [
            _tube(np.array([hip, knee]), rl, k=14),
            _sphere(1.02 * rl, knee, k=12),
            _tube(np.array([knee, ankle]), 0.85 * rl, k=12),
            _box([0.008 * s, 1.6 * rl, 2.4 * rl], _pose(_rot(ez, np.arctan2(w[1], w[0])), ankle + 0.003 * s * w)),
        ]
        plans.append(_limb_plan(f"{name}_thigh", "leg", hip, knee, v, rl, up))
    return _merge(parts), plans
