"""Clearing a pile (issue 29): plan on what the camera sees, execute the chosen grasp in physics,
take the lifted object away, let the rest settle, look again, repeat.

``clear_pile(scene, planner)`` starts from a ``pile_scene``. Each attempt:

1. ``planner.plan_scene`` on the current render's points and colours; its chosen plan is the
   grasp tried (none: the attempt fails with ``"no plan"`` and the clearing stops), unless an
   earlier attempt failed (``retry_elsewhere``, below).
2. The grasp is on the pile object the fingers close on: the one with the most surface area
   between the pads (``between_fingers``; ``Attempt.between``); when a second one has at least
   ``TWO_OBJECTS`` (a quarter) as many, the fingers close on both and the attempt fails as
   ``"two objects between the fingers"``. With nothing between them, the object whose label
   covers most of the chosen segment's points (the segment's indices are rows of
   ``PileScene.points()``, one row per pixel, row-major, so they index ``label_array()``
   directly; the grasp misses it in physics); a segment mostly on the table fails as
   ``"grasp on the table"``. ``Attempt.off_segment``: the fingers closed on another object than
   the segment's (a segment of two objects, a grasp on the other one's part).
3. The gripper's boxes (``GripperModel.boxes`` at the planned pose, lengthened by the simulator's
   approach ``backoff`` towards the pre-grasp) are tested against points on every other pile
   object's surface: one more than ``neighbour_depth`` inside a box fails the attempt as
   ``"collided with a neighbour"``. The neighbours are not in the grasp's physics, so this is
   the only place they count.
4. That object alone is simulated at its settled pose (``Simulator``, world frame, table at
   z = 0, the pile's density and friction) with the planner's gripper. An object that stands on
   the table by itself (left alone there it moves less than ``LEAN_TOLERANCE``) is simulated on
   the table; one that leans on a neighbour would fall at once, so it is simulated without the
   table (``SimOptions.table = False``: held where it lies until the fingers close; the table is
   then checked geometrically here, as the simulator checks it). Success (held through the
   lift and the shake) is a pick; otherwise the simulator's outcome is the reason
   (``"collision"``: the gripper in the table or the object pushed on the approach; ``"missed"``,
   ``"slipped"``, ``"dropped"``).
5. A picked object leaves the pile; the others are settled again in MuJoCo from where they lay
   (``resettle``: what rested on the picked object falls), anything that ends off the table is
   recorded in ``ClearingResult.fell``. A failed grasp leaves the pile as it was (the simulated
   push or slip is not carried back).
6. The pile is rendered again (``render_pile``: the sensor model of ``pile_scene``, fresh noise).

Retrying elsewhere (``retry_elsewhere``, the default). A failed grasp leaves the pile as it was,
so the planner would choose the same object and grasp again. As a cell that remembers where a
pick failed, the clearing keeps a camera-frame point for each failed attempt (any reason but
``"no plan"``): the centroid of its chosen segment (``avoid_by="segment"``, the default) or the
planned grasp's position (``"grasp"``: another grasp on the same object may be tried). While it
holds any, the plan tried is ``choose_plan``'s: every object planned (the planner's own when its
config has ``plan_all_objects``, the default, else a copy with it on), the plans whose point
lies within ``avoid_radius`` (``AVOID_RADIUS``, 3 cm) of a failure's passed over
(``Attempt.avoided``), and among the rest the planner's own choice rule (uncovered before
covered, transferred before sampled, then the rank score). Only the planner's outputs decide: no
pile label enters the choice. A pick forgets the failures within the radius of its own point
(that place is empty now) and keeps the others: the resettle leaves an object that it did not
disturb as it was when it failed, and moves one that it did away from its entry (which is then
tried again); forgetting them all at a pick would let the same plan fail again after every
pick. When every executable plan lies near a failure, the failures are forgotten and the
planner's choice is tried (``Attempt.exhausted``: fresh noise may segment and plan it
differently).
``retry_elsewhere=False`` is the clearing before: the planner's choice every time, attempt for
attempt.

It stops when the table is empty, after ``max_attempts`` (default: objects + 3), after
``max_failures`` consecutive failed attempts, or when nothing is planned. Without the retry two
failures in a row (the default there) are the same plan failing twice. With it each one in a row
is on another target, and the default is 3: on the tuning piles (benchmarks/pile_clearing.py,
seeds 0-9) 2 cleared 65 of 121 objects, 3 cleared 86, and no failure stop at all (the attempt
limit alone) 91, with 14 more attempts. Same scene, planner and options: same result.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from typing import Callable, Optional

import numpy as np

from ._retry import AVOID_BY, AVOID_RADIUS, choose_plan, target_point
from ._retry import planning_everything as _planning_everything
from ._surfaces import area_samples, between_fingers, neighbour_hits, surface_points
from .decompose import DecompositionOptions, decompose
from .grasp import SimOptions, Simulator, _mesh_arrays, _mesh_volume, _require_mujoco
from .pile import PileObject, PileScene, _colour_image, _pile_xml, _sensor_depth, render_depth

__all__ = [
    "AVOID_BY",
    "AVOID_RADIUS",
    "LEAN_TOLERANCE",
    "PICKED",
    "REASONS",
    "Attempt",
    "ClearingResult",
    "choose_plan",
    "clear_pile",
    "neighbour_hits",
    "pile_pieces",
    "leans",
    "render_pile",
    "resettle",
    "target_point",
    "surface_points",
    "table_depth",
    "area_samples",
    "between_fingers",
    "TWO_OBJECTS",
]

#: The reason of a successful attempt.
PICKED = "picked"
#: m, how far (any vertex) an object may move when settled alone on the table and still count as
#: standing by itself (more: it leaned on a neighbour).
LEAN_TOLERANCE = 0.003
#: Every reason an attempt can fail, in the order the clearing tests them.
REASONS = (
    "no plan",
    "two objects between the fingers",
    "grasp on the table",
    "collided with a neighbour",
    "collision",
    "missed",
    "slipped",
    "dropped",
)
#: A second object with at least this share of the first's surface area between the pads: the
#: fingers close on both (``"two objects between the fingers"``).
TWO_OBJECTS = 0.25


@dataclass
class Attempt:
    """One plan-and-execute step of a clearing."""

    index: int  #: 0, 1, ... within the clearing
    remaining: int  #: pile objects on the table before it
    visible: list  #: labels seen (returned pixels) in the render it planned on
    reason: str  #: PICKED or one of REASONS
    message: str  #: why, in words
    target: Optional[str] = None  #: name of the pile object the grasp was on
    label: int = 0  #: its PileObject.label (0: none, the table)
    share: float = 0.0  #: fraction of the chosen segment's points on it
    category: str = ""  #: the plan's category
    source: str = ""  #: 'transferred' or 'sampled'
    neighbours: list = field(default_factory=list)  #: names of the objects the gripper boxes reach into
    between: dict = field(default_factory=dict)  #: label -> m^2 of that object's surface between the pads
    off_segment: bool = False  #: the fingers close on another object than most of the chosen segment
    lifted: bool = False  #: the simulated object rose with the gripper (held after the lift)
    leaning: bool = False  #: it leaned on a neighbour: simulated without the table (see the module docstring)
    avoided: int = 0  #: executable plans passed over as near an earlier failure (retry_elsewhere)
    exhausted: bool = False  #: all were: the failures forgotten, the planner's own choice taken
    plan_seconds: float = 0.0  #: wall time of plan_scene
    sim_seconds: float = 0.0  #: wall time of the grasp's physics (the model's build included)


@dataclass
class ClearingResult:
    """A whole clearing: how many of the pile's objects left the table in the gripper."""

    objects: int  #: pile objects on the table at the start
    attempts: list = field(default_factory=list)  #: Attempt per attempt
    removed: list = field(default_factory=list)  #: (name, label) of each picked object, in order
    fell: list = field(default_factory=list)  #: names that left the table while the pile resettled
    stopped: str = ""  #: why the clearing ended
    seconds: float = 0.0  #: wall time of the whole clearing
    remaining: list = field(default_factory=list)  #: PileObject left on the table at the end (their final poses)

    @property
    def cleared(self) -> int:
        return len(self.removed)

    @property
    def clearance(self) -> float:
        """Objects picked over the objects of the pile."""
        return self.cleared / self.objects if self.objects else 0.0

    @property
    def success_per_attempt(self) -> float:
        return self.cleared / len(self.attempts) if self.attempts else 0.0

    def failures(self) -> dict:
        """Failed attempts per reason."""
        out: dict = {}
        for a in self.attempts:
            if a.reason != PICKED:
                out[a.reason] = out.get(a.reason, 0) + 1
        return out

    def to_dict(self) -> dict:
        """Plain data (the remaining objects by name and label)."""
        d = {k: getattr(self, k) for k in ("objects", "removed", "fell", "stopped", "seconds")}
        d["attempts"] = [asdict(a) for a in self.attempts]
        d["remaining"] = [(o.name, o.label) for o in self.remaining]
        d.update(
            cleared=self.cleared,
            clearance=self.clearance,
            success_per_attempt=self.success_per_attempt,
            failures=self.failures(),
        )
        return d


