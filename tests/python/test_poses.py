"""One check of a 4x4 pose for every Python entry point (graspxfer._poses.checked_pose): the
simulator, the report and the cell's transform files refuse the same bad poses in the same words,
each with its own argument name and error type."""

from __future__ import annotations

import numpy as np
import pytest

import graspxfer
from graspxfer import cell
from graspxfer._poses import checked_pose

BAD = [
    (np.diag([1.0, 1.0, 2.0, 1.0]), "the rotation part is not a rotation"),  # a scaled axis
    (np.diag([1.0, 1.0, -1.0, 1.0]), "the rotation part is not a rotation"),  # a reflection
    (np.full((4, 4), np.nan), "not all finite"),
    (np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]]), "the last row must be"),
]


@pytest.mark.parametrize("T, words", BAD)
def test_the_helper_names_the_argument_and_what_is_wrong(T, words):
    with pytest.raises(ValueError, match=f"^pose: {words}"):
        checked_pose(T, "pose")
    with pytest.raises(graspxfer.ConfigError, match=f"^where: {words}"):
        checked_pose(T, "where", error=graspxfer.ConfigError)


@pytest.mark.parametrize("T, words", BAD)
def test_the_cell_file_reader_refuses_them_in_the_same_words(T, words):
    text = " ".join(repr(float(v)) for v in T.reshape(-1))
    with pytest.raises(graspxfer.ConfigError, match=words):
        cell.parse_transform(text)


@pytest.mark.parametrize("T, words", BAD)
def test_the_simulator_option_check_refuses_them_in_the_same_words(T, words):
    from graspxfer.sim._sim_options import _pose

    with pytest.raises(ValueError, match=f"^T_world_grasp: {words}"):
        _pose(T, "T_world_grasp")


def test_a_rotation_and_its_rounding_pass():
    a = 0.3
    T = np.eye(4)
    T[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
    T[:3, 3] = [0.1, -0.2, 0.3]
    assert np.array_equal(checked_pose(T, "T"), T)
    assert np.array_equal(checked_pose(T.tolist(), "T"), T)
    nudged = T.copy()
    nudged[0, 0] += 1e-7  # within the tolerance: a pose read from a file with 7 digits
    assert np.array_equal(checked_pose(nudged, "T"), nudged)
    with pytest.raises(ValueError, match=r"T: expected a \(4, 4\) pose, got shape \(3, 3\)"):
        checked_pose(np.eye(3), "T")
    with pytest.raises(ValueError, match="T: expected a .4, 4. pose, got str"):
        checked_pose("a pose", "T")
