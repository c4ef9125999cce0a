"""The simulated cell, built programmatically as MJCF: a table, the object as a free body made of
convex pieces, and a parallel-jaw gripper built from a ``GripperModel``.

World frame = the table frame of graspxfer.sim: z up, the table surface is z = 0.

Gripper (in the gripper frame of docs/design.md: origin midway between the pads, y = closing axis,
z = approach, palm towards the object): a palm box of ``palm_size`` behind the fingers and two
fingers, each a box of ``finger_width`` (x) x ``finger_thickness`` (y) x ``finger_length`` (z) whose
inner face is the pad, reaching ``finger_tip`` beyond the grasp centre. Each finger slides on a
prismatic joint (stroke 0 .. max_opening / 2 from the centre) driven by a position servo whose
force is limited to ``grip_force`` (so the squeeze on a held part is grip_force). The hand is a free
body (gravity compensated) welded to a mocap target that follows the scripted trajectory, so the
pads have true velocities and friction acts as on a real gripper. The gripper does not collide
with the table in the physics (contact bits); the table is checked geometrically instead, so a
collision is reported rather than resolved.

Contact model (MuJoCo soft contacts): elliptic friction cones with impratio 10 (stiff friction, little
creep under a static load), condim 4 (sliding + torsional friction) on the object, the pads and the
table, the same ``friction`` on every geom (MuJoCo takes the max of the pair), torsional coefficient
``torsional_friction`` (m), solref (timeconst 6 ms = 3 steps, damping ratio 1) and solimp (0.95, 0.995, 1 mm): about 0.5 mm
of pad penetration under the default 100 N squeeze on a 0.1 kg part. (Time constants at 2 steps were
unstable on thin walls: parts were flung out of the grasp.) Time step 1 ms by default (SimOptions.timestep).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .motion import _quat

if TYPE_CHECKING:  # pragma: no cover
    from .grasp import SimOptions

__all__ = ["CellModel", "build_cell", "mass_properties"]

# Contact bits (two geoms collide when contype of one & conaffinity of the other is non-zero):
# table 1, gripper 2, object 1|2|8 -> the object touches the table and the gripper, which never
# touch each other; bit 8 is the object's own: the arm's links (kinematic, 8) meet only the object.
_TABLE_BITS, _OBJECT_BITS, _GRIPPER_BITS, _ARM_BITS = (1, 1), (11, 11), (2, 2), (8, 8)


def _f(x) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(x))


def _hull_mass_properties(points: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Volume, centroid and inertia tensor (unit density, about the centroid) of a point set's hull."""
    from scipy.spatial import ConvexHull

    h = ConvexHull(points)
    c0 = points[h.vertices].mean(axis=0)
    t = points[h.simplices] - c0  # (F, 3, 3): tetrahedra (c0, a, b, c)
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    v = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c))) / 6.0
    vol = float(v.sum())
    com = (v[:, None] * (a + b + c)).sum(axis=0) / 4.0 / vol
    ssum = a + b + c
    # Second moment of a tetrahedron (0, a, b, c): v/20 * (sum x x^T + (sum x)(sum x)^T).
    second = np.einsum(
        "i,ijk->jk",
        v / 20.0,
        np.einsum("ij,ik->ijk", a, a)
        + np.einsum("ij,ik->ijk", b, b)
        + np.einsum("ij,ik->ijk", c, c)
        + np.einsum("ij,ik->ijk", ssum, ssum),
    )
    second_c = second - vol * np.outer(com, com)
    inertia = np.trace(second_c) * np.eye(3) - second_c
    return vol, com + c0, inertia