# ----------------------------------------------------------------------------------------------
# Rendering and settling a pile that changed


def render_pile(
    objects: list,
    T_world_camera: np.ndarray,
    K: np.ndarray,
    width: int = 640,
    height: int = 480,
    noise_seed=0,
    *,
    noise: float = 0.0015,
    grazing: float = 0.12,
    edge_jump: float = 0.01,
    edge_dropout: float = 0.5,
) -> PileScene:
    """The camera's view of `objects` (PileObject at their poses) on the table, with the sensor
    model of ``pile_scene`` (same parameters and meaning): depth noise growing with the square of
    the range, no return at grazing angles, pixels lost behind depth jumps. Labels keep each
    object's own ``label``, so a removed object's value is absent. `noise_seed` seeds the
    sensor's draws (``pile_scene`` uses ``[seed, 31]``; with those objects and that seed this gives
    its images back)."""
    world = []
    for o in objects:
        v, f = np.asarray(o.mesh.vertices, float), np.asarray(o.mesh.faces)
        T = o.T_world_object
        world.append((v @ T[:3, :3].T + T[:3, 3], f))
    T_world_camera = np.asarray(T_world_camera, float)
    zb, owner, normal = render_depth(
        world, K, width, height, np.linalg.inv(T_world_camera), planes=[(np.array([0.0, 0.0, 1.0]), 0.0)]
    )
    label_of = np.array([o.label for o in objects] + [0], dtype=np.int32)
    labels = np.where((owner >= 0) & (owner < len(world)), label_of[np.clip(owner, 0, len(objects))], 0).astype(
        np.int32
    )
    rng = np.random.default_rng(noise_seed)
    depth = _sensor_depth(zb, normal, K, rng, noise, grazing, edge_jump, edge_dropout)
    colour = np.zeros((int(label_of.max()) + 1, 3))
    for o in objects:
        colour[o.label] = o.color
    rgb = _colour_image(labels, colour, normal, T_world_camera, rng)
    return PileScene(depth, rgb, labels, K, T_world_camera, list(objects), [])


