"""Grasp execution in physics (graspxfer.sim): the issue's self-checks with numbers, the result's
fields, the decomposition cache, determinism and bad input. Needs mujoco (the [sim] extra)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import graspxfer
from shapes import top_down

sim = pytest.importorskip("graspxfer.sim", reason="graspxfer.sim (the [sim] extra) could not be imported")
pytest.importorskip("mujoco", reason="graspxfer.sim needs mujoco: pip install 'graspxfer[sim]'")


BOX = sim.meshes._box([0.05, 0.05, 0.05], sim.meshes._pose(t=[0, 0, 0.025]))  # 5 cm cube on the table
CYLINDER = sim.meshes._cylinder(0.03, 0.0, 0.12, np.eye(4), k=32)  # 6 cm wide, 12 cm tall


@pytest.fixture()
def options(tmp_path) -> sim.SimOptions:
    return sim.SimOptions(cache_dir=str(tmp_path / "cache"))


def test_centred_grasp_lifts_the_box(options):
    r = sim.simulate_grasp(BOX, np.eye(4), top_down([0, 0, 0.025]), 0.05, graspxfer.GripperModel(), options)
    assert r.success and r.outcome == "success", r.message
    assert r.lift_height == pytest.approx(0.2, abs=0.01)  # rose with the gripper
    assert r.slip < 0.005  # stayed put between the pads
    assert 0.047 < r.opening < 0.0505  # closed on the 5 cm box
    assert r.mass == pytest.approx(1000 * 0.05**3, rel=1e-6)  # density x volume
    assert r.push < 1e-3
    assert r.sim_time > 2.0 and r.wall_time > 0
    assert set(r.phases) == {"settle", "approach", "close", "lift", "shake"}
    assert set(r.to_dict()) >= {"success", "outcome", "message", "lift_height", "slip", "sim_time", "wall_time"}


def test_grasp_beside_the_box_misses(options):
    # The same grasp 3 cm clear of the box's side face (centre 2.5 + 3 = 5.5 cm from the box's centre).
    r = sim.simulate_grasp(BOX, np.eye(4), top_down([0.055, 0, 0.025]), 0.05, None, options)
    assert not r.success and r.outcome == "missed", r.message
    assert r.lift_height == 0.0
    assert r.opening < 0.005  # the fingers closed on nothing


def test_heavy_smooth_cylinder_slips(options):
    options.density, options.friction = 8000.0, 0.1  # 2.7 kg steel-like, slippery: 2 x 0.1 x 100 N < 26 N
    r = sim.simulate_grasp(CYLINDER, np.eye(4), top_down([0, 0, 0.09]), 0.06, None, options)
    assert r.mass == pytest.approx(2.7, abs=0.1)
    assert not r.success and r.outcome == "slipped", r.message
    assert r.lift_height < 0.1
    # The same cylinder at the default friction (0.8) is held.
    options.friction = 0.8
    held = sim.simulate_grasp(CYLINDER, np.eye(4), top_down([0, 0, 0.09]), 0.06, None, options)
    assert held.success, held.message


def test_same_inputs_same_outcome(options):
    T_o = sim.meshes._pose(sim.meshes._rot([0, 0, 1], 0.3), [0.1, -0.05, 0.0])
    T_g = T_o @ top_down([0.0, 0.005, 0.03])
    a = sim.simulate_grasp(BOX, T_o, T_g, 0.05, None, options)
    s = sim.Simulator(BOX, None, options)
    b, c = s.run(T_o, T_g, 0.05), s.run(T_o, T_g, 0.05)
    for r in (b, c):
        assert (r.outcome, r.lift_height, r.slip, r.opening, r.push) == (
            a.outcome,
            a.lift_height,
            a.slip,
            a.opening,
            a.push,
        )
    assert a.success


def test_strict_protocol_holds_a_centred_box_and_drops_an_off_centre_heavy_bar(tmp_path):
    strict = sim.SimOptions.strict(cache_dir=str(tmp_path / "cache"))
    assert strict.shake_axes == ("x", "y", "approach") and strict.jerk == 0.02 and strict.durations["hold"] == 1.0
    r = sim.simulate_grasp(BOX, np.eye(4), top_down([0, 0, 0.025]), 0.05, None, strict)
    assert r.success and r.lifted, r.message
    default = sim.simulate_grasp(
        BOX, np.eye(4), top_down([0, 0, 0.025]), 0.05, None, sim.SimOptions(cache_dir=str(tmp_path / "cache"))
    )
    # The hold, the third shake axis and the jerk: 0.8 s + 0.4 s + 0.2 s more simulated time.
    assert r.sim_time - default.sim_time == pytest.approx(0.8 + 0.4 + 0.2, abs=0.01)
    # A 30 cm steel bar (2.1 kg) gripped off its middle: the stricter protocol moves it further in
    # the pads; gripped further out, it is lifted, then drops, and the result says both.
    bar = sim.meshes._box([0.30, 0.03, 0.03], sim.meshes._pose(t=[0, 0, 0.015]))
    steel = dict(cache_dir=str(tmp_path / "cache"), density=7800.0)
    T_g = top_down([0.06, 0, 0.015])
    a = sim.simulate_grasp(bar, np.eye(4), T_g, 0.03, None, sim.SimOptions(**steel))
    b = sim.simulate_grasp(bar, np.eye(4), T_g, 0.03, None, sim.SimOptions.strict(**steel))
    assert a.success and b.success, (a.message, b.message)
    assert b.slip > a.slip + 0.002  # about 15 -> 20 mm
    weak = sim.simulate_grasp(bar, np.eye(4), T_g, 0.03, None, sim.SimOptions.strict(grip_force=40.0, **steel))
    assert weak.lifted and not weak.success and weak.outcome == "dropped" and "jerk" in weak.message, weak.message


def test_friction_and_mass_are_drawn_per_run_from_their_ranges(options):
    options.friction_range = (0.3, 0.9)
    options.mass_range = (0.5, 2.0)
    s = sim.Simulator(BOX, None, options)
    runs = [s.run(np.eye(4), top_down([0, 0, 0.025]), 0.05, seed=k) for k in range(3)]
    m0 = 1000 * 0.05**3
    for r in runs:
        assert 0.3 <= r.friction <= 0.9 and 0.5 * m0 <= r.mass <= 2.0 * m0
    assert len({r.friction for r in runs}) == 3
    again = s.run(np.eye(4), top_down([0, 0, 0.025]), 0.05, seed=1)  # the same seed: the same draw and outcome
    assert (again.friction, again.mass, again.outcome, again.slip) == (
        runs[1].friction,
        runs[1].mass,
        runs[1].outcome,
        runs[1].slip,
    )
    # Without ranges nothing is drawn: the options' friction and the mesh's mass.
    fixed = sim.Simulator(BOX, None, sim.SimOptions(cache_dir=options.cache_dir)).run(
        np.eye(4), top_down([0, 0, 0.025]), 0.05
    )
    assert fixed.friction == 0.8 and fixed.mass == pytest.approx(m0)


def test_table_collision(options):
    # Fingertips 1 cm beyond the centre: a grasp centre 5 mm above the table puts them 5 mm into it.
    r = sim.simulate_grasp(BOX, np.eye(4), top_down([0, 0, 0.005]), 0.05, None, options)
    assert r.outcome == "collision" and "table" in r.message


def _rising(angle: float, centre) -> np.ndarray:
    """Side grasp across y: the approach along +x turned by `angle` upwards (it comes from below the
    grasp's height onto it)."""
    a = np.array([np.cos(angle), 0.0, np.sin(angle)])
    T = np.eye(4)
    T[:3, 1] = [0, 1, 0]
    T[:3, 2] = a
    T[:3, 0] = np.cross(T[:3, 1], a)
    T[:3, 3] = centre
    return T


def test_pre_grasp_of_a_rising_approach_stays_above_the_table(options):
    """A side grasp 6 cm up the 12 cm cylinder whose approach rises 10 degrees: its pre-grasp 10 cm
    back would put the palm 6 mm below the table's surface; the pre-grasp comes in (to 7.1 cm) so
    the approach starts above the table, and the cylinder is held. At 30 degrees the palm is in the
    table at the grasp itself: still a collision."""
    T = _rising(np.deg2rad(10.0), [0.0, 0.0, 0.06])
    s = sim.Simulator(CYLINDER, None, options)
    assert s._backoff(T, s.gripper.opening(0.06)) == pytest.approx(0.071, abs=0.002)
    r = s.run(np.eye(4), T, 0.06)
    assert r.success, r.message
    steep = s.run(np.eye(4), _rising(np.deg2rad(30.0), [0.0, 0.0, 0.06]), 0.06)
    assert steep.outcome == "collision" and "table" in steep.message
    # Without shortening (min_backoff = backoff) the 10-degree approach starts in the table.
    fixed = sim.SimOptions(cache_dir=options.cache_dir, min_backoff=0.10)
    late = sim.Simulator(CYLINDER, None, fixed).run(np.eye(4), T, 0.06)
    assert late.outcome == "collision" and "on the approach" in late.message


def test_decomposition_is_cached(tmp_path, monkeypatch):
    cup = sim.make_object("cup", 1).mesh
    opts = sim.DecompositionOptions()
    first = sim.decompose(cup.vertices, cup.faces, opts, cache=tmp_path)
    assert not first.cached and first.path.exists() and len(first.parts) > 10
    assert "grid" in first.methods  # the cup's body is concave
    # A second call reads the pieces back: computing again would fail.
    dmod = sys.modules["graspxfer.sim.decompose"]  # the module (the package's `decompose` is the function)
    monkeypatch.setattr(dmod, "_compute", lambda *a, **k: pytest.fail("decomposition recomputed"))
    second = sim.decompose(cup.vertices, cup.faces, opts, cache=tmp_path)
    assert second.cached and second.key == first.key and second.seconds == 0.0
    assert all(np.array_equal(p, q) for p, q in zip(first.parts, second.parts))
    # The environment variable picks the folder; another mesh has another key.
    monkeypatch.setenv("GRASPXFER_CACHE_DIR", str(tmp_path / "env"))
    assert sim.cache_dir() == tmp_path / "env"
    assert sim.mesh_hash(BOX.vertices, BOX.faces) != sim.mesh_hash(cup.vertices, cup.faces)


def _inside_any(parts, point) -> bool:
    from scipy.spatial import ConvexHull

    for part in parts:
        eq = ConvexHull(part).equations
        if np.all(eq[:, :3] @ point + eq[:, 3] <= 1e-9):
            return True
    return False


def test_grid_pieces_merge_without_filling_the_cavity():
    """Merging neighbouring grid cubes gives fewer pieces on a cup (several times fewer without the
    bulge bound), keeps its volume within a few percent and leaves the inside of the cup empty."""
    from scipy.spatial import ConvexHull

    cup = sim.make_object("cup", 1).mesh
    cut = sim.decompose(
        cup.vertices, cup.faces, sim.DecompositionOptions(method="grid", merge_tolerance=0.0), cache=False
    )
    merged = sim.decompose(cup.vertices, cup.faces, sim.DecompositionOptions(method="grid"), cache=False)
    loose = sim.decompose(
        cup.vertices, cup.faces, sim.DecompositionOptions(method="grid", merge_max_bulge=float("inf")), cache=False
    )
    assert len(loose.parts) * 3 <= len(cut.parts), (len(loose.parts), len(cut.parts))
    # 261 cells -> 155 pieces with the default 0.5 mm bulge bound (65 without): the curved wall keeps more cells.
    assert len(merged.parts) * 1.5 <= len(cut.parts), (len(merged.parts), len(cut.parts))
    volume = lambda parts: sum(ConvexHull(p).volume for p in parts)  # noqa: E731
    assert volume(merged.parts) <= 1.06 * volume(cut.parts)
    # The cup's opening faces +z: a point on its axis, half-way up, is in the cavity.
    lo, hi = cup.vertices.min(axis=0), cup.vertices.max(axis=0)
    body = cup.vertices[cup.vertices[:, 2] > lo[2] + 0.3 * (hi[2] - lo[2])]
    axis_xy = 0.5 * (body[:, :2].min(axis=0) + body[:, :2].max(axis=0))
    inside = np.r_[axis_xy, lo[2] + 0.6 * (hi[2] - lo[2])]
    assert not _inside_any(cut.parts, inside)
    assert not _inside_any(merged.parts, inside)


def _outside_cells(parts, cells) -> float:
    """The largest distance of a piece's hull surface (a 28-point grid on each facet) beyond the
    facet planes of the nearest grid cell: how far merging moved the surface outwards, m."""
    from scipy.spatial import ConvexHull

    eqs = [ConvexHull(c).equations for c in cells]
    worst = 0.0
    for p in parts:
        t = p[ConvexHull(p).simplices]
        x = np.concatenate(
            [
                t[:, 0] + u * (t[:, 1] - t[:, 0]) + w * (t[:, 2] - t[:, 0])
                for u, w in [(i / 6, j / 6) for i in range(7) for j in range(7 - i)]
            ]
        )
        d = np.full(len(x), np.inf)
        for e in eqs:
            d = np.minimum(d, np.maximum(0.0, (x @ e[:, :3].T + e[:, 3]).max(axis=1)))
        worst = max(worst, float(d.max()))
    return worst


def test_merged_pieces_of_a_thin_bent_cable_bulge_at_most_half_a_millimetre():
    """A cable adapter's 5-7 mm cable bends; merging its cells within 5 % of their volume alone
    let a hull reach 1.6 mm beyond them (a quarter of the cable's diameter, where the pads press);
    the bulge bound keeps every merged hull within 0.5 mm (0.55 on this test's finer facet grid)."""
    cable = sim.make_object("cable_adapter", 1).mesh

    def grid(**kw):
        return sim.decompose(
            cable.vertices, cable.faces, sim.DecompositionOptions(method="grid", **kw), cache=False
        ).parts

    cells = grid(merge_tolerance=0.0)
    loose, bounded = grid(merge_max_bulge=float("inf")), grid()
    assert _outside_cells(loose, cells) > 1.2e-3
    assert _outside_cells(bounded, cells) <= 0.55e-3
    assert len(loose) < len(bounded) < 0.5 * len(cells)  # 12 < 15 < 38 / 2: still merged
    with pytest.raises(ValueError, match="merge_max_bulge"):
        sim.decompose(cable.vertices, cable.faces, sim.DecompositionOptions(merge_max_bulge=-1.0), cache=False)


def test_convex_mesh_is_its_own_hull(tmp_path):
    d = sim.decompose(BOX.vertices, BOX.faces, cache=False)
    assert d.methods == ["convex"] and len(d.parts) == 1 and d.path is None


def test_missing_mujoco_raises_library_error(monkeypatch, hide_module):
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)
    hide_module("mujoco")
    with pytest.raises(sim.MissingDependencyError, match=r"pip install 'graspxfer\[sim\]'") as e:
        sim.simulate_grasp(BOX, np.eye(4), top_down([0, 0, 0.025]), 0.05)
    assert isinstance(e.value, graspxfer.Error) and isinstance(e.value, ImportError)
    assert not sim.available()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(width=0.0), "width: expected a finite number > 0"),
        (dict(width=-0.01), "width: expected a finite number > 0"),
        (dict(width=float("nan")), "width: expected a finite number > 0"),
        (dict(T_world_grasp=np.diag([1.0, 1.0, 2.0, 1.0])), "T_world_grasp: the rotation part is not a rotation"),
        (dict(T_world_grasp=np.diag([1.0, 1.0, -1.0, 1.0])), "T_world_grasp: the rotation part is not a rotation"),
        (dict(T_world_object=np.full((4, 4), np.nan)), "T_world_object: not all finite"),
        (dict(T_world_object=np.eye(3)), r"T_world_object: expected a \(4, 4\) pose"),
        (dict(mesh=(BOX.vertices * 1000, BOX.faces)), "in mm"),
        (dict(mesh=(np.full((8, 3), np.nan), BOX.faces)), "mesh.vertices: not all finite"),
        (dict(mesh="box.obj"), "mesh: expected an object with .vertices and .faces"),
    ],
)
def test_bad_input_raises_value_error(kwargs, match, options):
    args = dict(mesh=BOX, T_world_object=np.eye(4), T_world_grasp=top_down([0, 0, 0.025]), width=0.05)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        sim.simulate_grasp(args["mesh"], args["T_world_object"], args["T_world_grasp"], args["width"], None, options)


