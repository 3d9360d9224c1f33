"""Tests of `parapose.sim.trajectory`: the Trajectory object, CSV import, resampling, jerk-limited moves,
feasibility checks, and the `thesis-as-built` preset robot with the thesis trajectories."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import parapose
from parapose import InvalidInputError, Robot, Trajectory, UnreachablePoseError
from parapose.files.posecsv import write_pose_csv
from parapose.sim.trajectory import jerk_limited_move, load_trajectory_csv, thesis_names, thesis_trajectory

HOME = np.array([0.0, 0.0, 0.1185, 0.0, 0.0, 0.0])
LIMIT_SLACK = 1 + 1e-6
"""Finite-difference velocity, acceleration and jerk must stay within limit × this."""


def write(tmp_path: Path, text: str, name: str = "t.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --- the Trajectory object ----------------------------------------------------------------------------


def test_thesis_trajectories_keep_their_api() -> None:
    assert thesis_names() == ["thesis-fk", "thesis-linear", "thesis-nonlinear", "thesis-experiment"]
    trajectory = thesis_trajectory("thesis-linear", duration=2.0, rate_hz=100.0)
    assert isinstance(trajectory, Trajectory)
    assert trajectory.name == "thesis-linear"
    assert trajectory.times.shape == (201,) and trajectory.poses.shape == (201, 6)
    assert trajectory.duration == pytest.approx(2.0)
    assert len(trajectory) == 201
    with pytest.raises(InvalidInputError, match="unknown thesis trajectory"):
        thesis_trajectory("thesis")


def test_trajectory_checks_its_shapes() -> None:
    with pytest.raises(InvalidInputError) as info:
        Trajectory("bad", np.zeros(3), np.zeros((2, 6)))
    assert info.value.code == "wrong_shape"
    with pytest.raises(InvalidInputError):
        Trajectory("bad", np.zeros(0), np.zeros((0, 6)))
    trajectory = Trajectory("lists", [0.0, 1.0], [HOME.tolist(), HOME.tolist()])  # type: ignore[arg-type]
    assert trajectory.times.dtype == np.float64 and trajectory.poses.flags.c_contiguous


# --- CSV import -------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("length_unit", "angle_unit"), [("mm", "deg"), ("m", "rad")])
def test_csv_round_trip(tmp_path: Path, length_unit: str, angle_unit: str) -> None:
    original = thesis_trajectory("thesis-experiment", duration=2.0, rate_hz=200.0)
    path = original.to_csv(tmp_path / "experiment.csv", length_unit=length_unit, angle_unit=angle_unit)
    header = path.read_text().splitlines()[0]
    assert header.startswith("t_s,x_" + length_unit)
    loaded = load_trajectory_csv(path)
    assert loaded.name == str(path)
    np.testing.assert_array_equal(loaded.times, original.times)
    # 15 significant digits in the file.
    np.testing.assert_allclose(loaded.poses, original.poses, rtol=1e-14, atol=1e-17)
    assert load_trajectory_csv(path, name="mine").name == "mine"


def test_csv_columns_in_any_order_with_comments(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "# recorded by hand\n\ngamma_deg,t_s,z_mm,y_mm,x_mm,beta_deg,alpha_deg,note_x\n"
        "0,0.0,118.5,0,0,0,0,7\n"
        "1.5,0.5,120,2,1,0,0,7\n",
    )
    trajectory = load_trajectory_csv(path)
    np.testing.assert_array_equal(trajectory.times, [0.0, 0.5])
    np.testing.assert_allclose(trajectory.poses[1], [0.001, 0.002, 0.12, 0.0, 0.0, math.radians(1.5)])


@pytest.mark.parametrize(
    ("text", "line", "fragment"),
    [
        # The header is line 3 (two comment/blank lines first): line numbers count every line.
        ("# c\n\nx_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,118.5,0,0,0\n", 3, "no t_s column"),
        (
            "t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,0,118.5,0,0,0\n0.1,0,0,oops,0,0,0\n",
            3,
            "oops",
        ),
        (
            "t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,0,118.5,0,0,0\n0,0,0,118.5,0,0,0\n",
            3,
            "increase",
        ),
        ("t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,0,0,118.5,0,0\n", 1, "missing pose column(s) gamma"),
        ("t_s,x,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,0,118.5,0,0,0\n", 1, "has no unit"),
        ("t_s,x_in,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,0,118.5,0,0,0\n", 1, "unknown unit"),
        ("t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,0,118.5,0,0\n", 2, "6 values"),
        ("t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,0,nan,0,0,0\n", 2, "not finite"),
        ("t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n", 1, "not followed by any data row"),
    ],
)
def test_malformed_csv_names_the_line(tmp_path: Path, text: str, line: int, fragment: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(InvalidInputError) as info:
        load_trajectory_csv(path)
    message = str(info.value)
    assert message.startswith(f"{path}, line {line}: "), message
    assert fragment in message


def test_missing_csv_file(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match="file not found"):
        load_trajectory_csv(tmp_path / "absent.csv")


# --- resampling --------------------------------------------------------------------------------------------


def test_resample_is_linear_interpolation_onto_a_fixed_grid() -> None:
    # Piecewise-linear motion is reproduced exactly; the grid starts at t0 and stops at or before the end.
    times = np.array([1.0, 1.3, 2.05])
    poses = np.array(
        [HOME, HOME + np.array([0.01, 0, 0, 0, 0, 0.02]), HOME + np.array([0.01, -0.005, 0.003, 0.01, 0, 0])]
    )
    resampled = Trajectory("pieces", times, poses).resample(10.0)
    np.testing.assert_allclose(resampled.times, 1.0 + np.arange(11) / 10.0, rtol=0, atol=1e-15)
    assert resampled.times[-1] <= times[-1]
    for axis in range(6):
        np.testing.assert_allclose(
            resampled.poses[:, axis], np.interp(resampled.times, times, poses[:, axis]), rtol=0, atol=1e-17
        )
    np.testing.assert_allclose(resampled.poses[3], poses[1], atol=1e-16)  # t = 1.3 is a grid point


def test_resample_onto_a_subgrid_keeps_the_samples_and_the_end() -> None:
    fine = thesis_trajectory("thesis-nonlinear", duration=1.0, rate_hz=1000.0)
    coarse = fine.resample(100.0)
    assert coarse.times.shape == (101,)
    assert coarse.times[-1] == fine.times[-1]
    np.testing.assert_allclose(coarse.poses, fine.poses[::10], rtol=0, atol=1e-15)
    # Up-sampling a smooth trajectory: error O(dt²) (here < 1e-6 m at 100 Hz → 1 kHz).
    back = coarse.resample(1000.0)
    assert back.times.shape == fine.times.shape
    assert np.abs(back.poses - fine.poses).max() < 1e-5


def test_load_csv_with_a_rate_resamples(tmp_path: Path) -> None:
    times = np.array([0.0, 0.25, 1.0])
    poses = np.array(
        [HOME, HOME + np.array([0.004, 0, 0, 0, 0, 0]), HOME + np.array([0.004, 0, 0.01, 0, 0, 0])]
    )
    path = write_pose_csv(tmp_path / "sparse.csv", poses, times)
    trajectory = load_trajectory_csv(path, rate_hz=1000.0)
    assert trajectory.times.shape == (1001,)
    assert np.allclose(np.diff(trajectory.times), 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(trajectory.poses[-1], poses[-1], atol=1e-15)


def test_resample_refuses_bad_rates_and_times() -> None:
    trajectory = thesis_trajectory("thesis-fk", duration=0.1)
    for rate in (0.0, -5.0, math.inf, math.nan):
        with pytest.raises(InvalidInputError) as info:
            trajectory.resample(rate)
        assert info.value.code == "invalid_rate"
    backwards = Trajectory("backwards", np.array([0.0, 1.0, 0.5]), np.tile(HOME, (3, 1)))
    with pytest.raises(InvalidInputError, match=r"t\[2\]"):
        backwards.resample(10.0)


# --- jerk-limited moves ------------------------------------------------------------

START = HOME + np.array([0.002, -0.001, 0.0, 0.0, 0.01, 0.0])
GOAL = HOME + np.array([0.015, -0.010, 0.012, 0.02, -0.015, 0.05])
V_MAX = np.array([0.02, 0.02, 0.015, 0.05, 0.05, 0.1])  # m/s, rad/s
A_MAX = np.array([0.1, 0.1, 0.08, 0.3, 0.3, 0.5])  # m/s², rad/s²
J_MAX = np.array([1.0, 1.0, 0.8, 3.0, 3.0, 5.0])  # m/s³, rad/s³


def finite_differences(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity, acceleration and jerk by finite differences, at rest before and after the move.

    On a uniform grid each is a weighted average (B-spline kernel, weights >= 0, sum 1) of the true
    quantity, so it can never exceed the true bound.
    """
    dt = trajectory.times[1] - trajectory.times[0]
    padded = np.vstack([np.repeat(trajectory.poses[:1], 3, axis=0), trajectory.poses])
    padded = np.vstack([padded, np.repeat(trajectory.poses[-1:], 3, axis=0)])
    return (
        np.diff(padded, 1, axis=0) / dt,
        np.diff(padded, 2, axis=0) / dt**2,
        np.diff(padded, 3, axis=0) / dt**3,
    )


