"""The paper's experiment on the built-in demo data (graspxfer.sim).

One template per category (taught grasps on a source object), N test objects per category at
random poses; every object goes through the C++ Planner. Reports the classification confusion
matrix (paper Fig. 7), a per-category table (paper Table II), the transferred-grasp qualities of
one object (Table I) and the timing per stage, as a markdown/HTML page with pictures.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable, Optional

import numpy as np

from . import sim
from ._demo_tables import STAGES, category_table, physics_table, quality_table, timing_table
from ._demo_tables import result_records as result_records  # graspxfer.demo.result_records, as before
from .kinematics import Robot
from .planner import Planner, PlannerConfig
from .templates import TemplateDatabase

#: Where the table's origin sits in the robot base frame for the demo cell (metres): in front of
#: the robot, table surface level with the base.
T_BASE_TABLE = np.array([[1.0, 0, 0, 0.45], [0, 1.0, 0, 0.0], [0, 0, 1.0, 0.0], [0, 0, 0, 1.0]])


def demo_database(templates: list[sim.TemplateSpec]) -> TemplateDatabase:
    """A TemplateDatabase from the generator's template specs (object frame)."""
    db = TemplateDatabase()
    for t in templates:
        db.add(t.template)
    return db


def demo_config(T_camera_table: np.ndarray) -> PlannerConfig:
    """The planner config of the demo cell: camera placed by the generator, table in front of the robot."""
    config = PlannerConfig()
    config.T_base_camera = T_BASE_TABLE @ np.linalg.inv(T_camera_table)
    # The table plane in the camera frame (normal away from the table, towards the camera).
    n_cam = T_camera_table[:3, :3] @ np.array([0.0, 0.0, 1.0])
    config.table_plane = np.r_[n_cam, -n_cam @ T_camera_table[:3, 3]]
    return config


@dataclass
class ObjectResult:
    category: str
    name: str
    predicted: str
    status: str
    points: int
    grasps: int  # transferred grasps that passed the quality stage
    executable: bool
    cpd_seconds: float  # recognition (all templates' CPD) time
    timings: dict[str, float] = field(default_factory=dict)
    physics: Optional[str] = None  # with physics=True: the simulated outcome of the chosen grasp ("no grasp" when none)
    physics_seconds: float = 0.0  # wall time of that simulation (model building excluded)
    physics_cpu_seconds: float = 0.0  # CPU time of that simulation (one thread: its cost on a free core)
    physics_message: str = ""  # why, in words
    generation_seconds: float = 0.0  # wall time of making the object (sim.make_test_object), on its worker
    cpu_seconds: float = 0.0  # CPU time of the whole task on its worker (make, plan, simulate; all its threads)


@dataclass
class DemoResult:
    categories: tuple[str, ...]
    objects: list[ObjectResult]
    confusion: np.ndarray  # (K, K+1) counts, last column "unknown"
    accuracy: float
    executable_rate: float
    example: Optional[dict] = None  # Table I: one object's transferred grasps and qualities
    report: Optional[Path] = None
    seconds: float = 0.0
    physics_rate: Optional[float] = None  # with physics=True: objects whose chosen grasp held in simulation
    # Wall time of the driver's phases: "setup" (the templates), "batch" (workers started, every object
    # made, planned and simulated; graspxfer.batch.run_batch; on processes or Ray with a report, the
    # object pictures drawn meanwhile), "report" (tables and the report folder).
    phases: dict[str, float] = field(default_factory=dict)