@pytest.mark.parametrize(
    "field, value",
    [
        ("grip_force", 0.0),
        ("friction", -1.0),
        ("timestep", float("nan")),
        ("density", float("inf")),
        ("mass", -1.0),
        ("shake_axes", ("z",)),
        ("jerk", -0.01),
        ("jerk", 1.0),
        ("jerk_time", 0.0),
        ("friction_range", (0.9, 0.3)),
        ("friction_range", (0.0, 1.0)),
        ("mass_range", "heavy"),
        ("random_seed", -1),
    ],
)
def test_bad_options_raise_value_error(field, value):
    opts = sim.SimOptions()
    setattr(opts, field, value)
    with pytest.raises(ValueError, match=f"options.{field}"):
        opts.validate()


# ----------------------------------------------------------------------------------------------
# Planner output in the cell: frames, demo table and the simulate command


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """A toy manipulator (convex parts: a quick decomposition) planned by the demo's planner."""
    from graspxfer import demo

    d = sim.make_demo(seed=0, n_per_category=1)
    obj = next(o for o in d.test_objects if o.category == "toy_manipulator")
    config = demo.demo_config(d.T_camera_table)
    planner = graspxfer.Planner(demo.demo_database(d.templates), graspxfer.Robot.fanuc_lr_mate_200id_7l(), config)
    plan = planner.plan(np.ascontiguousarray(obj.cloud), np.ascontiguousarray(obj.normals))
    assert plan.ok(), plan.message
    return d, obj, plan, config