@pytest.mark.parametrize("rate_hz", [1000.0, 250.0])
def test_jerk_limited_move_respects_its_limits_and_reaches_the_goal_exactly(rate_hz: float) -> None:
    move = jerk_limited_move(START, GOAL, V_MAX, A_MAX, J_MAX, rate_hz=rate_hz)
    assert move.name == "jerk-limited-move"
    np.testing.assert_array_equal(move.poses[0], START)
    np.testing.assert_array_equal(move.poses[-1], GOAL)
    dt = 1.0 / rate_hz
    np.testing.assert_allclose(move.times, np.arange(move.times.size) * dt, rtol=0, atol=1e-12)
    velocity, acceleration, jerk = finite_differences(move)
    assert (np.abs(velocity) <= V_MAX * LIMIT_SLACK).all(), np.abs(velocity).max(axis=0) / V_MAX
    assert (np.abs(acceleration) <= A_MAX * LIMIT_SLACK).all(), np.abs(acceleration).max(axis=0) / A_MAX
    assert (np.abs(jerk) <= J_MAX * LIMIT_SLACK).all(), np.abs(jerk).max(axis=0) / J_MAX
    # Some limit is active (it is time-optimal, not merely slow): the slowest axis reaches a bound.
    peak = max(
        (np.abs(velocity).max(axis=0) / V_MAX).max(),
        (np.abs(acceleration).max(axis=0) / A_MAX).max(),
    )
    assert peak > 0.9