def run_demo(
    n_per_category: int = 20,
    seed: int = 0,
    view: str = "full",
    report_dir: Optional[Path] = None,
    progress: Optional[Callable[[int, int, str], None]] = None,
    shape_weight: Optional[float] = None,
    intrinsic_weight: Optional[float] = None,
    physics: bool = False,
    sim_options=None,
    *,
    executor: str = "serial",
    workers: Optional[int] = None,
    ray_address: Optional[str] = None,
    threads: Optional[int] = None,
    gripper: Optional[str] = None,
) -> DemoResult:
    """Runs the experiment; writes the report to `report_dir` when given. `shape_weight` and
    `intrinsic_weight` override those RecognitionOptions (None: the library defaults).

    With `physics`, each object's chosen grasp is executed in simulation (graspxfer.sim, needs the
    [sim] extra; `sim_options` a graspxfer.sim.SimOptions) on the object's true mesh at its true
    pose, with the planner's GripperModel: grasp success per category and overall (paper: 18.8/20).

    `executor` ("serial", "process" or "ray"; graspxfer.batch), `workers` and `ray_address` spread
    the objects over workers, each with its own Planner: a task is only (category, i); the worker
    makes the object (sim.make_test_object, which depends only on seed, category and i),
    plans it, simulates its grasp under `physics` and sends back the object with its result, so
    the results are those of the serial run and the driver generates nothing but the templates.
    With `report_dir`, the driver draws the report's object pictures while the workers run (the
    same files the serial run draws after its batch). `threads`: the Planner's threads per worker
    (default: all cores for serial, 1 otherwise). `gripper`: a preset name of graspxfer.grippers
    (None: the default box model); planning and physics use it."""
    t0 = time.perf_counter()
    T_camera_table, templates = _demo_templates(n_per_category, seed, view)
    if threads is None:
        threads = 0 if executor == "serial" else 1
    if gripper is not None:
        from . import grippers

        grippers.preset(gripper)  # an unknown name fails here, not on every worker
    state_args = (
        templates,
        T_camera_table,
        shape_weight,
        intrinsic_weight,
        threads,
        physics,
        sim_options,
        seed,
        view,
        gripper,
    )
    cats = tuple(sim.CATEGORIES)
    # Object i of category c is sim.make_test_set(c, n, seed)[i]: in the order of make_demo.
    tasks = [(c, i) for c in cats for i in range(n_per_category)]

    def tick(done: int, total: int) -> None:
        if progress:
            progress(done, total, tasks[min(done, total) - 1][0] if executor == "serial" else "")

    folder = None if report_dir is None else Path(report_dir).resolve()
    if folder is not None:
        _remove_stale_pages(folder)
    # On processes or Ray the driver would only wait: it draws the report's object pictures while the
    # workers run, as their objects come back (the serial run draws them after, in write_demo_report).
    pictures = None if folder is None or executor == "serial" else _Pictures(folder, tasks, T_camera_table)
    # In task order, no cost estimate: the objects take about the same time (0.25-0.35 s of planning
    # each, whatever their points, benchmarks/README.md), so ordering them gains nothing measurable.
    t_batch = time.perf_counter()
    outputs = _demo_batch(state_args, tasks, executor, workers, ray_address, tick, pictures)
    drawn = None if pictures is None else pictures.finish()
    t_done = time.perf_counter()
    res, objects, plans = _demo_result(cats, outputs, physics)
    if folder is not None:
        demo = sim.DemoSet(templates, tuple(objects), T_camera_table)
        res.report = write_demo_report(folder, res, demo, plans, drawn)
    res.seconds = time.perf_counter() - t0
    res.phases = {"setup": t_batch - t0, "batch": t_done - t_batch, "report": time.perf_counter() - t_done}
    return res


def _demo_templates(n_per_category: int, seed: int, view: str) -> tuple:
    """(T_camera_table, the templates of make_demo(seed)), after make_demo's checks of the arguments."""
    # What make_demo checked before the objects are made on the workers.
    if n_per_category < 0:
        raise ValueError(f"n_per_category: expected a non-negative count, got {n_per_category}")
    if view not in sim.VIEWS:
        raise ValueError(f"view: expected one of {sim.VIEWS}, got {view!r}")
    T_camera_table = sim.default_T_camera_table()
    # The templates of make_demo(seed): made once, here, and sent to every worker.
    templates = tuple(sim.make_template(c, seed, T_camera_table=T_camera_table) for c in sim.CATEGORIES)
    return T_camera_table, templates