def test_planned_grasp_holds_in_the_demo_frames(planned, tmp_path):
    from graspxfer.sim import plans

    d, obj, plan, config = planned
    T_wo = plans.world_from_camera(d.T_camera_table, obj.T_camera_object)
    # The object rests on the table: its lowest vertex at z = 0 in the cell's world.
    assert (obj.mesh.vertices @ T_wo[:3, :3].T + T_wo[:3, 3])[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    opts = sim.SimOptions(cache_dir=str(tmp_path))
    r = plans.simulate_plan(obj.mesh, obj.T_camera_object, d.T_camera_table, plan, config.gripper, opts)
    assert r.success, r.message
    # The same grasp with the frames mixed up (camera pose used as the world) misses or collides.
    bad = sim.Simulator(obj.mesh, config.gripper, opts).run(T_wo, plan.T_camera_grasp, plan.grasp.width)
    assert not bad.success


def test_simulate_command_replays_a_plan(planned, tmp_path, capsys):
    from graspxfer import cli

    d, obj, plan, config = planned
    (tmp_path / "plan.json").write_text(plan.to_json())
    # The mesh as the camera sees it (the plan's frame), written as OBJ.
    v = obj.mesh.vertices @ obj.T_camera_object[:3, :3].T + obj.T_camera_object[:3, 3]
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in v] + [
        f"f {a + 1} {b + 1} {c + 1}" for a, b, c in obj.mesh.faces
    ]
    (tmp_path / "object.obj").write_text("\n".join(lines) + "\n")
    # The plan's base frame has z up (the demo's table is level with the robot base).
    rc = cli.main(["simulate", "--mesh", str(tmp_path / "object.obj"), "--plan", str(tmp_path / "plan.json"), "--json"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert '"outcome": "success"' in out
    # A picture strip when MuJoCo can render offscreen; otherwise a note and the same outcome.
    rc = cli.main(
        [
            "simulate",
            "--mesh",
            str(tmp_path / "object.obj"),
            "--plan",
            str(tmp_path / "plan.json"),
            "--picture",
            str(tmp_path / "phases.png"),
        ]
    )
    captured = capsys.readouterr()
    assert rc == 0 and captured.out.startswith("success")
    assert ("phases pictured" in captured.err and (tmp_path / "phases.png").exists()) or "no picture" in captured.err
    # A plan with nothing chosen is a one-line error, exit status 2.
    (tmp_path / "empty.json").write_text('{"status": "no_feasible_grasp", "chosen": null}')
    assert cli.main(["simulate", "--mesh", str(tmp_path / "object.obj"), "--plan", str(tmp_path / "empty.json")]) == 2
    assert "no chosen grasp" in capsys.readouterr().err
