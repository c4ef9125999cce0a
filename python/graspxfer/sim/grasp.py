"""``simulate_grasp``: one grasp executed in physics (MuJoCo), from pre-grasp to shake.

Script (times at the default options):

1. settle (0.1 s): the gripper waits at the pre-grasp, opened for the grasp, ``backoff`` behind the
   grasp along its approach axis (nearer, down to ``min_backoff``, where an approach that rises
   onto the grasp would otherwise start below the table); the object settles on the table.
2. approach (0.4 s): straight along the approach axis to the grasp pose. If the gripper's boxes reach
   below the table, or the object is pushed more than ``push_tolerance`` (or turned more than 10
   degrees) before the fingers close, the outcome is ``"collision"``.
3. close (0.5 s): both fingers servo shut, their force limited to ``grip_force``; then 0.1 s of
   squeeze. Unless both pads touch the object the outcome is ``"missed"``.
4. lift (0.8 s) ``lift_height`` straight up, then hold (0.3 s). Unless the object rose with the
   gripper (by at least half of ``lift_height``) and both pads still touch it: ``"slipped"``.
5. shake (1/shake_frequency s per axis): the gripper turns by +-``shake_angle`` about each of
   ``shake_axes`` in turn (world x, world y, and with ``"approach"`` the grasp's approach axis,
   through the grasp centre); then, with ``jerk`` > 0, a vertical jerk (down by ``jerk`` and back up
   in ``jerk_time``); then holds 0.1 s. Unless both pads still touch the object and it moved less
   than ``drop_distance`` between the fingers: ``"dropped"``.

``SimOptions.strict()`` is the stricter protocol of issue 24: a 1 s hold after the lift, the shake
about world x, world y and the approach axis, and a 20 mm vertical jerk. ``friction_range`` and
``mass_range`` draw the friction and the object's mass anew for each run (``run(..., seed=k)``).
``SimResult.lifted`` says whether the object was still held after the lift and hold, apart from
``success`` (held after the shake as well).

Otherwise ``"success"``. Minimum-jerk profiles everywhere. Same inputs, same outcome (MuJoCo is
deterministic on one thread; the model is built the same way every time).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Optional

import numpy as np

from ._sim_options import _SHUT, OUTCOMES, SimOptions, SimResult, _pose
from .arm import ArmBodies
from .decompose import decompose
from .motion import _hold, _pose_from, _profile, _quat, _rotate, _steps, _translate

__all__ = ["OUTCOMES", "SimOptions", "SimResult", "Simulator", "simulate_grasp", "simulate_grasps"]

# ----------------------------------------------------------------------------------------------
# Input checks


def _mesh_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        v, f = mesh
    elif hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        v, f = mesh.vertices, mesh.faces
    else:
        raise ValueError(
            "mesh: expected an object with .vertices and .faces (graspxfer.io.Mesh, "
            "graspxfer.io.read_mesh) or a (vertices, faces) pair"
        )
    v = np.ascontiguousarray(v, dtype=float)
    f = np.ascontiguousarray(f, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4:
        raise ValueError(f"mesh.vertices: expected an (N >= 4, 3) array, got shape {v.shape}")
    if not np.isfinite(v).all():
        raise ValueError("mesh.vertices: not all finite (NaN or inf)")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) < 4:
        raise ValueError(f"mesh.faces: expected an (F >= 4, 3) array, got shape {f.shape}")
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError(f"mesh.faces: indices must lie in [0, {len(v)})")
    ext = v.max(axis=0) - v.min(axis=0)
    if ext.max() > 2.0:
        raise ValueError(f"mesh: {ext.max():.3g} m across; graspxfer works in metres (a mesh in mm? scale it by 0.001)")
    return v, f


def _mesh_volume(v: np.ndarray, f: np.ndarray, parts: list[np.ndarray]) -> float:
    """The closed mesh's volume; for a mesh that is not closed (scans) the pieces' total."""
    from .cell import _hull_mass_properties

    t = v[f]
    signed = float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)
    pieces = 0.0
    for p in parts:
        try:
            pieces += _hull_mass_properties(p)[0]
        except Exception:
            pass
    vol = abs(signed)
    # Open or inconsistent meshes give a meaningless signed volume: fall back to the pieces.
    if vol <= 1e-12 or vol > 1.05 * pieces:
        return pieces
    return vol


def _require_mujoco():
    try:
        import mujoco
    except ImportError as e:
        from . import MissingDependencyError

        raise MissingDependencyError(
            "graspxfer.sim needs MuJoCo: pip install 'graspxfer[sim]' (or pip install mujoco)"
        ) from e
    return mujoco


def _gripper_corners(gripper, opening: float) -> np.ndarray:
    """(24, 3) corners of palm and fingers in the gripper frame, opened to `opening`."""
    fw, ft, fl, tip = gripper.finger_width, gripper.finger_thickness, gripper.finger_length, gripper.finger_tip
    palm = np.asarray(gripper.palm_size, float)
    boxes = [
        (np.array([0.0, 0.0, tip - fl - 0.5 * palm[2]]), 0.5 * palm),
        (np.array([0.0, 0.5 * opening + 0.5 * ft, tip - 0.5 * fl]), 0.5 * np.array([fw, ft, fl])),
        (np.array([0.0, -0.5 * opening - 0.5 * ft, tip - 0.5 * fl]), 0.5 * np.array([fw, ft, fl])),
    ]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    return np.vstack([c + signs * h for c, h in boxes])


# ----------------------------------------------------------------------------------------------
# The simulator


class Simulator:
    """One object and one gripper in the cell; ``run`` simulates any number of grasps on it.

    Building the cell (decomposition from the cache, model compilation) happens once here, so a
    batch of grasps on one object pays it once. `parts`: the mesh's convex pieces when already
    known (e.g. a pile's, scaled), instead of decomposing it (``decomposition`` is then None).
    """

    def __init__(self, mesh, gripper=None, options: Optional[SimOptions] = None, parts: Optional[list] = None):
        self.mujoco = _require_mujoco()
        from .. import GripperModel
        from .cell import build_cell

        self.options = options or SimOptions()
        self.options.validate()
        self.gripper = gripper if gripper is not None else GripperModel()
        for name in ("max_opening", "finger_width", "finger_thickness", "finger_length"):
            v = float(getattr(self.gripper, name))
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"gripper.{name}: expected a finite number > 0, got {v!r}")
        v, f = _mesh_arrays(mesh)
        self.vertices, self.faces = v, f
        self.decomposition = None
        if parts is None:
            self.decomposition = decompose(
                v,
                f,
                self.options.decomposition,
                cache=self.options.cache_dir if self.options.cache_dir is not None else None,
            )
            parts = self.decomposition.parts
        volume = _mesh_volume(v, f, parts)
        self.arm = ArmBodies.make(self.options) if self.options.arm else None
        self.cell = build_cell(parts, volume, self.gripper, self.options, self.arm.links if self.arm else ())
        self.model = self.cell.model
        if self.arm is not None:
            self.arm.bind(self.mujoco, self.model, self.cell)
        self.data = self.mujoco.MjData(self.model)
        self.build_seconds = 0.0
        # What a run's draws (friction_range, mass_range) replace, kept to restore them.
        b = self.cell.object_body
        self._inertia = self.model.body_inertia[b].copy()
        self._friction_geoms = np.flatnonzero(np.isclose(self.model.geom_friction[:, 0], self.options.friction))

    # -- helpers over the current state --------------------------------------------------------

    def _object_pose(self) -> np.ndarray:
        a = self.cell.object_qpos
        return _pose_from(self.data.qpos[a : a + 3], self.data.qpos[a + 3 : a + 7])

    def _hand_pose(self) -> np.ndarray:
        a = self.cell.hand_qpos
        return _pose_from(self.data.qpos[a : a + 3], self.data.qpos[a + 3 : a + 7])

    def _com_in_hand(self) -> np.ndarray:
        T = np.linalg.inv(self._hand_pose()) @ self._object_pose()
        return T[:3, :3] @ self.cell.com + T[:3, 3]

    def _pads_touching(self) -> tuple[bool, bool]:
        d = self.data
        n = d.ncon
        if n == 0:
            return False, False
        g = np.asarray(d.contact.geom[:n])
        obj = np.isin(g, self.cell.object_geoms)
        touching = []
        for pad in self.cell.pad_geoms:
            hit = ((g[:, 0] == pad) & obj[:, 1]) | ((g[:, 1] == pad) & obj[:, 0])
            touching.append(bool(hit.any()))
        return touching[0], touching[1]

    def _set_target(self, T: np.ndarray) -> None:
        d, i = self.data, self.cell.mocap_id
        d.mocap_pos[i] = T[:3, 3]
        d.mocap_quat[i] = _quat(T[:3, :3])

    def _run(self, traj: tuple[np.ndarray, np.ndarray], ctrl, phase: str = "") -> None:
        """Steps along a hand-target trajectory (positions (n, 3), quaternions (n, 4)); ctrl: the
        finger servo targets, one value or (n,) per step. With the arm, its links follow the target
        every options.arm_period and their contacts are recorded under `phase`."""
        m, d, i, step = self.model, self.data, self.cell.mocap_id, self.mujoco.mj_step
        pos, quat = traj
        c = np.broadcast_to(np.asarray(ctrl, float), (len(pos),))
        every = max(1, int(round(self.options.arm_period / m.opt.timestep))) if self.arm is not None else 0
        for k in range(len(pos)):
            d.mocap_pos[i] = pos[k]
            d.mocap_quat[i] = quat[k]
            d.ctrl[0] = d.ctrl[1] = c[k]
            if every and k % every == 0:
                self.arm.follow(d, _pose_from(pos[k], quat[k]), phase)
            step(m, d)
            if every and k % every == 0:
                self.arm.contacts(d, phase)

    def _backoff(self, T_wg: np.ndarray, opening: float) -> float:
        """The pre-grasp distance: ``backoff``, unless the approach rises towards the grasp (comes
        from below its height) so far that the gripper would start below the table; then the
        farthest pre-grasp along the same axis that keeps every gripper box above the table (within
        ``table_tolerance``), but not nearer than ``min_backoff``: a robot starts its straight
        approach from a pre-grasp above the table, not from inside it."""
        o = self.options
        rise = float(T_wg[2, 2])  # world z of the approach axis: > 0 when the gripper moves up onto the grasp
        if not o.table or rise <= 1e-9:
            return o.backoff
        z = _gripper_corners(self.gripper, opening) @ T_wg[:3, :3].T[:, 2] + T_wg[2, 3]
        room = (float(z.min()) + 0.5 * o.table_tolerance) / rise  # half the tolerance: clear of the check below
        return float(min(o.backoff, max(room, min(o.min_backoff, o.backoff))))

    # -- one grasp -----------------------------------------------------------------------------

    def _draw(self, seed: Optional[int]) -> tuple[float, float]:
        """Sets this run's friction and object mass (drawn when the options give ranges); returns them."""
        o, m, c = self.options, self.model, self.cell
        if seed is not None and (not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed: expected None or an integer >= 0, got {seed!r}")
        rng = np.random.default_rng(o.random_seed if seed is None else int(seed))
        friction = float(o.friction) if o.friction_range is None else float(rng.uniform(*o.friction_range))
        scale = 1.0 if o.mass_range is None else float(rng.uniform(*o.mass_range))
        if o.friction_range is not None:
            m.geom_friction[self._friction_geoms, 0] = friction
        if o.mass_range is not None:
            m.body_mass[c.object_body] = c.mass * scale
            m.body_inertia[c.object_body] = self._inertia * scale
            self.mujoco.mj_setConst(m, self.data)  # the subtree masses and the like follow
        return friction, c.mass * scale

    def run(
        self, T_world_object, T_world_grasp, width: float, *, recorder=None, seed: Optional[int] = None
    ) -> SimResult:
        """Simulates one grasp: the object at T_world_object, the gripper's grasp frame at
        T_world_grasp, the fingers opened for `width` (m; the opening is GripperModel.opening(width),
        so a width beyond max_opening is tried at max_opening).
        `recorder`, when given, is called as recorder(phase_name, data) at the end of each phase.
        `seed` draws this run's friction and mass when the options give ranges (None: options.random_seed)."""
        T_wo = _pose(T_world_object, "T_world_object")
        T_wg = _pose(T_world_grasp, "T_world_grasp")
        try:
            width = float(width)
        except (TypeError, ValueError):
            raise ValueError(f"width: expected a number, got {width!r}") from None
        if not (np.isfinite(width) and width > 0):
            raise ValueError(f"width: expected a finite number > 0, got {width!r}")
        t = self._start(T_wo, T_wg, width, recorder, seed)
        for phase in (self._approach, self._close, self._lift):
            r = phase(t)
            if r is not None:
                return r
        return self._shake(t)

    def _start(self, T_wo: np.ndarray, T_wg: np.ndarray, width: float, recorder, seed: Optional[int]) -> _Trial:
        """Resets the cell for a run: the draws, the object at T_wo, the opened gripper at the pre-grasp."""
        o, m, d, c = self.options, self.model, self.data, self.cell
        mj = self.mujoco
        t0, c0 = time.perf_counter(), time.process_time()
        mj.mj_resetData(m, d)
        friction, mass = self._draw(seed)
        opening = float(self.gripper.opening(width))
        half = 0.5 * opening
        a = c.object_qpos
        d.qpos[a : a + 3] = T_wo[:3, 3]
        d.qpos[a + 3 : a + 7] = _quat(T_wo[:3, :3])
        backoff = self._backoff(T_wg, opening)
        back = np.eye(4)
        back[2, 3] = -backoff
        T_pre = T_wg @ back
        h = c.hand_qpos
        d.qpos[h : h + 3] = T_pre[:3, 3]
        d.qpos[h + 3 : h + 7] = _quat(T_pre[:3, :3])
        for j in c.finger_joints:
            d.qpos[j] = half
        d.ctrl[:] = half
        self._set_target(T_pre)
        gravity = np.array([0.0, 0.0, -o.gravity])
        if not o.table:
            m.opt.gravity[:] = 0.0
        else:
            m.opt.gravity[:] = gravity
        mj.mj_forward(m, d)
        t = _Trial(self, recorder, t0, c0, friction, mass, gravity)
        t.T_wg, t.opening, t.half, t.backoff, t.T_pre = T_wg, opening, half, backoff, T_pre
        return t

    def _approach(self, t: _Trial) -> Optional[SimResult]:
        """1. settle, 2. approach: the ``"collision"`` result, or None when the gripper reached the grasp."""
        o, c = self.options, self.cell
        T_wg, backoff, half, T_pre = t.T_wg, t.backoff, t.half, t.T_pre
        corners_pre = _gripper_corners(self.gripper, t.opening)
        if o.table:
            for s in (0.0, 0.25, 0.5, 0.75, 1.0):
                T = T_wg @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -backoff * (1 - s)], [0, 0, 0, 1.0]])
                z = corners_pre @ T[:3, :3].T[:, 2] + T[2, 3]
                if z.min() < -o.table_tolerance:
                    t.mark("approach")
                    return t.result(
                        "collision",
                        f"the gripper reaches {1e3 * -z.min():.1f} mm into the table "
                        f"{'at the grasp' if s == 1.0 else 'on the approach'}",
                    )
        n = t.steps
        approach_dir = T_wg[:3, 2]
        if self.arm is not None:
            self.arm.reset(self.data, T_pre)
        self._run(_hold(T_pre, n(o.durations["settle"])), half, "settle")
        T_settled = self._object_pose()
        t.mark("settle")
        k = n(o.durations["approach"])
        self._run(_translate(T_pre, approach_dir, backoff * _profile(k)), half, "approach")
        t.mark("approach")
        T_now = self._object_pose()
        push = float(
            np.linalg.norm(T_now[:3, :3] @ c.com + T_now[:3, 3] - T_settled[:3, :3] @ c.com - T_settled[:3, 3])
        )
        turn = float(np.degrees(np.arccos(np.clip((np.trace(T_settled[:3, :3].T @ T_now[:3, :3]) - 1) / 2, -1, 1))))
        if push > o.push_tolerance or turn > 10.0:
            return t.result(
                "collision",
                f"the gripper pushed the object {1e3 * push:.1f} mm (turned {turn:.1f} deg) on the approach",
                push=push,
            )
        t.push = push
        return None

    def _close(self, t: _Trial) -> Optional[SimResult]:
        """3. close and squeeze: the ``"missed"`` result, or None when both pads touch the object."""
        o, m, d, c = self.options, self.model, self.data, self.cell
        T_wg, half, push, n = t.T_wg, t.half, t.push, t.steps
        k = n(o.durations["close"])
        self._run(_hold(T_wg, k), half + (_SHUT - half) * _profile(k), "close")
        self._run(_hold(T_wg, n(o.durations["squeeze"])), _SHUT, "close")
        t.mark("close")
        opening_now = max(0.0, float(d.qpos[c.finger_joints[0]] + d.qpos[c.finger_joints[1]]))
        pos_touch, neg_touch = self._pads_touching()
        if not (pos_touch and neg_touch):
            which = "neither pad" if not (pos_touch or neg_touch) else "only one pad"
            return t.result(
                "missed",
                f"the fingers closed to {1e3 * opening_now:.1f} mm with {which} on the object",
                opening=opening_now,
                push=push,
            )
        if not o.table:
            m.opt.gravity[:] = t.gravity
        t.opening_now = opening_now
        t.p_squeeze = self._com_in_hand()
        t.z0 = float(self._object_pose()[:3, :3].dot(c.com)[2] + self._object_pose()[2, 3])
        return None

    def _com_z(self) -> float:
        """The world height of the object's centre of mass."""
        T = self._object_pose()
        return float((T[:3, :3] @ self.cell.com + T[:3, 3])[2])

    def _lift(self, t: _Trial) -> Optional[SimResult]:
        """4. lift and hold: the ``"slipped"`` result, or None when the object rose with the gripper."""
        o, n = self.options, t.steps
        T_wg = t.T_wg
        k = n(o.durations["lift"])
        self._run(_translate(T_wg, np.array([0.0, 0.0, 1.0]), o.lift_height * _profile(k)), _SHUT, "lift")
        T_top = T_wg.copy()
        T_top[2, 3] += o.lift_height
        self._run(_hold(T_top, n(o.durations["hold"])), _SHUT, "lift")
        t.mark("lift")
        rise = self._com_z() - t.z0
        slip_lift = float(np.linalg.norm(self._com_in_hand() - t.p_squeeze))
        pos_touch, neg_touch = self._pads_touching()
        if rise < 0.5 * o.lift_height or not (pos_touch and neg_touch):
            return t.result(
                "slipped",
                f"the object rose {1e3 * rise:.0f} mm of the gripper's {1e3 * o.lift_height:.0f} mm "
                f"(moved {1e3 * slip_lift:.0f} mm between the fingers)",
                lift_height=rise,
                slip=slip_lift,
                slip_lift=slip_lift,
                opening=t.opening_now,
                push=t.push,
            )
        t.T_top, t.slip_lift = T_top, slip_lift
        return None

    def _shake(self, t: _Trial) -> SimResult:
        """5. shake about each axis through the grasp centre, then the vertical jerk: ``"dropped"`` or ``"success"``."""
        o, n = self.options, t.steps
        T_top = t.T_top
        k = n(1.0 / o.shake_frequency)
        angles = o.shake_angle * np.sin(2 * np.pi * np.arange(1, k + 1) / k)
        axes = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "approach": T_top[:3, 2]}
        for name in o.shake_axes:
            self._run(_rotate(T_top, axes[name], angles), _SHUT)
        if o.jerk > 0:
            k = n(0.5 * o.jerk_time)
            down = np.array([0.0, 0.0, -1.0])
            self._run(_translate(T_top, down, o.jerk * _profile(k)), _SHUT)
            T_low = T_top.copy()
            T_low[2, 3] -= o.jerk
            self._run(_translate(T_low, -down, o.jerk * _profile(k)), _SHUT)
        self._run(_hold(T_top, n(o.durations["rest"])), _SHUT)
        t.mark("shake")
        slip = float(np.linalg.norm(self._com_in_hand() - t.p_squeeze))
        rise = self._com_z() - t.z0
        pos_touch, neg_touch = self._pads_touching()
        if not (pos_touch and neg_touch) or slip > o.drop_distance or rise < 0.5 * o.lift_height:
            outcome = "dropped"
            message = (
                f"the object {'left the fingers' if not (pos_touch and neg_touch) else 'moved'} "
                f"during the shake{' and jerk' if o.jerk > 0 else ''} ({1e3 * slip:.0f} mm between the fingers)"
            )
        else:
            outcome, message = "success", f"held: lifted {1e3 * rise:.0f} mm, {1e3 * slip:.1f} mm slip"
        return t.result(
            outcome, message, lift_height=rise, slip=slip, slip_lift=t.slip_lift, opening=t.opening_now, push=t.push
        )