def _demo_batch(state_args: tuple, tasks: list, executor, workers, ray_address, tick, pictures) -> list:
    """The demo's batch: (ObjectResult, PlanSummary, object) per task; stops the picture pool on failure."""
    from . import batch

    try:
        return batch.run_batch(
            _demo_state,
            state_args,
            _demo_object,
            tasks,
            executor=executor,
            workers=workers,
            ray_address=ray_address,
            progress=tick,
            on_result=None if pictures is None else pictures.add,
        )
    except BaseException:
        if pictures is not None:
            pictures.pool.shutdown(wait=True, cancel_futures=True)
        raise


def _remove_stale_pages(folder: Path) -> None:
    """Deletes the pages of an earlier run in the report folder."""
    # The pages of an earlier run go first: a run that fails part-way (a killed worker) must
    # not leave them beside pictures they do not describe.
    for page in ("index.md", "index.html"):
        stale = folder / page
        if stale.is_file() and not stale.is_symlink():
            stale.unlink()


def _demo_result(cats: tuple[str, ...], outputs: list, physics: bool):
    """(DemoResult without report and times, the objects, (object, PlanSummary) pairs) of the batch's outputs."""
    index = {c: i for i, c in enumerate(cats)}
    confusion = np.zeros((len(cats), len(cats) + 1), dtype=int)
    results: list[ObjectResult] = [r for r, _, _ in outputs]
    objects = [obj for _, _, obj in outputs]
    plans = [(obj, summary) for _, summary, obj in outputs]
    example = None
    for obj, r, (_, summary, _) in zip(objects, results, outputs):
        confusion[index[obj.category], index.get(r.predicted, len(cats))] += 1
        if example is None and summary.ok() and obj.category == "cup":
            example = {"object": obj, "plan": summary}
    n = max(1, len(results))
    res = DemoResult(
        cats,
        results,
        confusion,
        float(np.trace(confusion[:, : len(cats)])) / n,
        sum(r.executable for r in results) / n,
        None,
        None,
        0.0,
    )
    if physics:
        res.physics_rate = sum(r.physics == "success" for r in results) / n
    if example is None and plans:
        example = {"object": plans[0][0], "plan": plans[0][1]}
    res.example = example
    return res, objects, plans


@dataclass
class PlanSummary:
    """What the demo's report reads of a GraspPlan, as plain picklable data (a worker sends it back)."""

    status: str
    category: str
    message: str
    candidates: list  # SimpleNamespace(grasp, transferred, quality, rank_score, rejection) per candidate
    chosen: int
    grasp: Any  # SimpleNamespace(name, pose, width) of the chosen grasp
    T_camera_grasp: np.ndarray
    timings: list

    def ok(self) -> bool:
        return self.status == "ok"

    @staticmethod
    def of(plan) -> PlanSummary:
        def grasp(g):
            return SimpleNamespace(name=g.name, pose=np.array(g.pose), width=float(g.width))

        cands = [
            SimpleNamespace(
                grasp=grasp(c.grasp),
                rank_score=float(c.rank_score),
                rejection=c.rejection,
                transferred=SimpleNamespace(distortion=float(c.transferred.distortion)),
                quality=SimpleNamespace(
                    isotropy=float(c.quality.isotropy),
                    epsilon=float(c.quality.epsilon),
                    antipodal_score=float(c.quality.antipodal_score),
                ),
            )
            for c in plan.candidates
        ]
        return PlanSummary(
            plan.status,
            plan.category,
            plan.message,
            cands,
            int(plan.chosen),
            grasp(plan.grasp),
            np.array(plan.T_camera_grasp),
            list(plan.timings),
        )


@dataclass
class _DemoState:
    planner: Any
    config: Any
    T_camera_table: np.ndarray
    physics: bool
    sim_options: Any
    seed: int = 0
    view: str = "full"


def _demo_state(
    templates: Sequence[sim.TemplateSpec],
    T_camera_table: np.ndarray,
    shape_weight: Optional[float],
    intrinsic_weight: Optional[float],
    threads: int,
    physics: bool,
    sim_options: Any,
    seed: int = 0,
    view: str = "full",
    gripper: Optional[str] = None,
) -> _DemoState:
    """A demo worker: the Planner of the demo cell (templates prepared once), and what it needs to make
    the test objects of (seed, view)."""
    db = demo_database(list(templates))
    config = demo_config(T_camera_table)
    if shape_weight is not None:
        config.recognition.shape_weight = shape_weight
    if intrinsic_weight is not None:
        config.recognition.intrinsic_weight = intrinsic_weight
    config.num_threads = int(threads)
    if gripper is not None:
        from . import grippers

        grippers.preset(gripper).apply(config)
    planner = Planner(db, Robot.fanuc_lr_mate_200id_7l(), config)
    return _DemoState(planner, planner.config, T_camera_table, physics, sim_options, int(seed), str(view))


