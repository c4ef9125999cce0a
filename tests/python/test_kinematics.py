"""Robot kinematics from Python: FK references and an independent oracle, IK round trips, seeds,
unreachable poses, the TCP offset, general chains and bad URDFs."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import graspxfer
from graspxfer import Robot
from graspxfer.kinematics import FANUC_LR_MATE_200ID_7L_URDF, IkMethod, IkStatus
from shapes import FANUC_JOINTS, rodrigues

DEG = np.pi / 180


def fanuc_fk_oracle(q) -> np.ndarray:
    """base_link -> tool0 written directly from the issue's table, without URDF or KDL."""
    T = np.eye(4)
    for (xyz, axis), angle in zip(FANUC_JOINTS, q):
        A = np.eye(4)
        A[:3, 3] = xyz
        A[:3, :3] = rodrigues(axis, angle)
        T = T @ A
    tool0 = np.eye(4)
    tool0[:3, :3] = rodrigues((0, 1, 0), -np.pi / 2) @ rodrigues((1, 0, 0), np.pi)  # rpy (pi, -pi/2, 0)
    return T @ tool0


@pytest.fixture(scope="module")
def fanuc() -> Robot:
    return Robot.fanuc_lr_mate_200id_7l()


def chain_urdf(joints, name="test_arm") -> str:
    """joints: (type, xyz, rpy, axis, lower, upper) tuples, base -> l1 -> l2 ..."""
    links = "".join(f"<link name='l{i + 1}'/>" for i in range(len(joints)))
    body = ""
    for i, (kind, xyz, rpy, axis, lo, hi) in enumerate(joints):
        parent = f"l{i}" if i else "base"
        body += f"<joint name='j{i + 1}' type='{kind}'><parent link='{parent}'/><child link='l{i + 1}'/>"
        body += f"<origin xyz='{xyz}' rpy='{rpy}'/>"
        if kind != "fixed":
            body += f"<axis xyz='{axis}'/>"
        if kind in ("revolute", "prismatic"):
            body += f"<limit lower='{lo}' upper='{hi}' effort='0' velocity='0'/>"
        body += "</joint>"
    return f"<robot name='{name}'><link name='base'/>{links}{body}</robot>"


def ur5_like() -> str:
    """UR5 link offsets: no spherical wrist, so IK is numeric."""
    h, t = np.pi / 2, 2 * np.pi
    return chain_urdf(
        [
            ("revolute", "0 0 0.089159", "0 0 0", "0 0 1", -t, t),
            ("revolute", "0 0.13585 0", f"0 {h} 0", "0 1 0", -t, t),
            ("revolute", "0 -0.1197 0.425", "0 0 0", "0 1 0", -np.pi, np.pi),
            ("revolute", "0 0 0.39225", f"0 {h} 0", "0 1 0", -t, t),
            ("revolute", "0 0.093 0", "0 0 0", "0 0 1", -t, t),
            ("revolute", "0 0 0.09465", "0 0 0", "0 1 0", -t, t),
            ("fixed", "0 0.0823 0", f"0 0 {h}", "", 0, 0),
        ]
    )


# ------------------------------------------------------------------ FK