def test_jerk_limited_move_arrives_with_the_goal_velocity_and_acceleration() -> None:
    goal_v = np.array([0.01, -0.005, 0.0, 0.02, 0.0, -0.01])
    goal_a = np.array([0.0, 0.02, -0.01, 0.0, 0.05, 0.0])
    move = jerk_limited_move(START, GOAL, V_MAX, A_MAX, J_MAX, goal_velocity=goal_v, goal_acceleration=goal_a)
    np.testing.assert_array_equal(move.poses[-1], GOAL)
    # The last samples' differences: the goal's velocity (one-sided, so within h·a + h²·j) and
    # acceleration; a rest-to-rest move ends at zero.
    h = move.times[1] - move.times[0]
    v_end = (move.poses[-1] - move.poses[-2]) / h
    np.testing.assert_allclose(v_end, goal_v, atol=h * A_MAX.max())
    a_end = (move.poses[-1] - 2 * move.poses[-2] + move.poses[-3]) / h**2
    np.testing.assert_allclose(a_end, goal_a, atol=3 * h * J_MAX.max())
    velocity, acceleration, _ = finite_differences(move)
    assert (np.abs(velocity[:-3]) <= V_MAX * LIMIT_SLACK).all()
    assert (np.abs(acceleration[:-3]) <= A_MAX * LIMIT_SLACK).all()
    rest = jerk_limited_move(START, GOAL, V_MAX, A_MAX, J_MAX)
    np.testing.assert_allclose((rest.poses[-1] - rest.poses[-2]) / h, 0.0, atol=h * A_MAX.max())


