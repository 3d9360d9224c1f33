"""Kinematics of the `thesis` robot: IK, FK, Jacobians, against themselves and an independent reference.

Tolerances are explicit and absolute unless said otherwise: m for positions, rad for angles.
The independent reference is ``tests/reference_closure.py`` (NumPy, written from docs/design.md §3).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import parapose
import reference_closure as ref
from parapose import _core  # noqa: PLC2701 - the extension itself

DATA = Path(__file__).resolve().parent / "data"

HOME_Z_M = 0.1185
# The property-test workspace (docs/design.md §3 thesis preset): |x|, |y| <= 25 mm, z = home ± 15 mm,
# |alpha|, |beta|, |gamma| <= 0.06 rad. About 12 % of this box is outside the joint limits or
# unreachable; those draws are discarded with `assume`.
XY_M = 0.025
DZ_M = 0.015
ANGLE_RAD = 0.06

POSE_TOL_M = 1e-12
POSE_TOL_RAD = 1e-12
ANGLE_TOL_RAD = 1e-12


def _floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


poses = st.tuples(
    _floats(-XY_M, XY_M),
    _floats(-XY_M, XY_M),
    _floats(HOME_Z_M - DZ_M, HOME_Z_M + DZ_M),
    _floats(-ANGLE_RAD, ANGLE_RAD),
    _floats(-ANGLE_RAD, ANGLE_RAD),
    _floats(-ANGLE_RAD, ANGLE_RAD),
).map(lambda t: np.array(t, dtype=np.float64))


def workspace_poses(count: int, seed: int) -> np.ndarray:
    """``count`` seeded uniform poses of the property-test box that the robot can reach."""
    rng = np.random.default_rng(seed)
    lo = np.array([-XY_M, -XY_M, HOME_Z_M - DZ_M, -ANGLE_RAD, -ANGLE_RAD, -ANGLE_RAD])
    hi = np.array([XY_M, XY_M, HOME_Z_M + DZ_M, ANGLE_RAD, ANGLE_RAD, ANGLE_RAD])
    robot = parapose.Robot.preset("thesis")
    out = np.empty((0, 6))
    while out.shape[0] < count:
        candidates = rng.uniform(lo, hi, (2 * count, 6))
        out = np.vstack([out, candidates[robot.ik_details(candidates).ok]])
    return out[:count]


def assert_pose_close(actual: np.ndarray, expected: np.ndarray, tol_m: float, tol_rad: float) -> None:
    actual, expected = np.atleast_2d(actual), np.atleast_2d(expected)
    position = np.abs(actual[:, :3] - expected[:, :3]).max()
    angles = np.abs(actual[:, 3:] - expected[:, 3:]).max()
    assert position <= tol_m, f"position error {position:.3e} m > {tol_m:.0e} m"
    assert angles <= tol_rad, f"angle error {angles:.3e} rad > {tol_rad:.0e} rad"


# ------------------------------------------------------------------------------------------------
# Round trips (hypothesis)


@given(pose=poses)
def test_fk_of_ik_is_identity_from_home(thesis: parapose.Robot, pose: np.ndarray) -> None:
    theta, ok = thesis.ik(pose, strict=False)
    assume(ok)
    # FK starts from the home pose by default.
    result = thesis.fk_details(theta)
    assert result.ok[0], parapose.robot.results.FK_STATUS_NAMES[int(result.status[0])]
    assert result.iterations[0] <= 10
    assert_pose_close(result.poses[0], pose, POSE_TOL_M, POSE_TOL_RAD)
    assert_pose_close(thesis.fk(theta), pose, POSE_TOL_M, POSE_TOL_RAD)


@given(theta=st.tuples(*[_floats(-0.4, 0.4)] * 6).map(np.array))
def test_ik_of_fk_is_identity_on_angles(thesis: parapose.Robot, theta: np.ndarray) -> None:
    # Angles drawn directly (not from an IK): every set in this box has a verified pose near home.
    pose, ok = thesis.fk(theta, strict=False)
    assume(ok)
    back = thesis.ik(pose)
    error = np.abs(back - theta).max()
    assert error <= ANGLE_TOL_RAD, f"|IK(FK(theta)) - theta| = {error:.3e} rad"


@given(batch=st.lists(poses, min_size=1, max_size=12))
def test_ik_batch_equals_single(thesis: parapose.Robot, batch: list[np.ndarray]) -> None:
    rows = np.array(batch)
    angles, ok = thesis.ik(rows, strict=False)
    details = thesis.ik_details(rows)
    for i, pose in enumerate(batch):
        single, single_ok = thesis.ik(pose, strict=False)
        assert bool(single_ok) == bool(ok[i]) == bool(details.ok[i])
        # The same closed form on the same numbers: bit-identical.
        np.testing.assert_array_equal(single, angles[i])
        one = thesis.ik_details(pose)
        np.testing.assert_array_equal(one.margins[0], details.margins[i])
        np.testing.assert_array_equal(one.status[0], details.status[i])


@given(batch=st.lists(poses, min_size=1, max_size=8))
def test_fk_batch_equals_single(thesis: parapose.Robot, batch: list[np.ndarray]) -> None:
    rows = np.array(batch)
    ok = thesis.ik_details(rows).ok
    assume(ok.all())
    theta = thesis.ik(rows)
    cold = thesis.fk_details(theta, chained=False)
    chained = thesis.fk(theta)
    for i in range(len(batch)):
        single = thesis.fk(theta[i])
        # Cold batch: every solve starts from home, exactly as the single call does.
        np.testing.assert_array_equal(cold.poses[i], single)
        # Chained batch: warm starts differ, the verified answer does not.
        assert_pose_close(chained[i], single, POSE_TOL_M, POSE_TOL_RAD)


# ------------------------------------------------------------------------------------------------
# Jacobians


@settings(max_examples=60)
@given(pose=poses)
def test_jacobian_matches_central_differences_of_ik(thesis: parapose.Robot, pose: np.ndarray) -> None:
    details = thesis.ik_details(pose)
    # Keep the differencing stencil away from the serial singularity, where dtheta/dpose blows up.
    assume(details.ok[0] and details.margins.min() > 0.02)
    jacobian = thesis.jacobian(pose)
    steps = np.array([1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6])  # m, m, m, rad, rad, rad
    differences = np.empty((6, 6))
    for k in range(6):
        step = np.zeros(6)
        step[k] = steps[k]
        upper, upper_ok = thesis.ik(pose + step, strict=False)
        lower, lower_ok = thesis.ik(pose - step, strict=False)
        assume(upper_ok and lower_ok)
        differences[:, k] = (upper - lower) / (2.0 * steps[k])
    scale = np.abs(jacobian).max()
    np.testing.assert_allclose(differences, jacobian, rtol=1e-6, atol=1e-6 * scale)


@settings(max_examples=60)
@given(pose=poses)
def test_platform_jacobian_gives_joint_rates(thesis: parapose.Robot, pose: np.ndarray) -> None:
    assume(thesis.ik_details(pose).ok[0])
    platform, actuator = thesis.platform_jacobian(pose)
    assert platform.shape == (6, 6) and actuator.shape == (6,)
    # dtheta/dpose = -diag(J_theta)^-1 J_x
    np.testing.assert_allclose(thesis.jacobian(pose), -platform / actuator[:, None], rtol=1e-13, atol=0.0)

    # J_x and J_theta against the independent reference closure f(pose, theta).
    geometry = ref.Geometry.thesis()
    theta = thesis.ik(pose)
    tips = ref.crank_tips(geometry, theta)[0]
    expected = ref.closure_jacobian(geometry, pose, tips)
    np.testing.assert_allclose(platform, expected, rtol=0.0, atol=1e-12 * np.abs(expected).max())
    h = 1e-6  # rad
    for leg in range(6):
        step = np.zeros(6)
        step[leg] = h
        f_up = ref.closure_residual(geometry, pose, ref.crank_tips(geometry, theta + step)[0])
        f_dn = ref.closure_residual(geometry, pose, ref.crank_tips(geometry, theta - step)[0])
        derivative = (f_up - f_dn) / (2 * h)
        assert abs(derivative[leg] - actuator[leg]) <= 1e-6 * abs(actuator[leg])
        # J_theta is diagonal: leg `leg`'s angle moves no other closure.
        others = np.delete(derivative, leg)
        assert np.abs(others).max() <= 1e-12


def test_condition_number_is_of_the_scaled_joint_rate_map(thesis: parapose.Robot) -> None:
    pose = workspace_poses(1, seed=3)[0]
    scaled = thesis.jacobian(pose).copy()
    scaled[:, 3:] /= thesis.platform_radius  # rotations expressed per platform-radius length
    singular = np.linalg.svd(scaled, compute_uv=False)
    expected = singular.max() / singular.min()
    assert thesis.condition_number(pose) == pytest.approx(expected, rel=1e-10)
    assert thesis.condition_number(pose) >= 1.0


# ------------------------------------------------------------------------------------------------
# Against the independent reference


def test_reference_ik_equals_parapose_ik() -> None:
    robot = parapose.Robot.preset("thesis")
    geometry = ref.Geometry.thesis()
    rng = np.random.default_rng(20240611)
    lo = np.array([-XY_M, -XY_M, HOME_Z_M - DZ_M, -ANGLE_RAD, -ANGLE_RAD, -ANGLE_RAD])
    hi = np.array([XY_M, XY_M, HOME_Z_M + DZ_M, ANGLE_RAD, ANGLE_RAD, ANGLE_RAD])
    rows = rng.uniform(lo, hi, (20_000, 6))
    details = robot.ik_details(rows)
    theta, margin = ref.ik(geometry, rows)
    reachable = details.status != 2  # LegStatus::Unreachable
    np.testing.assert_array_equal(np.isfinite(theta), reachable)
    assert reachable.mean() > 0.9
    # Measured max 1.4e-13 rad (legs near the serial singularity, where acos amplifies rounding).
    assert np.abs(theta[reachable] - details.angles[reachable]).max() <= 1e-12
    np.testing.assert_allclose(margin[reachable], details.margins[reachable], rtol=0, atol=1e-12)
    # Branches: the reference picks the one closest to zero at home, independently.
    np.testing.assert_array_equal(geometry.branch, robot.ik_branch)


def test_fk_equals_scipy_root_on_reference_closure(thesis: parapose.Robot) -> None:
    geometry = ref.Geometry.thesis()
    targets = workspace_poses(24, seed=7)
    for target in targets:
        theta = thesis.ik(target)
        mine = thesis.fk(theta)  # from home
        theirs, success, _ = ref.fk_scipy(geometry, theta, thesis.home, xtol=1e-13)
        assert success
        # scipy's hybr stops on a relative step size; 1e-9 is its honest accuracy here.
        assert_pose_close(mine, theirs, 1e-9, 1e-9)
        assert_pose_close(mine, target, POSE_TOL_M, POSE_TOL_RAD)
        residual = ref.closure_residual(geometry, mine, ref.crank_tips(geometry, theta)[0])
        assert np.abs(residual).max() <= 1e-14  # m^2


def test_reference_csv_vectors_reproduce(thesis: parapose.Robot) -> None:
    table = np.loadtxt(DATA / "thesis-robot-ik-vectors.csv", delimiter=",", comments="#", skiprows=2)
    assert table.shape == (24, 12)
    rows, expected = table[:, :6], table[:, 6:]
    np.testing.assert_allclose(thesis.ik(rows), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.ik(ref.Geometry.thesis(), rows)[0], expected, rtol=0, atol=1e-12)
    # And back: FK of the vectors' angles, chained along the file, gives the vectors' poses.
    assert_pose_close(thesis.fk(expected), rows, POSE_TOL_M, POSE_TOL_RAD)


def test_ik_at_home_is_zero(thesis: parapose.Robot) -> None:
    # 1 ulp: the file's 118.5 mm times 1e-3 is 0.11850000000000001, not the double nearest 0.1185.
    np.testing.assert_allclose(thesis.home, [0.0, 0.0, HOME_Z_M, 0.0, 0.0, 0.0], rtol=2e-16, atol=0.0)
    theta = thesis.ik(thesis.home)
    assert np.abs(theta).max() <= 2.5e-11
    # The table digits are not exact: the residual is not exactly zero either (a vacuous pass would
    # hide a preset that ignores theta0).
    assert np.abs(theta).max() > 0.0
    assert np.abs(ref.ik(ref.Geometry.thesis(), thesis.home)[0]).max() <= 2.5e-11


def test_fk_at_zero_angles_is_home(thesis: parapose.Robot) -> None:
    result = thesis.fk_details(np.zeros(6))
    assert result.ok[0]
    # theta = 0 is home to within the 2.5e-11 rad of the preset's digits times |dpose/dtheta|.
    assert_pose_close(result.poses[0], thesis.home, 1e-11, 1e-10)


# ------------------------------------------------------------------------------------------------
# The preset


def test_toml_preset_equals_builtin_in_the_rest(thesis: parapose.Robot) -> None:
    builtin = _core.RobotModel.builtin_thesis()
    assert thesis.tool is None and builtin.tool is None
    assert thesis.platform_radius == pytest.approx(builtin.platform_radius, rel=1e-15)
    rows = workspace_poses(200, seed=11)
    np.testing.assert_allclose(thesis.ik(rows), builtin.ik(rows)[0], rtol=0, atol=1e-15)


def test_preset_matches_design_table(thesis: parapose.Robot) -> None:
    geometry = ref.Geometry.thesis()
    for name in ("base_joints", "platform_joints", "theta0", "home"):
        np.testing.assert_allclose(getattr(thesis, name), getattr(geometry, name), rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(thesis.crank_lengths, geometry.l_bt, rtol=1e-15)
    np.testing.assert_allclose(thesis.coupler_lengths, geometry.l_at, rtol=1e-15)
    np.testing.assert_allclose(thesis.crank_offsets, geometry.l_z, rtol=1e-15)
    np.testing.assert_allclose(np.degrees(thesis.joint_limits), [[-90.0, 90.0]] * 6, rtol=1e-15)
    # docs/design.md §3: platform circumradius 220.435965 mm.
    assert thesis.platform_radius == pytest.approx(0.220435965, abs=1e-9)


# ------------------------------------------------------------------------------------------------
# The thesis trajectories (docs/design.md §6), 1 kHz over the default durations


@pytest.mark.parametrize("name", parapose.thesis_names())
def test_thesis_trajectory_is_feasible_and_round_trips(thesis: parapose.Robot, name: str) -> None:
    trajectory = parapose.thesis_trajectory(name)
    expected_s = 20.0 if name == "thesis-experiment" else 10.0
    assert trajectory.duration == pytest.approx(expected_s, abs=1e-12)
    assert trajectory.poses.shape == (int(expected_s * 1000) + 1, 6)

    report = thesis.check_trajectory(trajectory.poses, trajectory.times)
    assert report.feasible, str(report)
    assert report.failing_samples == 0 and report.first_failure is None
    # docs/design.md §3: "every trajectory of the thesis is reachable with |theta| <= 64° and condition
    # number <= 5". Measured: max |theta| 48.4° (thesis-fk), worst condition 3.21 (experiment).
    assert report.worst_condition <= 5.0
    assert report.worst_margin > 0.1
    assert 0.0 < report.max_joint_speed < 10.0  # rad/s

    theta = thesis.ik(trajectory.poses)
    assert np.degrees(np.abs(theta)).max() <= 64.0
    condition = thesis.condition_number(trajectory.poses)
    assert condition.max() == pytest.approx(report.worst_condition, rel=1e-12)

    # IK -> FK, chained along the trajectory as the simulator does. Measured max 6.7e-15 m and
    # 5.3e-14 rad.
    poses = thesis.fk(theta)
    assert_pose_close(poses, trajectory.poses, POSE_TOL_M, POSE_TOL_RAD)


# ------------------------------------------------------------------------------------------------
# Regression tests of bugs found in review (each fixed; keep them).


def test_fk_never_returns_the_mirrored_assembly_mode(thesis: parapose.Robot) -> None:
    theta = thesis.ik(thesis.home)
    pose, ok = thesis.fk(theta, guess=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0], strict=False)
    # Either refused, or the robot's own assembly mode (platform above the crank plane).
    assert (not ok) or pose[2] > 0.0396