class _Trial:
    """One ``Simulator.run`` in progress: its draws, clocks and phase records, and what its phases pass on."""

    def __init__(self, sim: Simulator, recorder, t0: float, c0: float, friction: float, mass: float, gravity):
        self.sim, self.recorder = sim, recorder
        self.t0, self.c0 = t0, c0
        self.friction, self.mass, self.gravity = friction, mass, gravity
        self.phases: dict[str, dict] = {}

    def steps(self, seconds: float) -> int:
        """The number of simulation steps of `seconds`."""
        return _steps(seconds, self.sim.model.opt.timestep)

    def result(self, outcome: str, message: str, **kw) -> SimResult:
        """The run's SimResult (gravity restored for the next run); `kw` overrides the measurements' defaults."""
        sim = self.sim
        sim.model.opt.gravity[:] = self.gravity
        vals = dict(lift_height=0.0, slip=float("nan"), slip_lift=float("nan"), opening=float("nan"), push=0.0)
        vals.update(kw)
        return SimResult(
            outcome == "success",
            outcome,
            message,
            mass=self.mass,
            sim_time=float(sim.data.time),
            friction=self.friction,
            lifted=outcome in ("success", "dropped"),
            arm_contacts=list(sim.arm.seen) if sim.arm is not None else [],
            wall_time=time.perf_counter() - self.t0,
            cpu_time=time.process_time() - self.c0,
            phases=self.phases,
            **{k: float(v) for k, v in vals.items()},
        )

    def mark(self, name: str) -> None:
        """Records the end of phase `name` (time, object height) and calls the recorder."""
        sim = self.sim
        self.phases[name] = {"time": float(sim.data.time), "object_z": float(sim._object_pose()[2, 3])}
        if self.recorder is not None:
            self.recorder(name, sim.data)