def resettle(
    objects: list, *, pieces: Optional[dict] = None, seconds: float = 1.0, friction: float = 0.8, density: float = 400.0
) -> list:
    """The objects let go where they lie and settled again in MuJoCo (the pile's physics: convex
    pieces, its contact settings, timestep and friction); returns new PileObjects (same names,
    meshes, colours and labels) at the poses they came to rest in. `pieces`: label -> convex
    pieces (``pile_pieces``); an object without is cut by ``decompose``."""
    from .cell import _f
    from .motion import _pose_from, _quat

    if not objects:
        return []
    mujoco = _require_mujoco()
    bodies = []
    for o in objects:
        v, f = np.asarray(o.mesh.vertices, float), np.asarray(o.mesh.faces, np.int64)
        parts = (pieces or {}).get(o.label) or _pieces_of(v, f)
        mass = max(density * _mesh_volume(v, f, parts), 0.005)
        T = o.T_world_object
        bodies.append((parts, mass, f'pos="{_f(T[:3, 3])}" quat="{_f(_quat(T[:3, :3]))}"'))
    xml = _pile_xml("graspxfer_resettle", bodies, friction)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    steps = int(round(seconds / model.opt.timestep))
    for s in range(steps):
        mujoco.mj_step(model, data)
        if s >= steps // 4 and s % 25 == 0 and np.abs(data.qvel).max() < 0.01:
            break
    out = []
    for k, o in enumerate(objects):
        a = int(model.jnt_qposadr[model.body_jntadr[model.body(f"o{k}").id]])
        T = _pose_from(data.qpos[a : a + 3].copy(), data.qpos[a + 3 : a + 7].copy())
        out.append(PileObject(o.name, o.mesh, T, o.color, o.label))
    return out


def _on_table(o: PileObject) -> bool:
    """Still on the table after a resettle (pile_scene's test for a mesh that fell off)."""
    v = np.asarray(o.mesh.vertices) @ o.T_world_object[:3, :3].T + o.T_world_object[:3, 3]
    return bool(v[:, 2].max() >= 0.0 and np.abs(v[:, :2]).min(axis=0).max() <= 1.0)


