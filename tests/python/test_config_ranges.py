"""Values no cell has are refused where the config is read, naming the field; a plan that says ok
reaches its pose (every IK answer is checked by forward kinematics)."""

import json
import re

import numpy as np
import pytest

import graspxfer
from hardening_helpers import config_tree

FAR_CAMERA = [[1, 0, 0, 1e300], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


@pytest.mark.parametrize(
    "key,value,field",
    [
        ("gripper.finger_tip", -0.01, "finger_tip"),
        ("gripper.finger_tip", 0.2, "finger_tip"),  # beyond the 50 mm finger
        ("gripper.max_opening", 1e300, "max_opening"),
        ("gripper.finger_length", 1e300, "finger_length"),
        ("gripper.clearance", 5.0, "clearance"),
        ("T_base_camera", FAR_CAMERA, "T_base_camera"),
        ("segmentation.container_score", 5.0, "container_score"),
        ("orientation_search.min_tip_reach", 10.0, "min_tip_reach"),
        ("recognition.max_size_ratio", -1.0, "max_size_ratio"),
        ("recognition.max_size_ratio", 0.5, "max_size_ratio"),
        ("recognition.align.coarse_sigma2", 1e300, "coarse_sigma2"),
        ("ik.position_tolerance", 1.0, "position_tolerance"),
        ("ik.orientation_tolerance", 1.0, "orientation_tolerance"),
    ],
)
def test_values_no_cell_has_are_refused_at_load_naming_the_field(tmp_path, key, value, field):
    p = tmp_path / "cell.json"
    p.write_text(json.dumps(config_tree(key, value)))
    with pytest.raises(graspxfer.ConfigError) as e:
        graspxfer.PlannerConfig.load(p)
    assert "cell.json" in str(e.value) and field in str(e.value), str(e.value)


def test_the_bounds_leave_every_shipped_and_default_value_valid(tmp_path):
    from pathlib import Path

    cell = Path(__file__).resolve().parents[2] / "examples" / "cell.yaml"
    graspxfer.PlannerConfig.load(cell).validate()
    graspxfer.PlannerConfig().validate()
    c = graspxfer.PlannerConfig()
    c.gripper.finger_tip = 0.0  # the edges of each range are valid
    c.gripper.finger_tip = c.gripper.finger_length
    c.recognition.max_size_ratio = 0.0
    c.recognition.max_size_ratio = 1.0
    c.ik.position_tolerance = 1e-3
    c.ik.orientation_tolerance = 1e-2
    c.validate()


def test_ik_refuses_a_tolerance_that_would_miss_the_pose_and_every_answer_reaches_it():
    robot = graspxfer.Robot.fanuc_lr_mate_200id_7l()
    rng = np.random.default_rng(3)
    lo, hi = robot.lower_limits, robot.upper_limits
    with pytest.raises(ValueError, match="position_tolerance"):
        robot.ik(robot.fk(0.5 * (lo + hi)), position_tolerance=1.0)
    with pytest.raises(ValueError, match="orientation_tolerance"):
        robot.ik(robot.fk(0.5 * (lo + hi)), orientation_tolerance=0.5)
    solved = 0
    for method in ("auto", "dls", "kdl_nr"):
        for _ in range(10):
            T = robot.fk(rng.uniform(0.8 * lo, 0.8 * hi))
            for tol in (1e-8, 1e-3):
                r = robot.solve_ik(T, method=method, position_tolerance=tol, orientation_tolerance=tol)
                if not r.ok:
                    continue
                solved += 1
                # The answer reaches the pose within the tolerance it was asked for, by forward kinematics.
                T_q = robot.fk(r.q)
                assert np.linalg.norm(T_q[:3, 3] - T[:3, 3]) <= tol * (1 + 1e-9)
                R = T_q[:3, :3].T @ T[:3, :3]
                angle = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
                assert angle <= tol + 1e-7
                assert r.position_error <= tol and r.orientation_error <= tol
    assert solved >= 40


# ---------------------------------------------------------------- one range per field, one message form
def _numeric_leaves(node, path=()):
    """(dotted path, value) of every number and list of numbers in a config tree."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _numeric_leaves(v, path + (k,))
    elif isinstance(node, bool) or node is None or isinstance(node, str):
        return
    elif isinstance(node, (int, float)) or (isinstance(node, list) and node):
        yield path, node


def _far_outside(value):
    """Values no range of a cell admits: huge and hugely negative, of the value's own shape."""
    if isinstance(value, list):
        if isinstance(value[0], list):  # a matrix: every entry scaled far out
            return [[[x * 1e9 + 1e9 for x in row] for row in value]]
        return [[-1e9] * len(value), [1e9] * len(value)]
    if isinstance(value, int):
        return [-(10**9), 10**9]
    return [-1e9, 1e9]


def test_every_out_of_range_value_of_the_cell_file_names_its_dotted_field_in_one_form(tmp_path):
    """Each range is written once, in the field lists (cpp/src/*/fields.hpp), and one checker reads
    them: for every number of examples/cell.yaml, a value far outside is refused at load as
    "<file>: <dotted field>: must be ... (got ...)", or, for a value of the wrong kind, as
    "<file>: <dotted field>: ..." (the reader)."""
    from pathlib import Path

    cell = Path(__file__).resolve().parents[2] / "examples" / "cell.yaml"
    tree = json.loads(graspxfer.PlannerConfig.load(cell).to_json())
    p = tmp_path / "c.json"
    checked, refused, accepted = 0, 0, []
    for path, value in _numeric_leaves(tree):
        dotted = ".".join(path)
        any_refused = False
        for bad in _far_outside(value):
            t = json.loads(json.dumps(tree))
            node = t
            for k in path[:-1]:
                node = node[k]
            node[path[-1]] = bad
            p.write_text(json.dumps(t))
            checked += 1
            try:
                graspxfer.PlannerConfig.load(p)
            except graspxfer.ConfigError as e:
                msg = str(e)
                any_refused = True
                refused += 1
                assert msg.startswith(f"{p}: "), msg
                field = msg[len(f"{p}: ") :].split(": ", 1)[0]
                # The field named is the one set, or the one a rule ties it to (min <= max, the
                # supervoxel seed above the voxel).
                assert field == dotted or field.rsplit(".", 1)[0] == dotted.rsplit(".", 1)[0], (dotted, msg)
                is_matrix = isinstance(value, list) and isinstance(value[0], list)  # poses: check_pose's words
                if field == dotted and not is_matrix:
                    assert re.fullmatch(r".+: must be .+ \(got -?[0-9.e+]+\)", msg), msg
        if not any_refused:
            accepted.append(dotted)
    # Directions, viewpoints and the table plane may lie anywhere finite; everything else has a range.
    assert set(accepted) <= {
        "completion.viewpoint",
        "recognition.viewpoint",
        "orientation_search.approach_cone_axis",
        "segmentation.plane_axis",
        "segmentation.roi.center",
        "segmentation.viewpoint",
        "table_plane",
    }, accepted
    assert checked >= 250 and refused >= 175, (checked, refused)