def test_fanuc_reference_fk(fanuc):
    T0 = fanuc.fk(np.zeros(6))
    np.testing.assert_allclose(T0[:3, 3], [0.55, 0, 0.805], atol=1e-12)
    np.testing.assert_allclose(T0[:3, :3], [[0, 0, 1], [0, -1, 0], [1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(
        fanuc.fk([0.3, -0.4, 0.5, 1.0, -0.7, 2.0])[:3, 3], [0.177289, 0.009447, 1.116641], atol=1e-6
    )
    np.testing.assert_allclose(fanuc.fk([np.pi / 2, 0, 0, 0, -np.pi / 2, 0])[:3, 3], [0.0, 0.47, 0.725], atol=1e-12)
    # These two references come from joint values printed rounded to 4 decimals (see the C++ test):
    # FK of the printed values is within the rounding's effect, and exact against the oracle.
    qa = [0.8127, -0.5917, -1.0194, -3.2065, 1.3669, 5.1868]
    qb = [2.1209, -1.6017, 2.3822, -2.1511, 1.5847, 0.521]
    np.testing.assert_allclose(fanuc.fk(qa)[:3, 3], [0.122527, 0.136812, 0.475002], atol=3e-5)
    np.testing.assert_allclose(fanuc.fk(qb)[:3, 3], [0.410023, -0.540673, 0.009711], atol=3e-5)
    np.testing.assert_allclose(fanuc.fk(qa), fanuc_fk_oracle(qa), atol=1e-12)
    np.testing.assert_allclose(fanuc.fk(qb), fanuc_fk_oracle(qb), atol=1e-12)


def test_fanuc_fk_matches_independent_oracle(fanuc):
    for seed in range(200):
        q = fanuc.random_configuration(seed)
        np.testing.assert_allclose(fanuc.fk(q), fanuc_fk_oracle(q), atol=1e-12)


def test_fanuc_model_description(fanuc):
    assert fanuc.dof == 6
    assert fanuc.name == "fanuc_lrmate200id7l"
    assert (fanuc.base_link, fanuc.tip_link) == ("base_link", "tool0")
    assert fanuc.joint_names == [f"joint_{i}" for i in range(1, 7)]
    np.testing.assert_allclose(fanuc.lower_limits, np.array([-170, -100, -70, -190, -125, -360]) * DEG, atol=1e-15)
    np.testing.assert_allclose(fanuc.upper_limits, np.array([170, 145, 213, 190, 125, 360]) * DEG, atol=1e-15)
    assert fanuc.has_analytic_ik
    assert "dof=6" in repr(fanuc)


def test_shipped_file_is_the_embedded_model(fanuc):
    assert FANUC_LR_MATE_200ID_7L_URDF.read_text() == Robot.fanuc_lr_mate_200id_7l_urdf()
    from_file = Robot.from_urdf(FANUC_LR_MATE_200ID_7L_URDF, "base_link", "tool0")  # a Path works
    from_str = Robot.from_urdf(str(FANUC_LR_MATE_200ID_7L_URDF), "base_link", "tool0")
    for seed in range(10):
        q = fanuc.random_configuration(seed)
        np.testing.assert_array_equal(from_file.fk(q), fanuc.fk(q))
        np.testing.assert_array_equal(from_str.fk(q), fanuc.fk(q))


def test_fk_input_checks(fanuc):
    with pytest.raises(ValueError, match="expected 6 joint values"):
        fanuc.fk(np.zeros(5))
    with pytest.raises(ValueError, match="joint_2"):
        fanuc.fk([0, np.nan, 0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"shape \(dof,\)"):
        fanuc.fk(np.zeros((2, 6)))
    # Outside the limits is allowed (documented): fk is geometry, within_limits is the check.
    q = [3.5, 0, 0, 0, 0, 0]
    assert not fanuc.within_limits(q)
    assert fanuc.within_limits(np.zeros(6))
    np.testing.assert_allclose(fanuc.fk(q)[:2, 3], 0.55 * np.array([np.cos(3.5), np.sin(3.5)]), atol=1e-12)


def test_tool_centre_point(fanuc):
    robot = Robot.fanuc_lr_mate_200id_7l()
    T_tip_tcp = np.eye(4)
    T_tip_tcp[:3, :3] = rodrigues((1, 2, 3), 0.4)
    T_tip_tcp[:3, 3] = [0.01, -0.02, 0.15]
    robot.T_tip_tcp = T_tip_tcp
    np.testing.assert_allclose(robot.T_tip_tcp, T_tip_tcp, atol=1e-15)
    np.testing.assert_array_equal(fanuc.T_tip_tcp, np.eye(4))  # each Robot owns its TCP
    for seed in range(20):
        q = robot.random_configuration(seed)
        np.testing.assert_allclose(robot.fk(q), fanuc.fk(q) @ T_tip_tcp, atol=1e-14)
        T = robot.fk(q)
        back = robot.ik(T, seed=q)
        assert back is not None
        np.testing.assert_allclose(robot.fk(back), T, atol=1e-9)
    with pytest.raises(ValueError, match="T_tip_tcp"):
        robot.T_tip_tcp = 2 * np.eye(4)


# ------------------------------------------------------------------ IK


def test_ik_round_trips(fanuc):
    rng = np.random.default_rng(5)
    solved = 0
    n = 1000
    for _ in range(n):
        q = fanuc.random_configuration(int(rng.integers(2**63)))
        T = fanuc.fk(q)
        sol = fanuc.ik(T)
        if sol is None:
            continue
        solved += 1
        np.testing.assert_allclose(fanuc.fk(sol), T, atol=1e-9)
        assert fanuc.within_limits(sol)
        assert np.all(sol >= fanuc.lower_limits) and np.all(sol <= fanuc.upper_limits)
    assert solved >= 0.999 * n


def test_solve_ik_result(fanuc):
    q = fanuc.random_configuration(3)
    res = fanuc.solve_ik(fanuc.fk(q))
    assert res.ok and res.status == IkStatus.Solved
    assert res.method == IkMethod.Analytic
    assert 1 <= res.solutions <= 8
    assert res.position_error < 1e-9 and res.orientation_error < 1e-9
    assert res.seconds > 0
    assert "Solved" in repr(res)


def test_seed_picks_the_branch(fanuc):
    for seed in range(50):
        q = fanuc.random_configuration(seed)
        T = fanuc.fk(q)
        np.testing.assert_allclose(fanuc.ik(T, seed=q), q, atol=1e-8)
        # The wrist flip reaches the same pose; seeding with it returns it.
        flip = q.copy()
        flip[3] += -np.pi if flip[3] > 0 else np.pi
        flip[4] = -flip[4]
        flip[5] += -np.pi if flip[5] > 0 else np.pi
        np.testing.assert_allclose(fanuc.fk(flip), T, atol=1e-12)
        np.testing.assert_allclose(fanuc.ik(T, seed=flip), flip, atol=1e-8)


def test_unreachable_returns_none(fanuc):
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.0, 0.5]
    assert fanuc.ik(far) is None
    res = fanuc.solve_ik(far)
    assert res.status == IkStatus.Unreachable and not res.ok
    # Reachable only with joint_1 beyond a narrowed +-0.1 rad.
    xml = Robot.fanuc_lr_mate_200id_7l_urdf().replace(
        'lower="-2.9670597283903604" upper="2.9670597283903604"', 'lower="-0.1" upper="0.1"'
    )
    narrow = Robot.from_urdf_string(xml, "base_link", "tool0")
    T = narrow.fk([1.0, 0.2, 0.1, 0.3, 0.4, 0.5])
    assert narrow.ik(T) is None
    assert narrow.solve_ik(T).status == IkStatus.JointLimits


def test_ik_input_checks(fanuc):
    T = fanuc.fk(np.zeros(6))
    with pytest.raises(ValueError, match=r"T_base_tcp: expected shape \(4, 4\)"):
        fanuc.ik(np.eye(3))
    with pytest.raises(ValueError, match="T_base_tcp"):
        fanuc.ik(1.1 * T)
    with pytest.raises(ValueError, match="seed"):
        fanuc.ik(T, seed=[0, 0])
    with pytest.raises(ValueError, match="method"):
        fanuc.ik(T, method="newton")
    assert fanuc.ik(T, seed=[4, 0, 0, 0, 0, 0]) is not None  # a seed outside the limits is a preference


def test_methods_side_by_side(fanuc):
    n = 200
    rates = {}
    for method in ("auto", "dls", "kdl_nr", IkMethod.Dls):
        solved = 0
        for seed in range(n):
            T = fanuc.fk(fanuc.random_configuration(seed))
            q = fanuc.ik(T, method=method, position_tolerance=1e-6, orientation_tolerance=1e-6, timeout=0.05)
            if q is not None:
                solved += 1
                np.testing.assert_allclose(fanuc.fk(q), T, atol=2e-6)
                assert fanuc.within_limits(q)
        rates[str(method)] = solved / n
    assert rates["auto"] == 1.0
    assert rates["dls"] >= 0.99 and rates["IkMethod.Dls"] == rates["dls"]
    assert rates["kdl_nr"] < 0.6  # plain Newton-Raphson from the zero configuration often fails


def test_general_chain_uses_dls():
    robot = Robot.from_urdf_string(ur5_like(), "base", "l7")
    assert robot.dof == 6 and not robot.has_analytic_ik
    solved = 0
    for seed in range(100):
        q = robot.random_configuration(seed)
        T = robot.fk(q)
        res = robot.solve_ik(T, timeout=0.05)
        if res.ok:
            solved += 1
            assert res.method == IkMethod.Dls
            np.testing.assert_allclose(robot.fk(res.q), T, atol=2e-8)
            assert robot.within_limits(res.q)
    assert solved >= 99
    with pytest.raises(ValueError, match="Analytic"):
        robot.ik(robot.fk(np.zeros(6)), method="analytic")
    far = np.eye(4)
    far[:3, 3] = [3.0, 0, 0]
    res = robot.solve_ik(far, timeout=0.002)
    assert res.status == IkStatus.NotConverged and res.position_error > 1.5


def test_concurrent_ik_on_a_shared_robot(fanuc):
    targets = [fanuc.fk(fanuc.random_configuration(s)) for s in range(200)]
    expected = [fanuc.ik(T) for T in targets]
    errors = []

    def work():
        for T, e in zip(targets, expected):
            q = fanuc.ik(T)
            if q is None or not np.array_equal(q, e):
                errors.append(1)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors


def test_random_configuration(fanuc):
    np.testing.assert_array_equal(fanuc.random_configuration(9), fanuc.random_configuration(9))
    assert not np.array_equal(fanuc.random_configuration(9), fanuc.random_configuration(10))
    for _ in range(100):
        assert fanuc.within_limits(fanuc.random_configuration())


# ------------------------------------------------------------------ bad URDFs


def test_bad_urdfs_raise_config_error(tmp_path):
    good = Robot.fanuc_lr_mate_200id_7l_urdf()
    with pytest.raises(graspxfer.ConfigError, match="no_such.urdf"):
        Robot.from_urdf(tmp_path / "no_such.urdf", "base_link", "tool0")
    bad = tmp_path / "broken.urdf"
    bad.write_text(good[: len(good) // 2])
    with pytest.raises(graspxfer.ConfigError, match="broken.urdf.*malformed"):
        Robot.from_urdf(bad, "base_link", "tool0")
    with pytest.raises(graspxfer.ConfigError, match="unknown tip link 'gripper'"):
        Robot.from_urdf_string(good, "base_link", "gripper")
    with pytest.raises(graspxfer.ConfigError, match="unknown base link 'world'"):
        Robot.from_urdf_string(good, "world", "tool0")
    with pytest.raises(graspxfer.ConfigError, match="not below base link 'tool0'"):
        Robot.from_urdf_string(good, "tool0", "base_link")
    with pytest.raises(graspxfer.ConfigError, match="joint 'j1' has inverted limits"):
        Robot.from_urdf_string(chain_urdf([("revolute", "0 0 0", "0 0 0", "0 0 1", 1.0, -1.0)]), "base", "l1")
    with pytest.raises(graspxfer.ConfigError, match="joint 'j1'.*supported"):
        Robot.from_urdf_string(chain_urdf([("planar", "0 0 0", "0 0 0", "0 0 1", -1, 1)]), "base", "l1")
    with pytest.raises(graspxfer.ConfigError, match=r"joint \[j1\]"):
        Robot.from_urdf_string(chain_urdf([("revolute", "0 0 0", "0 0 0", "0 0 1", "nan", 1)]), "base", "l1")
    assert issubclass(graspxfer.ConfigError, graspxfer.Error)


def test_ik_takes_an_options_object_and_keyword_overrides(fanuc):
    from graspxfer.kinematics import IkOptions

    T = fanuc.fk(fanuc.random_configuration(3))
    opts = IkOptions(method=IkMethod.Dls, timeout=0.05, position_tolerance=1e-7, orientation_tolerance=1e-7)
    a = fanuc.solve_ik(T, None, opts)
    b = fanuc.solve_ik(T, method="dls", timeout=0.05, position_tolerance=1e-7, orientation_tolerance=1e-7)
    c = fanuc.solve_ik(
        T, options=IkOptions(timeout=0.05), method=IkMethod.Dls, position_tolerance=1e-7, orientation_tolerance=1e-7
    )
    assert a.method == b.method == c.method == IkMethod.Dls
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.q, c.q)
    # The overrides act on a copy: the options object is unchanged.
    fanuc.ik(T, options=opts, method="kdl_nr")
    assert opts.method == IkMethod.Dls
    with pytest.raises(graspxfer.UnknownOptionError, match="ik: unknown option 'tolerance'"):
        fanuc.ik(T, tolerance=1e-6)
    with pytest.raises(TypeError, match="solve_ik: options must be a IkOptions or None"):
        fanuc.solve_ik(T, None, "dls")
    with pytest.raises(ValueError, match="method: expected"):
        fanuc.ik(T, method="newton")