def mass_properties(parts: list[np.ndarray], volume: float, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass and inertia tensor (about it) of the pieces scaled to `mass`; `volume` is unused
    but documented: the pieces' hulls give the distribution, the mesh's volume x density the mass."""
    vols, coms, inertias = [], [], []
    for p in parts:
        try:
            v, c, inertia = _hull_mass_properties(p)
        except Exception:
            continue
        vols.append(v)
        coms.append(c)
        inertias.append(inertia)
    vols = np.asarray(vols)
    total = vols.sum()
    com = (vols[:, None] * np.asarray(coms)).sum(axis=0) / total
    inertia = np.zeros((3, 3))
    for v, c, inn in zip(vols, coms, inertias):
        d = c - com
        inertia += inn + v * (d @ d * np.eye(3) - np.outer(d, d))
    inertia *= mass / total
    # Keep it physical for slivers: no principal moment below 1e-3 of the largest.
    w, U = np.linalg.eigh(0.5 * (inertia + inertia.T))
    w = np.maximum(w, 1e-3 * w.max())
    return com, (U * w) @ U.T


@dataclass
class CellModel:
    """A compiled cell and what the grasp script needs to know about it."""

    model: object  # mujoco.MjModel
    xml: str
    mass: float  # kg
    volume: float  # m^3 used for the mass
    com: np.ndarray  # centre of mass in the object frame
    object_body: int
    hand_body: int
    mocap_id: int
    finger_joints: tuple[int, int]  # qpos addresses of the +y and -y finger
    finger_dofs: tuple[int, int]
    object_qpos: int  # qpos address of the object's free joint
    object_dof: int
    hand_qpos: int
    hand_dof: int
    pad_geoms: tuple[int, int]
    object_geoms: np.ndarray  # geom ids of the object's pieces
    gripper_boxes: list[tuple[np.ndarray, np.ndarray, int]]  # (centre, half size, geom id) in the hand frame
    n_parts: int


def build_cell(parts: list[np.ndarray], volume: float, gripper, options: SimOptions, arm_links=()) -> CellModel:
    """Compiles the cell for an object made of convex `parts` (object frame) and a GripperModel.
    `arm_links`: (name, frame, T_frame_geometry, vertices) of robot links, added as kinematic
    (mocap) bodies whose mesh geoms touch only the object (SimOptions.arm)."""
    import mujoco

    o = options
    mass = float(o.mass) if o.mass is not None else float(o.density * volume)
    com, inertia = mass_properties(parts, volume, mass)
    xml = _cell_xml(parts, gripper, o, arm_links, mass, com, inertia)
    model = mujoco.MjModel.from_xml_string(xml)
    return _cell_model(model, xml, mass, volume, com, len(parts))


def _cell_xml(parts: list[np.ndarray], gripper, o: SimOptions, arm_links, mass: float, com, inertia) -> str:
    """The cell's MJCF: the table, the object's pieces (mass `mass`), the arm's links and the gripper."""
    g = gripper
    half_stroke = 0.5 * float(g.max_opening)
    fw, ft, fl, tip = float(g.finger_width), float(g.finger_thickness), float(g.finger_length), float(g.finger_tip)
    palm = np.asarray(g.palm_size, float)
    finger_z = float(tip - 0.5 * fl)
    palm_z = float(tip - fl - 0.5 * palm[2])
    fr = f"{o.friction!r} {o.torsional_friction!r} 0.0001"
    solref = f"{o.solref[0]!r} {o.solref[1]!r}"
    solimp = _f(o.solimp)
    meshes, arm_meshes, arm_bodies, geoms = _object_xml(parts, arm_links, fr)
    fingers, kp = _fingers_xml(o, fw, ft, fl, finger_z, half_stroke, fr)
    table = ""
    if o.table:
        table = (
            f'    <geom name="table" type="box" size="1 1 0.025" pos="0 0 -0.025" contype="{_TABLE_BITS[0]}" '
            f'conaffinity="{_TABLE_BITS[1]}" condim="4" friction="{fr}" rgba="0.6 0.6 0.55 1"/>'
        )
    I = inertia  # noqa: E741 (the inertia tensor's usual name)
    return f"""<mujoco model="graspxfer_cell">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{o.timestep!r}" cone="elliptic" impratio="10" integrator="implicitfast" gravity="0 0 {-o.gravity!r}"/>
  <visual><global offwidth="640" offheight="480"/></visual>
  <default><geom solref="{solref}" solimp="{solimp}"/></default>
  <asset>
{meshes}{arm_meshes}
  </asset>
  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
{table}
    <body name="object">
      <freejoint name="object"/>
      <inertial pos="{_f(com)}" mass="{mass!r}" fullinertia="{_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>
{geoms}
    </body>{arm_bodies}
    <body name="target" mocap="true"/>
    <body name="hand" gravcomp="1">
      <freejoint name="hand"/>
      <inertial pos="0 0 {palm_z!r}" mass="0.9" diaginertia="0.002 0.002 0.002"/>
      <geom name="palm" type="box" size="{_f(0.5 * palm)}" pos="0 0 {palm_z!r}" contype="{_GRIPPER_BITS[0]}"
            conaffinity="{_GRIPPER_BITS[1]}" condim="4" friction="{fr}" rgba="0.3 0.3 0.35 1"/>{"".join(fingers)}
    </body>
  </worldbody>
  <equality>
    <weld body1="target" body2="hand" solref="0.006 1" solimp="0.99 0.999 0.001"/>
  </equality>
  <contact>
    <exclude body1="finger_pos" body2="finger_neg"/>
    <exclude body1="hand" body2="finger_pos"/>
    <exclude body1="hand" body2="finger_neg"/>
  </contact>
  <actuator>
    <position name="finger_pos" joint="finger_pos" kp="{kp!r}" ctrlrange="-0.02 {half_stroke!r}"
              forcerange="{-o.grip_force!r} {o.grip_force!r}"/>
    <position name="finger_neg" joint="finger_neg" kp="{kp!r}" ctrlrange="-0.02 {half_stroke!r}"
              forcerange="{-o.grip_force!r} {o.grip_force!r}"/>
  </actuator>
</mujoco>
"""


def _object_xml(parts: list[np.ndarray], arm_links, fr: str) -> tuple[str, str, str, str]:
    """MJCF of the pieces and the arm's links: (piece meshes, link meshes, link bodies, piece geoms)."""
    meshes = "\n".join(f'    <mesh name="piece{i}" vertex="{_f(p)}"/>' for i, p in enumerate(parts))
    # The arm's links push the object like any kinematic body but ignore the table and the gripper.
    arm_meshes = "".join(f'\n    <mesh name="{n}" vertex="{_f(v)}"/>' for n, _, _, v in arm_links)
    arm_bodies = "".join(
        f'\n    <body name="{n}" mocap="true" pos="0 0 -10"><geom name="{n}" type="mesh" mesh="{n}" pos="{_f(T[:3, 3])}" '
        f'quat="{_f(_quat(T[:3, :3]))}" contype="{_ARM_BITS[0]}" conaffinity="{_ARM_BITS[1]}" '
        f'rgba="0.9 0.75 0.1 0.5"/></body>'
        for n, _, T, _ in arm_links
    )
    geoms = "\n".join(
        f'      <geom name="object{i}" type="mesh" mesh="piece{i}" contype="{_OBJECT_BITS[0]}" '
        f'conaffinity="{_OBJECT_BITS[1]}" condim="4" friction="{fr}" rgba="0.8 0.5 0.2 1"/>'
        for i in range(len(parts))
    )
    return meshes, arm_meshes, arm_bodies, geoms


def _fingers_xml(o: SimOptions, fw: float, ft: float, fl: float, finger_z: float, half_stroke: float, fr: str):
    """(MJCF of the two finger bodies, the finger servos' kp)."""
    # Servo: a stiff position loop (its force saturates at grip_force once the pad is blocked by
    # more than grip_force / kp) and critical-ish joint damping.
    kp = float(max(4.0 * o.grip_force / 0.01, 1000.0))
    finger_mass = 0.05
    damping = float(2.0 * np.sqrt(kp * finger_mass))
    fingers = []
    for name, sign in (("pos", 1.0), ("neg", -1.0)):
        fingers.append(f"""
      <body name="finger_{name}">
        <inertial pos="0 {sign * 0.5 * ft!r} {finger_z!r}" mass="{finger_mass}" diaginertia="2e-5 2e-5 2e-5"/>
        <joint name="finger_{name}" type="slide" axis="0 {sign} 0" range="0 {half_stroke!r}" solreflimit="0.006 1" damping="{damping!r}"
               armature="0.01"/>
        <geom name="pad_{name}" type="box" size="{0.5 * fw!r} {0.5 * ft!r} {0.5 * fl!r}"
              pos="0 {sign * 0.5 * ft!r} {finger_z!r}" contype="{_GRIPPER_BITS[0]}" conaffinity="{_GRIPPER_BITS[1]}"
              condim="4" friction="{fr}" rgba="0.2 0.2 0.25 1"/>
      </body>""")
    return fingers, kp


def _cell_model(model, xml: str, mass: float, volume: float, com: np.ndarray, n_parts: int) -> CellModel:
    """The CellModel of the compiled `model`: the ids and addresses the grasp script uses."""
    import mujoco

    name = lambda kind, n: mujoco.mj_name2id(model, kind, n)  # noqa: E731
    B, J, G = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_GEOM
    jp, jn, jo, jh = name(J, "finger_pos"), name(J, "finger_neg"), name(J, "object"), name(J, "hand")
    obj_body = name(B, "object")
    obj_geoms = np.flatnonzero(model.geom_bodyid == obj_body)
    boxes = []
    for gname in ("palm", "pad_pos", "pad_neg"):
        gid = name(G, gname)
        boxes.append((np.array(model.geom_pos[gid]), np.array(model.geom_size[gid]), gid))
    return CellModel(
        model=model,
        xml=xml,
        mass=mass,
        volume=float(volume),
        com=com,
        object_body=obj_body,
        hand_body=name(B, "hand"),
        mocap_id=int(model.body_mocapid[name(B, "target")]),
        finger_joints=(int(model.jnt_qposadr[jp]), int(model.jnt_qposadr[jn])),
        finger_dofs=(int(model.jnt_dofadr[jp]), int(model.jnt_dofadr[jn])),
        object_qpos=int(model.jnt_qposadr[jo]),
        object_dof=int(model.jnt_dofadr[jo]),
        hand_qpos=int(model.jnt_qposadr[jh]),
        hand_dof=int(model.jnt_dofadr[jh]),
        pad_geoms=(name(G, "pad_pos"), name(G, "pad_neg")),
        object_geoms=obj_geoms,
        gripper_boxes=boxes,
        n_parts=n_parts,
    )