def test_a_goal_velocity_beyond_the_limit_is_refused_naming_the_axis() -> None:
    with pytest.raises(InvalidInputError, match=r"goal_velocity\[1\] \(y\)"):
        jerk_limited_move(START, GOAL, V_MAX, A_MAX, J_MAX, goal_velocity=[0, 2 * V_MAX[1], 0, 0, 0, 0])


def test_start_rates_are_exact_on_a_parabola_with_unequal_steps() -> None:
    t = np.array([0.0, 1e-3, 3e-3, 4e-3])
    poses = np.outer(1.0 + 2.0 * t + 3.0 * t**2, np.arange(1.0, 7.0))
    velocity, acceleration = Trajectory("parabola", t, poses).start_rates()
    np.testing.assert_allclose(velocity, 2.0 * np.arange(1.0, 7.0), rtol=1e-9)
    np.testing.assert_allclose(acceleration, 6.0 * np.arange(1.0, 7.0), rtol=1e-6)
    assert all((r == 0).all() for r in Trajectory("one", t[:1], poses[:1]).start_rates())
    with pytest.raises(InvalidInputError, match="do not increase"):
        Trajectory("stuck", np.array([0.0, 0.0, 1e-3]), poses[:3]).start_rates()


def test_jerk_limited_move_is_time_synchronised() -> None:
    move = jerk_limited_move(START, GOAL, V_MAX, A_MAX, J_MAX)
    delta = GOAL - START
    for axis in range(6):
        # Every axis is still moving until the last few samples: they all finish together.
        away = np.flatnonzero(np.abs(move.poses[:, axis] - GOAL[axis]) > 1e-6 * abs(delta[axis]))
        assert away[-1] >= move.times.size - 20, (axis, away[-1], move.times.size)
        # Monotonic: a rest-to-rest S-curve does not overshoot.
        steps = np.diff(move.poses[:, axis]) * np.sign(delta[axis])
        assert (steps >= -1e-15).all()


def test_jerk_limited_move_duration_is_the_s_curve_optimum() -> None:
    # One axis, all three limits active: T = d/v + v/a + a/j (the 7-segment profile), rounded up to
    # a whole number of samples.
    d, v, a, j = 0.05, 0.05, 0.5, 5.0
    move = jerk_limited_move(HOME, HOME + np.array([d, 0, 0, 0, 0, 0]), v, a, j, rate_hz=1000.0)
    optimum = d / v + v / a + a / j
    assert optimum - 1e-12 <= move.duration <= optimum + 1e-3 + 1e-12
    # A short move reaches none of the limits v, a: it is quicker.
    short = jerk_limited_move(HOME, HOME + np.array([1e-4, 0, 0, 0, 0, 0]), v, a, j)
    assert short.duration < optimum


def test_zero_length_move_and_scalar_limits() -> None:
    still = jerk_limited_move(HOME, HOME, 0.1, 1.0, 10.0)
    assert still.times.shape == (1,) and still.duration == 0.0
    np.testing.assert_array_equal(still.poses[0], HOME)
    scalar = jerk_limited_move(HOME, HOME + 0.001, 0.1, 1.0, 10.0, name="nudge")
    assert scalar.name == "nudge"
    np.testing.assert_array_equal(scalar.poses[-1], HOME + 0.001)


@pytest.mark.parametrize(
    ("kwargs", "code", "fragment"),
    [
        ({"max_velocity": 0.0}, "invalid_limit", "max_velocity[0] (x)"),
        ({"max_acceleration": [1, 1, 1, 1, 1, -1]}, "invalid_limit", "max_acceleration[5] (gamma)"),
        ({"max_jerk": [1.0, 2.0]}, "wrong_shape", "max_jerk"),
        ({"max_jerk": math.inf}, "invalid_limit", "max_jerk[0]"),
        ({"rate_hz": 0.0}, "invalid_rate", "rate_hz"),
        ({"goal_pose": [0.0, 0.0, math.nan, 0.0, 0.0, 0.0]}, "invalid_input", "goal_pose"),
        ({"start_pose": [0.0, 0.0]}, "invalid_input", "start_pose"),
    ],
)
def test_jerk_limited_move_refuses_bad_arguments(kwargs: dict[str, object], code: str, fragment: str) -> None:
    arguments: dict[str, object] = {
        "start_pose": START,
        "goal_pose": GOAL,
        "max_velocity": V_MAX,
        "max_acceleration": A_MAX,
        "max_jerk": J_MAX,
        **kwargs,
    }
    with pytest.raises(InvalidInputError) as info:
        jerk_limited_move(**arguments)  # type: ignore[arg-type]
    assert info.value.code == code
    assert fragment in str(info.value)