def _pieces_of(v: np.ndarray, f: np.ndarray) -> list:
    return decompose(np.asarray(v, float), np.asarray(f, np.int64), DecompositionOptions()).parts


def pile_pieces(objects: list, meshes) -> dict:
    """label -> the convex pieces pile_scene gave each object: the cached pieces of its source mesh
    in `meshes` (pile_scene's argument; matched by name), centred and scaled as pile_scene scales
    them. An object's mesh is pile_scene's (v - c) * s, so s is recovered from the extents; one
    that matches no source is left out (it is cut anew where needed: slow for the real meshes,
    whose scaled copies are never in the cache)."""
    by_name = {}
    for i, m in enumerate(meshes):
        name, mesh = m if isinstance(m, tuple) and len(m) == 2 and isinstance(m[0], str) else (f"mesh{i}", m)
        by_name.setdefault(name, mesh)
    out = {}
    for o in objects:
        if o.name not in by_name:
            continue
        v, f = _mesh_arrays(by_name[o.name])
        ov = np.asarray(o.mesh.vertices, float)
        if v.shape != ov.shape:
            continue
        v = v - 0.5 * (v.min(axis=0) + v.max(axis=0))
        s = float(np.ptp(ov, axis=0).max() / np.ptp(v, axis=0).max())
        if np.allclose(v * s, ov, atol=1e-9):
            out[o.label] = [p * s for p in _pieces_of(v, f)]
    return out


# ----------------------------------------------------------------------------------------------
# One attempt


def leans(obj: PileObject, parts: Optional[list] = None) -> bool:
    """Whether `obj` moves more than LEAN_TOLERANCE (any vertex) when settled alone on the table
    from where it lies in the pile: it rests on a neighbour."""
    alone = resettle([obj], pieces={obj.label: parts} if parts else None, seconds=0.5)[0]
    v = np.asarray(obj.mesh.vertices, float)
    a, b = obj.T_world_object, alone.T_world_object
    moved = np.linalg.norm(v @ (b[:3, :3] - a[:3, :3]).T + (b[:3, 3] - a[:3, 3]), axis=1)
    return bool(moved.max() > LEAN_TOLERANCE)


def table_depth(gripper, T_world_grasp: np.ndarray, width: float, options: SimOptions) -> float:
    """m the gripper's boxes reach below the table (z = 0) at the grasp or on the straight approach
    from the pre-grasp the simulator would use with a table (``backoff``, brought nearer, not
    under ``min_backoff``, when the approach rises onto the grasp); <= 0: clear of it."""
    T = np.asarray(T_world_grasp, float)
    boxes = gripper.boxes(float(width))
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    corners = np.vstack(
        [
            (signs * 0.5 * np.asarray(b.size)) @ np.asarray(b.T_grasp_box)[:3, :3].T + np.asarray(b.T_grasp_box)[:3, 3]
            for b in boxes
        ]
    )  # gripper frame
    z = corners @ T[2, :3] + T[2, 3]
    backoff = options.backoff
    rise = float(T[2, 2])
    if rise > 1e-9:
        room = (float(z.min()) + 0.5 * options.table_tolerance) / rise
        backoff = min(options.backoff, max(room, min(options.min_backoff, options.backoff)))
    # z is linear along the approach: the lowest corner is at the grasp or at the pre-grasp.
    return float(-min(z.min(), z.min() - rise * backoff))


def _target(scene: PileScene, indices: np.ndarray) -> tuple[int, float]:
    """The label covering most of a segment's rows and its share of them."""
    lab = scene.label_array()[np.asarray(indices, np.int64)]
    if len(lab) == 0:
        return 0, 0.0
    counts = np.bincount(lab)
    best = int(counts.argmax())
    return best, float(counts[best] / len(lab))