def simulate_grasp(
    mesh, T_world_object, T_world_grasp, width: float, gripper=None, options: Optional[SimOptions] = None
) -> SimResult:
    """Executes one parallel-jaw grasp in physics and says whether the part was held.

    mesh : the object (``.vertices`` (N, 3) m and ``.faces`` (F, 3), e.g. graspxfer.io.Mesh or
        graspxfer.io.read_mesh, or a (vertices, faces) pair), in its own frame.
    T_world_object : (4, 4) the object's pose in the world (table frame, z up, table at z = 0).
    T_world_grasp : (4, 4) the grasp frame (docs/design.md: origin between the pads, y closing, z approach).
    width : m, the grasp width; the fingers open to gripper.opening(width).
    gripper : graspxfer.GripperModel (default: the planner's default, a 2F-85 class gripper).
    options : SimOptions.
    """
    return Simulator(mesh, gripper, options).run(T_world_object, T_world_grasp, width)


def simulate_grasps(
    mesh, T_world_object, grasps: Sequence[tuple[np.ndarray, float]], gripper=None, options: Optional[SimOptions] = None
) -> list[SimResult]:
    """Several grasps (T_world_grasp, width) on one object; the cell is built once."""
    sim = Simulator(mesh, gripper, options)
    return [sim.run(T_world_object, T, w) for T, w in grasps]