def _demo_object(state: _DemoState, task) -> tuple[ObjectResult, PlanSummary, sim.TestObject]:
    """One demo object, task = (category, i): make it (sim.make_test_object), plan it (and execute
    the chosen grasp in physics). Returns its result, the plan as plain data and the object."""
    category, i = task
    cpu0, t0 = time.process_time(), time.perf_counter()
    obj = sim.make_test_object(category, i, state.seed, view=state.view, T_camera_table=state.T_camera_table)
    generation = time.perf_counter() - t0
    plan = state.planner.plan(np.ascontiguousarray(obj.cloud), np.ascontiguousarray(obj.normals))
    timings = dict(plan.timings)
    valid = sum(1 for c in plan.candidates if c.rank_score >= 0)
    r = ObjectResult(
        obj.category,
        obj.name,
        plan.category,
        plan.status,
        len(obj.cloud),
        valid,
        plan.ok(),
        timings.get("recognition", 0.0),
        timings,
        generation_seconds=generation,
    )
    if state.physics:
        outcome = _simulate(obj, state.T_camera_table, plan, state.config.gripper, state.sim_options)
        r.physics = "no grasp" if outcome is None else outcome.outcome
        r.physics_seconds = 0.0 if outcome is None else outcome.wall_time
        r.physics_cpu_seconds = 0.0 if outcome is None else outcome.cpu_time
        r.physics_message = plan.message if outcome is None else outcome.message
    r.cpu_seconds = time.process_time() - cpu0
    return r, PlanSummary.of(plan), obj


def _simulate(obj, T_camera_table, plan, gripper, sim_options):
    """The chosen grasp of `plan` in physics on the object's true mesh and pose (None: no grasp)."""
    from .sim import plans as sim_plans

    return sim_plans.simulate_plan(obj.mesh, obj.T_camera_object, T_camera_table, plan, gripper, sim_options)


def _object_picture(folder: Path, obj, plan, T_table_camera: np.ndarray) -> Path:
    """The report's picture of one object with its transferred grasps (and the executed pose)."""
    from . import report

    grasps = [
        (c.grasp.pose, c.grasp.width, c.grasp.name, c.rank_score if c.rank_score >= 0 else float("nan"))
        for c in plan.candidates
    ]
    highlight = None
    if plan.ok():
        # The executed pose (after the orientation search), named after its candidate.
        grasps.append(
            (
                plan.T_camera_grasp,
                plan.grasp.width,
                f"{plan.grasp.name} (executed)",
                plan.candidates[plan.chosen].rank_score,
            )
        )
        highlight = len(grasps) - 1
    return report.plot_object_grasps(
        folder / f"object_{obj.category}.png",
        obj.cloud,
        grasps,
        title=f"{obj.name}: {plan.status}",
        highlight=highlight,
        T_plot_data=T_table_camera,
        score_label="isotropy Q",
    )


class _Pictures:
    """The report's object pictures drawn in a thread of the driver while the batch runs: for each
    category the first object, in task order, whose plan has candidates (write_demo_report's choice),
    as soon as it and the objects before it are back."""

    def __init__(self, folder: Path, tasks: list, T_camera_table: np.ndarray):
        from concurrent.futures import ThreadPoolExecutor

        self.folder, self.T_table_camera = folder, np.linalg.inv(T_camera_table)
        self.tasks = tasks
        self.of_category: dict[str, list[int]] = {}
        for k, (c, _) in enumerate(tasks):
            self.of_category.setdefault(c, []).append(k)
        self.seen = {c: 0 for c in self.of_category}  # tasks of the category known to have no candidates
        self.back: dict[int, tuple] = {}
        self.drawing: dict[str, Any] = {}
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="demo-pictures")

    def add(self, k: int, output) -> None:
        _, summary, obj = output
        self.back[k] = (obj, summary)
        c = self.tasks[k][0]
        order = self.of_category[c]
        while c not in self.drawing and self.seen[c] < len(order) and order[self.seen[c]] in self.back:
            o, plan = self.back[order[self.seen[c]]]
            if plan.candidates:
                self.drawing[c] = self.pool.submit(_object_picture, self.folder, o, plan, self.T_table_camera)
            else:
                self.seen[c] += 1

    def finish(self) -> dict[str, Path]:
        """category -> its picture, once all are drawn (raises what drawing one raised)."""
        self.pool.shutdown(wait=True)
        return {c: f.result() for c, f in self.drawing.items()}