def _attempt(
    k: int,
    scene: PileScene,
    objects: list,
    planner,
    gripper,
    options,
    sims: dict,
    clouds: dict,
    pieces: dict,
    neighbour_depth: float,
    failed: Optional[list] = None,
    radius: float = AVOID_RADIUS,
    by: str = "segment",
) -> tuple[Attempt, Optional[np.ndarray]]:
    """Plans on `scene` and executes the chosen grasp; `sims` caches one Simulator per label,
    `clouds` each object's surface points and area samples, `pieces` holds the pile's convex pieces per label.
    `failed`: camera-frame points (``target_point`` with `by`) of earlier failed attempts
    (retry_elsewhere; None or empty: the planner's choice); emptied here when every executable
    plan lies near one. Returns the attempt and its chosen plan's point (None: nothing chosen)."""
    lab = scene.label_array()
    seen = sorted(int(x) for x in np.unique(lab[np.isfinite(scene.points()[:, 2]) & (lab > 0)]))
    att = Attempt(k, len(objects), seen, "no plan", "")
    t0 = time.perf_counter()
    r = planner.plan_scene(scene.points(), colors=scene.colors())
    att.plan_seconds = time.perf_counter() - t0
    c = int(r.chosen_object) if r.ok() else -1
    if c >= 0 and failed:
        c, att.avoided = choose_plan(r, failed, radius, by)
        if c < 0:
            # Everything executable has failed once where it lies: start over from the planner's
            # choice (fresh noise may plan it differently) rather than give up.
            att.avoided, att.exhausted = 0, True
            failed.clear()
            c = int(r.chosen_object)
    if c < 0 or c >= len(r.objects) or not r.objects[c].ok():
        att.message = f"plan_scene chose nothing: {r.message}"
        return att, None
    point = target_point(r, c, by)
    plan = r.objects[c]
    att.category, att.source = str(plan.category), str(plan.source)
    att.label, att.share = _target(scene, r.segmentation.objects[r.object_indices[c]].indices)
    T_world_grasp = scene.T_world_camera @ np.asarray(plan.T_camera_grasp)
    width = float(plan.grasp.width)
    world, spread = {}, {}
    for o in objects:
        if o.label not in clouds:
            clouds[o.label] = (surface_points(o.mesh), area_samples(o.mesh))
        (pts, (p, each)), R, t = clouds[o.label], o.T_world_object[:3, :3], o.T_world_object[:3, 3]
        world[o.label] = pts @ R.T + t
        spread[o.label] = (p @ R.T + t, each)
    att.between = between_fingers(gripper, T_world_grasp, width, spread)
    if att.between:
        # What the fingers close on is what is grasped, whichever object the segment mostly was.
        ranked = sorted(att.between.items(), key=lambda kv: -kv[1])
        if ranked[0][0] != att.label:
            att.label, att.off_segment = ranked[0][0], True
        if len(ranked) > 1 and ranked[1][1] >= TWO_OBJECTS * ranked[0][1]:
            by_name = {o.label: o.name for o in objects}
            att.target = by_name[att.label]
            att.reason = "two objects between the fingers"
            att.message = "the fingers close on " + " and ".join(
                f"{by_name[k]} ({1e4 * a:.1f} cm^2)" for k, a in ranked[:2]
            )
            return att, point
    by_label = {o.label: o for o in objects}
    if att.label not in by_label:
        att.reason = "grasp on the table"
        att.message = f"{100 * att.share:.0f} % of the chosen segment's points are on the table"
        return att, point
    obj = by_label[att.label]
    att.target = obj.name
    others = {f"{o.name}#{o.label}": world[o.label] for o in objects if o.label != obj.label}
    att.neighbours = neighbour_hits(gripper, T_world_grasp, width, others, sweep=options.backoff, depth=neighbour_depth)
    if att.neighbours:
        att.reason = "collided with a neighbour"
        att.message = f"the gripper reaches into {', '.join(att.neighbours)}"
        return att, point
    t0 = time.perf_counter()
    att.leaning = leans(obj, pieces.get(obj.label))
    if att.leaning:
        below = table_depth(gripper, T_world_grasp, width, options)
        if below > options.table_tolerance:
            att.sim_seconds = time.perf_counter() - t0
            att.reason = "collision"
            att.message = f"the gripper reaches {1e3 * below:.1f} mm into the table (object leaning on a neighbour)"
            return att, point
    key = (obj.label, att.leaning)
    if key not in sims:
        opts = replace(options, table=False) if att.leaning else options
        sims[key] = Simulator(obj.mesh, gripper, opts, parts=pieces.get(obj.label))
    res = sims[key].run(obj.T_world_object, T_world_grasp, width)
    att.sim_seconds = time.perf_counter() - t0
    att.lifted = bool(res.lifted)
    att.reason = PICKED if res.success else res.outcome
    att.message = res.message
    return att, point


# ----------------------------------------------------------------------------------------------
# The clearing