# --- feasibility --------------------------------------------------------------------------------------------


def test_check_returns_the_robots_report(thesis: Robot) -> None:
    move = jerk_limited_move(HOME, GOAL, V_MAX, A_MAX, J_MAX)
    report = move.check(thesis)
    assert report.feasible and report.samples == move.times.size
    assert report == thesis.check_trajectory(move.poses, move.times)
    assert report.max_joint_speed > 0.0
    # The limits pass through: this move is too fast for a 1 deg/s actuator.
    slow = move.check(thesis, max_joint_speed=math.radians(1.0))
    assert not slow.feasible
    assert slow.first_failure is not None and slow.first_failure.reason == "joint_speed"


def test_infeasible_move_is_refused_by_check(thesis: Robot) -> None:
    # 20 cm up is beyond the couplers' reach: the report names the first failing sample and leg.
    move = jerk_limited_move(HOME, HOME + np.array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0]), 0.05, 0.5, 5.0)
    report = move.check(thesis)
    assert not report.feasible
    failure = report.first_failure
    assert failure is not None and failure.reason == "unreachable" and failure.leg is not None
    assert 0 < failure.sample < move.times.size - 1
    assert failure.time == pytest.approx(move.times[failure.sample])
    with pytest.raises(UnreachablePoseError, match=f"sample {failure.sample}") as info:
        report.raise_if_infeasible()
    assert info.value.samples == (failure.sample,)


# --- the thesis-as-built preset ------------------------------------------------------------

AS_BUILT_L_AT_MM = (166.861, 162.066, 165.651, 163.263, 165.105, 159.396)
AS_BUILT_L_BT_MM = (37.530, 39.240, 39.230, 38.037, 38.509, 38.509)
AS_BUILT_L_Z_MM = (40.952, 39.836, 39.372, 38.903, 39.016, 39.62)


def test_thesis_as_built_preset_has_the_c_track_lengths_and_the_rest_of_thesis(thesis: Robot) -> None:
    assert "thesis-as-built" in parapose.preset_names()
    robot = Robot.preset("thesis-as-built")
    assert robot.name == "thesis-as-built" and "C-Track" in robot.description
    for leg, (mine, base) in enumerate(zip(robot.spec.legs, thesis.spec.legs, strict=True)):
        assert mine.l_at_m == AS_BUILT_L_AT_MM[leg] / 1000
        assert mine.l_bt_m == AS_BUILT_L_BT_MM[leg] / 1000
        assert mine.l_z_m == AS_BUILT_L_Z_MM[leg] / 1000
        same = ("base_joint_m", "platform_joint_m", "theta0_rad", "crank_axis", "crank_reference")
        for field in (*same, "joint_limits_rad", "ik_branch"):
            assert getattr(mine, field) == getattr(base, field), (leg, field)
    assert robot.spec.home == thesis.spec.home and robot.spec.tool is None


def test_thesis_as_built_home_is_reachable_and_differs_from_thesis() -> None:
    robot = Robot.preset("thesis-as-built")
    theta = robot.ik(robot.home)
    assert np.isfinite(theta).all()
    # The measured lengths move each actuator's home angle by up to ~7.4 deg from the model's 0.
    assert 1.0 < np.degrees(np.abs(theta)).max() < 10.0
    np.testing.assert_allclose(robot.fk(theta), robot.home, atol=1e-12)


@pytest.mark.parametrize("name", ["thesis-fk", "thesis-linear", "thesis-nonlinear", "thesis-experiment"])
def test_thesis_trajectories_are_feasible_on_the_as_built_robot(name: str) -> None:
    robot = Robot.preset("thesis-as-built")
    report = thesis_trajectory(name).check(robot)
    assert report.feasible, str(report)
    assert report.worst_margin > 0.04  # thesis-fk comes closest (0.049; 0.157 on `thesis`)
    assert report.worst_condition < 6.0