def write_demo_report(folder: Path, res: DemoResult, demo, plans, pictures: Optional[dict] = None) -> Path:
    """The report folder: index.md/index.html with the tables and pictures. `plans`: (object, plan)
    per object in task order; `pictures`: object pictures already drawn into `folder` (category ->
    file, as run_demo draws them while its workers run); the others are drawn here."""
    from . import report

    folder.mkdir(parents=True, exist_ok=True)
    labels = list(res.categories)
    images = {
        "confusion": report.plot_confusion(
            folder / "confusion.png", res.confusion, labels, "Category recognition (CPD residual)"
        )
    }
    stages = {s: [r.timings[s] for r in res.objects if s in r.timings] for s in STAGES}
    images["timings"] = report.plot_timings(folder / "timings.png", {k: v for k, v in stages.items() if v})
    T_table_camera = np.linalg.inv(demo.T_camera_table)
    object_images = []
    shown = set()
    for obj, plan in plans:
        if obj.category in shown or not plan.candidates:
            continue
        shown.add(obj.category)
        if pictures and obj.category in pictures:
            object_images.append(pictures[obj.category])
        else:
            object_images.append(_object_picture(folder, obj, plan, T_table_camera))
    h2, r2 = category_table(res)
    h3, r3 = timing_table(res)
    sections = [
        report.Section(
            "Summary",
            text=(
                f"{len(res.objects)} objects in {len(res.categories)} categories, one template each.\n\n"
                f"- classification accuracy: **{100 * res.accuracy:.2f}%** (paper: 94.17%)\n"
                f"- objects with an executable grasp: **{100 * res.executable_rate:.1f}%**\n"
                + (
                    f"- grasp success in physics (graspxfer.sim, chosen grasp on the true mesh): "
                    f"**{100 * res.physics_rate:.1f}%** = {20 * res.physics_rate:.1f}/20 (paper, real robot: 18.8/20)\n"
                    if res.physics_rate is not None
                    else ""
                )
                + f"- robot: FANUC LR Mate 200iD/7L; median time per object: "
                f"{1e3 * float(np.median([r.timings.get('total', 0) for r in res.objects])):.0f} ms"
            ),
            images=[images["confusion"]],
        ),
        report.Section("Per category (Table II)", table=(h2, r2)),
    ]
    if res.physics_rate is not None:
        sections.append(
            report.Section(
                "Grasp execution in physics (graspxfer.sim)",
                text=(
                    "Each object's chosen grasp executed in MuJoCo on its true mesh at its true pose: approach, close "
                    "(force-limited), lift 0.2 m, shake about two axes. Paper (real robot): 18.8 of 20 trials."
                ),
                table=physics_table(res),
            )
        )
        failed = [[r.name, r.physics, r.physics_message] for r in res.objects if r.physics != "success"]
        if failed:
            sections.append(
                report.Section("Grasps that failed in physics", table=(["object", "outcome", "why"], failed))
            )
    if res.example is not None:
        h1, r1 = quality_table(res.example["plan"])
        sections.append(report.Section(f"Transferred grasps of {res.example['object'].name} (Table I)", table=(h1, r1)))
    sections.append(report.Section("Objects with their transferred grasps", images=object_images))
    sections.append(report.Section("Time per stage", table=(h3, r3), images=[images["timings"]]))
    return report.write_report(folder, "graspxfer demo", sections)