def clear_pile(
    scene: PileScene,
    planner,
    *,
    meshes=None,
    gripper=None,
    options=None,
    max_attempts: Optional[int] = None,
    max_failures: Optional[int] = None,
    neighbour_depth: float = 0.002,
    settle: bool = True,
    noise_seed: int = 0,
    retry_elsewhere: bool = True,
    avoid_radius: float = AVOID_RADIUS,
    avoid_by: str = "segment",
    progress: Optional[Callable[[Attempt], None]] = None,
) -> ClearingResult:
    """Clears `scene` (a ``pile_scene``) with `planner` (a graspxfer.Planner whose config places the
    camera: ``T_base_camera`` and ``table_plane`` from ``scene.T_world_camera``). See the module
    docstring for the protocol.

    meshes: what pile_scene was given; their cached convex pieces, scaled, are the objects' in the
    grasp's physics and the resettle (without: each object's scaled mesh is cut anew, minutes for
    a large real mesh, and the pieces differ slightly from the pile's).
    gripper: the planner's GripperModel (default GripperModel()). options: SimOptions (default:
    SimOptions(density=400), the pile's density). max_attempts: default objects + 3.
    max_failures: failed attempts in a row that end the clearing; default 3 with retry_elsewhere
    (each one on another target), 2 without (the same plan again).
    neighbour_depth: m a neighbour's surface must reach into a gripper box to count.
    settle: resettle the pile after each pick (False: the others keep their poses).
    noise_seed: the re-renders' sensor noise is drawn from [noise_seed, 31, attempt].
    retry_elsewhere: remember where attempts failed and try the best plan away from there
    (``choose_plan``; `avoid_by`: what marks a target, ``target_point``; `avoid_radius`: m
    between such points for the same target). False: always the planner's choice (the clearing
    before this option, attempt for attempt).
    progress: called with each Attempt as it ends."""
    from .. import GripperModel

    t_start = time.perf_counter()
    gripper = gripper if gripper is not None else GripperModel()
    options = options if options is not None else SimOptions(density=400.0)
    objects = list(scene.objects)
    out = ClearingResult(len(objects))
    limit = len(objects) + 3 if max_attempts is None else int(max_attempts)
    if max_failures is None:
        max_failures = 3 if retry_elsewhere else 2
    if limit < 0 or max_failures < 1:
        raise ValueError(f"max_attempts >= 0 and max_failures >= 1 expected, got {max_attempts!r}, {max_failures!r}")
    if not avoid_radius >= 0.0 or avoid_by not in AVOID_BY:
        raise ValueError(f"avoid_radius >= 0 and avoid_by in {AVOID_BY} expected, got {avoid_radius!r}, {avoid_by!r}")
    sims: dict = {}
    clouds: dict = {}
    pieces = pile_pieces(objects, meshes) if meshes is not None else {}
    failures = 0
    failed: list = []  # camera-frame points of the failed attempts (retry_elsewhere)
    everything = None  # the planner that plans every object, made at the first failure
    current = scene
    out.stopped = f"{limit} attempts made"
    for k in range(limit):
        if not objects:
            out.stopped = "the table is empty"
            break
        if failed and everything is None:
            everything = _planning_everything(planner)
        att, point = _attempt(
            k,
            current,
            objects,
            everything if failed else planner,
            gripper,
            options,
            sims,
            clouds,
            pieces,
            neighbour_depth,
            failed,
            avoid_radius,
            avoid_by,
        )
        out.attempts.append(att)
        if progress is not None:
            progress(att)
        if att.reason == "no plan":
            out.stopped = "nothing planned"
            break
        if att.reason == PICKED:
            failures = 0
            out.removed.append((att.target, att.label))
            objects = [o for o in objects if o.label != att.label]
            # Where the pick was is empty now; whatever settles there is a new target. The other
            # failures stay: a target the resettle left in place is as it was when it failed,
            # and one it moved is no longer near its entry, so it is tried again.
            failed[:] = [f for f in failed if np.linalg.norm(f - point) > avoid_radius]
            if settle:
                settled = resettle(objects, pieces=pieces)
                out.fell += [o.name for o in settled if not _on_table(o)]
                objects = [o for o in settled if _on_table(o)]
        else:
            failures += 1
            if retry_elsewhere:
                failed.append(point)
            if failures >= max_failures:
                out.stopped = f"{failures} failed attempts in a row"
                break
        if objects:
            h, w = scene.depth.shape
            current = render_pile(objects, scene.T_world_camera, scene.K, w, h, [noise_seed, 31, k + 1])
    else:
        if not objects:
            out.stopped = "the table is empty"
    out.remaining = objects
    out.seconds = time.perf_counter() - t_start
    return out
