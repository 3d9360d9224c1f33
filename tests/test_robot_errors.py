"""Typed errors of the kinematics API: class, attributes and message content; and no panic across the FFI."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import parapose
from parapose import (
    ForwardKinematicsError,
    InvalidInputError,
    ParaposeError,
    Robot,
    SingularPoseError,
    UnreachablePoseError,
    _core,  # noqa: PLC2701 - the extension itself
)
from robotfiles import edited_toml, set_all_legs

HOME = np.array([0.0, 0.0, 0.1185, 0.0, 0.0, 0.0])


def shifted(**offsets: float) -> np.ndarray:
    pose = HOME.copy()
    for axis, value in offsets.items():
        pose[["x", "y", "z", "alpha", "beta", "gamma"].index(axis)] += value
    return pose


def is_panic(error: BaseException) -> bool:
    return type(error).__name__ == "PanicException"


# ------------------------------------------------------------------------------------------------
# Unreachable poses


def test_unreachable_pose_names_samples_and_one_based_legs(thesis: Robot) -> None:
    # x = +50 mm: legs 2 and 5 cannot reach (their sphere misses the crank circle).
    bad = shifted(x=0.05)
    np.testing.assert_array_equal(thesis.ik_details(bad).status[0], [0, 2, 0, 0, 2, 0])
    worse = shifted(x=0.1)
    expected_worse = tuple(int(i) + 1 for i in np.flatnonzero(thesis.ik_details(worse).status[0]))
    assert expected_worse == (2, 3, 4, 5)
    with pytest.raises(UnreachablePoseError) as caught:
        thesis.ik(np.array([HOME, bad, HOME, worse]))
    error = caught.value
    assert error.samples == (1, 3)
    assert error.legs == ((2, 5), expected_worse)
    assert error.code == "unreachable_pose"
    message = str(error)
    assert message.startswith("2 of 4 pose(s) are not reachable")
    assert "sample 1 [50.0, 0.0, 118.5, 0.0, 0.0, 0.0] (mm, deg)" in message
    assert "sample 3 [100.0, 0.0, 118.5, 0.0, 0.0, 0.0] (mm, deg)" in message
    assert "leg 2 cannot reach it; leg 5 cannot reach it" in message
    assert "sample 0" not in message and "sample 2" not in message
    assert "widen the joint limits" in message  # says what to change
    assert isinstance(error, ValueError) and isinstance(error, ParaposeError)


def test_unreachable_message_lists_five_samples_and_counts_the_rest(thesis: Robot) -> None:
    rows = np.array([HOME] + [shifted(z=0.2)] * 7)
    with pytest.raises(UnreachablePoseError) as caught:
        thesis.ik(rows)
    assert caught.value.samples == tuple(range(1, 8))
    assert caught.value.legs == ((1, 2, 3, 4, 5, 6),) * 7
    message = str(caught.value)
    assert "7 of 8 pose(s)" in message
    assert message.count("sample ") == 5 and "and 2 more" in message


def test_strict_false_returns_nan_rows_and_a_mask(thesis: Robot) -> None:
    rows = np.array([HOME, shifted(x=0.05), shifted(y=0.01), [np.nan] * 6])
    angles, ok = thesis.ik(rows, strict=False)
    np.testing.assert_array_equal(ok, [True, False, True, False])
    assert np.isnan(angles[[1, 3]]).all()
    assert np.isfinite(angles[[0, 2]]).all()
    # NaN for the whole row, even for legs 1, 3, 4, 6 that can reach sample 1.
    assert np.isfinite(thesis.ik_details(rows[1]).angles[0, [0, 2, 3, 5]]).all()
    np.testing.assert_array_equal(thesis.ik_details(rows[3]).status[0], [3] * 6)  # non_finite
    one, one_ok = thesis.ik(shifted(x=0.05), strict=False)
    assert not one_ok and one.shape == (6,) and np.isnan(one).all()


def test_jacobian_of_an_unreachable_pose(thesis: Robot) -> None:
    with pytest.raises(UnreachablePoseError, match=r"leg 2 cannot reach the pose") as caught:
        thesis.jacobian(shifted(x=0.05))
    assert caught.value.samples == (0,) and caught.value.legs == ((2,),)
    with pytest.raises(UnreachablePoseError):
        thesis.platform_jacobian(shifted(x=0.05))
    with pytest.raises(UnreachablePoseError):
        thesis.singularity(shifted(z=0.2))


# ------------------------------------------------------------------------------------------------
# Joint limits


@pytest.fixture(scope="module")
def narrow(thesis: Robot) -> Robot:
    """The thesis robot with joint limits of ±5°."""
    return Robot.from_toml_string(
        edited_toml(thesis, set_all_legs("joint_limits_deg", [-5.0, 5.0])), "narrow.toml"
    )


def test_outside_limits_is_reported_with_the_angle(narrow: Robot) -> None:
    np.testing.assert_allclose(np.degrees(narrow.joint_limits), [[-5.0, 5.0]] * 6)
    pose = shifted(x=0.01)
    details = narrow.ik_details(pose)
    outside = np.flatnonzero(details.status[0] == 1)  # outside_limits
    assert outside.size and (details.status[0] != 2).all()
    with pytest.raises(UnreachablePoseError) as caught:
        narrow.ik(np.array([HOME, pose]))
    assert caught.value.samples == (1,)
    assert caught.value.legs == (tuple(int(i) + 1 for i in outside),)
    message = str(caught.value)
    for leg in outside:
        angle = math.degrees(details.angles[0, leg])
        assert abs(angle) > 5.0
        assert f"leg {leg + 1} needs {angle:.2f} deg, outside its limits [-5.0, 5.0] deg" in message
    # The same pose is fine for the ±90° preset, and strict=False masks it out here.
    angles, ok = narrow.ik(pose, strict=False)
    assert not ok and np.isnan(angles).all()
    report = narrow.check_trajectory(np.array([HOME, pose]))
    assert not report.feasible and report.first_failure is not None
    assert (report.first_failure.sample, report.first_failure.reason) == (1, "outside_limits")
    assert report.first_failure.leg == outside[0] + 1


# ------------------------------------------------------------------------------------------------
# Serial singularity


def reachability_edge(robot: Robot, start: np.ndarray, axis: int = 2, upper: float = 0.3) -> np.ndarray:
    """Bisect ``axis`` of ``start`` upward to the last double at which every leg still reaches."""
    lo, hi = float(start[axis]), upper
    pose = start.copy()

    def reachable(value: float) -> bool:
        pose[axis] = value
        return bool((robot.ik_details(pose).status != 2).all())

    assert reachable(lo) and not reachable(hi)
    while True:
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if reachable(mid) else (lo, mid)
    pose[axis] = lo
    return pose


def test_pose_at_the_reachability_edge_is_serially_singular(thesis: Robot) -> None:
    edge = reachability_edge(thesis, HOME)
    assert 0.16 < edge[2] < 0.162  # measured 160.851 mm
    margins = thesis.ik_details(edge).margins[0]
    assert margins.min() <= 1e-10
    report = thesis.singularity(edge)
    assert report.kind in ("serial", "both")
    assert report.serial_legs and report.min_margin == pytest.approx(margins.min(), abs=1e-18)
    # One double higher, no leg set reaches: the edge is real.
    above = edge.copy()
    above[2] = np.nextafter(edge[2], 1.0)
    assert (thesis.ik_details(above).status != 0).any()
    # Either jacobian refuses, or dtheta/dpose has blown up (home: max |J| = 25.7 rad/m).
    try:
        jacobian = thesis.jacobian(edge)
    except SingularPoseError as error:
        assert "serial singularity" in str(error)
    else:
        assert np.abs(jacobian).max() > 1e5 * np.abs(thesis.jacobian(thesis.home)).max()


def test_jacobian_raises_at_an_exact_serial_singularity(thesis: Robot) -> None:
    # Bisecting z at a few x offsets lands on poses whose margin is exactly 0 (|K| == rho in
    # doubles) for legs 2 and 5; there J_theta is 0 and the Jacobian is undefined.
    for step in range(1, 60):
        edge = reachability_edge(thesis, shifted(x=step * 1e-4))
        margins = thesis.ik_details(edge).margins[0]
        if (margins == 0.0).any():
            break
    else:
        pytest.fail("no pose with an exactly zero margin found")
    legs = tuple(int(i) + 1 for i in np.flatnonzero(margins == 0.0))
    assert legs == (2, 5)
    with pytest.raises(SingularPoseError, match=r"leg 2 is at a serial singularity") as caught:
        thesis.jacobian(edge)
    assert caught.value.code == "singular_pose" and isinstance(caught.value, ValueError)
    with pytest.raises(SingularPoseError):
        thesis.platform_jacobian(edge)
    report = thesis.singularity(edge)
    assert report.kind == "serial" and report.serial_legs == legs and report.min_margin == 0.0
    assert thesis.condition_number(edge) == np.inf
    # The pose itself is reachable: IK is fine, and the feasibility check flags it with a margin.
    assert thesis.ik_details(edge).ok[0]
    check = thesis.check_trajectory(edge[None, :], min_margin=1e-6)
    assert check.first_failure is not None and check.first_failure.reason == "near_serial_singularity"


# ------------------------------------------------------------------------------------------------
# Non-finite values


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_inputs_raise_invalid_input(thesis: Robot, bad: float) -> None:
    pose = HOME.copy()
    pose[4] = bad
    rows = np.array([HOME, HOME, pose])
    with pytest.raises(InvalidInputError, match=r"poses: sample\(s\) \[2\] contain NaN or infinite"):
        thesis.ik(rows)
    with pytest.raises(InvalidInputError, match=r"theta: sample\(s\) \[0\] contain NaN or infinite"):
        thesis.fk(pose - HOME)
    for call, name in [
        (thesis.jacobian, "pose"),
        (thesis.platform_jacobian, "pose"),
        (thesis.singularity, "pose"),
        (thesis.platform_points, "pose"),
        (thesis.crank_tips, "theta"),
    ]:
        with pytest.raises(InvalidInputError, match=rf"{name}: contains NaN or infinite"):
            call(pose)
    with pytest.raises(InvalidInputError, match=r"guess: contains NaN or infinite"):
        thesis.fk(np.zeros(6), guess=pose)
    with pytest.raises(InvalidInputError, match=r"orientation"):
        thesis.workspace(orientation=(0.0, bad, 0.0), resolution=0.05)
    # Non-strict and reporting paths flag the sample instead of raising.
    angles, ok = thesis.ik(rows, strict=False)
    np.testing.assert_array_equal(ok, [True, True, False])
    assert np.isnan(angles[2]).all() and np.isfinite(angles[:2]).all()
    poses, ok = thesis.fk(np.array([np.zeros(6), pose - HOME]), strict=False)
    np.testing.assert_array_equal(ok, [True, False])
    assert np.isnan(poses[1]).all()
    assert (
        parapose.robot.results.FK_STATUS_NAMES[int(thesis.fk_details(pose - HOME).status[0])]
        == "non_finite_input"
    )
    assert thesis.condition_number(pose) == np.inf
    report = thesis.check_trajectory(rows)
    assert report.first_failure is not None
    assert (report.first_failure.sample, report.first_failure.reason) == (2, "non_finite")


# ------------------------------------------------------------------------------------------------
# Shapes and dtypes


BAD_SHAPES = {
    "(5,)": np.zeros(5),
    "(7,)": np.zeros(7),
    "(2, 7)": np.zeros((2, 7)),
    "(6, 5)": np.zeros((6, 5)),
    "3-D": np.zeros((2, 3, 6)),
    "(0, 6)": np.zeros((0, 6)),
    "scalar": np.float64(0.1),
    "(0,)": np.zeros(0),
}
BAD_DTYPES = {
    "strings": np.array(["0.0"] * 6),
    "python strings": ["a", "b", "c", "d", "e", "f"],
    "complex": np.zeros(6, dtype=complex),
    "object": np.array([0.0, 0.0, 0.1, 0.0, 0.0, None], dtype=object),
    "bytes": np.array([b"1"] * 6),
}


def batch_calls(robot: Robot) -> dict[str, Callable[[Any], Any]]:
    return {
        "ik": robot.ik,
        "ik(strict=False)": lambda v: robot.ik(v, strict=False),
        "ik_details": robot.ik_details,
        "fk": robot.fk,
        "fk(strict=False)": lambda v: robot.fk(v, strict=False),
        "fk_details": robot.fk_details,
        "fk_details(cold)": lambda v: robot.fk_details(v, chained=False),
        "assess": robot.assess,
        "condition_number": robot.condition_number,
        "check_trajectory": robot.check_trajectory,
    }


def single_calls(robot: Robot) -> dict[str, Callable[[Any], Any]]:
    return {
        "jacobian": robot.jacobian,
        "platform_jacobian": robot.platform_jacobian,
        "singularity": robot.singularity,
        "platform_points": robot.platform_points,
        "crank_tips": robot.crank_tips,
        "fk guess": lambda v: robot.fk(np.zeros(6), guess=v),
    }


@pytest.mark.parametrize("shape", list(BAD_SHAPES))
def test_wrong_shapes_raise_invalid_input(thesis: Robot, shape: str) -> None:
    value = BAD_SHAPES[shape]
    for name, call in {**batch_calls(thesis), **single_calls(thesis)}.items():
        with pytest.raises(InvalidInputError, match=r"expected shape") as caught:
            call(value)
        assert caught.value.code == "invalid_input", name
        assert str(np.shape(value)) in str(caught.value), name  # the message shows what was given


@pytest.mark.parametrize(
    "method", ["jacobian", "platform_jacobian", "singularity", "platform_points", "crank_tips", "fk guess"]
)
def test_single_pose_methods_refuse_batches(thesis: Robot, method: str) -> None:
    with pytest.raises(InvalidInputError, match=r"expected shape \(6,\), got \(2, 6\)"):
        single_calls(thesis)[method](np.tile(HOME, (2, 1)))


@pytest.mark.parametrize("dtype", list(BAD_DTYPES))
def test_wrong_dtypes_raise_invalid_input(thesis: Robot, dtype: str) -> None:
    value = BAD_DTYPES[dtype]
    for name, call in {**batch_calls(thesis), **single_calls(thesis)}.items():
        with pytest.raises(
            InvalidInputError, match=r"expected real numbers, got an array of dtype"
        ) as caught:
            call(value)
        assert "pass floats" in str(caught.value), name


def test_none_is_not_a_pose(thesis: Robot) -> None:
    for name, call in {**batch_calls(thesis), **single_calls(thesis)}.items():
        if name == "fk guess":
            continue  # guess=None means "from home"
        with pytest.raises(InvalidInputError, match=r"dtype object"):
            call(None)


def test_bad_solver_and_check_arguments(thesis: Robot) -> None:
    with pytest.raises(InvalidInputError, match="max_iterations"):
        thesis.fk_details(np.zeros(6), max_iterations=0)
    for tolerance in (0.0, -1e-9, float("nan")):
        with pytest.raises(InvalidInputError, match="tolerance_m"):
            thesis.fk_details(np.zeros(6), tolerance_m=tolerance)
    with pytest.raises(InvalidInputError, match=r"times: expected shape \(3,\)"):
        thesis.check_trajectory(np.tile(HOME, (3, 1)), times=[0.0, 1.0])
    with pytest.raises(InvalidInputError, match="unknown thesis trajectory 'nope'"):
        parapose.thesis_trajectory("nope")
    for duration, rate in [(0.0, 1000.0), (-1.0, 1000.0), (1.0, 0.0), (float("nan"), 1000.0)]:
        with pytest.raises(InvalidInputError, match="must be finite and > 0"):
            parapose.thesis_trajectory("thesis-fk", duration=duration, rate_hz=rate)


def test_ragged_input_raises_invalid_input(thesis: Robot) -> None:
    with pytest.raises(InvalidInputError):
        thesis.ik([[0.0, 0.0, 0.1185, 0.0, 0.0, 0.0], [0.0, 0.0, 0.1185]])


# ------------------------------------------------------------------------------------------------
# Forward kinematics failures


@pytest.mark.parametrize(
    ("theta", "guess", "status"),
    [
        # Angles inside the ±90° limits that no pose of this assembly mode produces.
        ([1.5, -1.5] * 3, None, "verification_failed"),
        ([-1.5, 1.5] * 3, None, "stalled"),
        # Reachable angles (theta = 0 is home) but a guess half a turn away in yaw.
        ([0.0] * 6, [0.0, 0.0, 0.1185, 0.0, 0.0, 3.1], "stalled"),
    ],
)
def test_fk_failure_is_typed_with_status(
    thesis: Robot, theta: list[float], guess: list[float] | None, status: str
) -> None:
    with pytest.raises(ForwardKinematicsError) as caught:
        thesis.fk(theta, guess=guess)
    error = caught.value
    assert error.status == status
    assert error.samples == (0,) and error.code == "forward_kinematics"
    message = str(error)
    assert f"status {status}" in message and "forward kinematics failed for 1 of 1 sample(s)" in message
    assert "give a guess near the expected pose" in message
    pose, ok = thesis.fk(theta, guess=guess, strict=False)
    assert not ok and np.isnan(pose).all()


def test_fk_failure_in_a_batch_names_the_samples(thesis: Robot) -> None:
    good = thesis.ik(np.array([HOME, shifted(x=0.01), shifted(y=-0.01)]))
    theta = np.array([good[0], [1.5, -1.5] * 3, good[1], [1.5, -1.5] * 3, good[2]])
    with pytest.raises(ForwardKinematicsError) as caught:
        thesis.fk(theta)
    assert caught.value.samples == (1, 3)
    assert caught.value.status == "verification_failed"
    assert "2 of 5 sample(s) (first: sample 1" in str(caught.value)
    poses, ok = thesis.fk(theta, strict=False)
    np.testing.assert_array_equal(ok, [True, False, True, False, True])
    # The chain recovers after a failure: the samples after it are right.
    np.testing.assert_allclose(poses[[0, 2, 4]], thesis.fk(good), rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# Nothing panics across the FFI


def _core_calls() -> dict[str, Callable[[], Any]]:
    model = _core.RobotModel.builtin_thesis()
    home = model.home
    legs = (
        model.base_joints,
        model.crank_axes,
        model.crank_references,
        model.theta0,
        model.crank_offsets,
        model.crank_lengths,
        model.coupler_lengths,
        model.platform_joints,
        model.joint_limits,
    )

    def build(*changes: tuple[int, Any], branch: Any = None, tool: Any = None) -> Any:
        arrays = list(legs)
        for index, value in changes:
            arrays[index] = value
        return _core.RobotModel(*arrays, model.ik_branch if branch is None else branch, home, tool)

    return {
        "ik (3, 5)": lambda: model.ik(np.zeros((3, 5))),
        "ik (6, 4)": lambda: model.ik(np.zeros((6, 4))),
        "ik strided": lambda: model.ik(np.zeros((4, 12))[:, ::2]),
        "ik int64": lambda: model.ik(np.zeros((2, 6), dtype=np.int64)),
        "ik 1-D": lambda: model.ik(np.zeros(6)),
        "ik empty": lambda: model.ik(np.zeros((0, 6))),
        "ik nan": lambda: model.ik(np.full((2, 6), np.nan)),
        "ik huge": lambda: model.ik(np.full((2, 6), 1e308)),
        "fk guess (5,)": lambda: model.fk(np.zeros((1, 6)), np.zeros(5)),
        "fk empty": lambda: model.fk(np.zeros((0, 6)), home),
        "fk max_iterations 0": lambda: model.fk(np.zeros((1, 6)), home, True, 0),
        "fk max_iterations -1": lambda: model.fk(np.zeros((1, 6)), home, True, -1),
        "fk tolerance nan": lambda: model.fk(np.zeros((1, 6)), home, True, 50, float("nan")),
        "fk tolerance -1": lambda: model.fk(np.zeros((1, 6)), home, True, 50, -1.0),
        "fk verify nan": lambda: model.fk(np.zeros((1, 6)), home, True, 50, 1e-14, float("nan")),
        "fk huge angles": lambda: model.fk(np.full((1, 6), 1e300), home),
        "fk huge guess": lambda: model.fk(np.zeros((1, 6)), np.full(6, 1e300)),
        "fk cold 5000": lambda: model.fk(np.full((5000, 6), 3.0), home, False),
        "jacobians nan": lambda: model.jacobians(np.full(6, np.nan)),
        "jacobians (5,)": lambda: model.jacobians(np.zeros(5)),
        "assess empty": lambda: model.assess(np.zeros((0, 6))),
        "singularity nan": lambda: model.singularity(np.full(6, np.nan)),
        "singularity negative thresholds": lambda: model.singularity(home, -1.0, -1.0),
        "check_trajectory times": lambda: model.check_trajectory(np.zeros((3, 6)), np.zeros(2)),
        "check_trajectory empty": lambda: model.check_trajectory(np.zeros((0, 6))),
        "check_trajectory nan times": lambda: model.check_trajectory(
            np.tile(home, (3, 1)), np.array([0, np.nan, 1])
        ),
        "check_trajectory strided times": lambda: model.check_trajectory(
            np.tile(home, (3, 1)), np.zeros(6)[::2]
        ),
        "platform_points (7,)": lambda: model.platform_points(np.zeros(7)),
        "crank_tips nan": lambda: model.crank_tips(np.full(6, np.nan)),
        "thesis_trajectory unknown": lambda: _core.thesis_trajectory("nope", np.zeros(3)),
        "thesis_trajectory nan": lambda: _core.thesis_trajectory("thesis-fk", np.array([np.nan])),
        "thesis_trajectory_duration unknown": lambda: _core.thesis_trajectory_duration("nope"),
        "model branch 2": lambda: build(branch=np.full(6, 2, dtype=np.int8)),
        "model branch (3,)": lambda: build(branch=np.ones(3, dtype=np.int8)),
        "model base (5, 3)": lambda: build((0, model.base_joints[:5])),
        "model limits (6, 1)": lambda: build((8, model.joint_limits[:, :1])),
        "model nan base": lambda: build((0, model.base_joints * np.nan)),
        "model zero axes": lambda: build((1, model.crank_axes * 0.0)),
        "model nan tool": lambda: build(tool=np.full(6, np.nan)),
        "model tool (5,)": lambda: build(tool=np.zeros(5)),
    }


CORE_CALLS = _core_calls()


@pytest.mark.parametrize("name", list(CORE_CALLS))
def test_core_never_panics(name: str) -> None:
    try:
        CORE_CALLS[name]()
    except BaseException as error:
        assert not is_panic(error), f"{name}: {error!r}"
        assert isinstance(error, (ValueError, TypeError, OverflowError)), f"{name}: {error!r}"


# Finite values up to 1e150, NaN and ±inf. Above ~1e154 |d|^2 overflows inside the core; that
# range has its own (xfail) test below.
any_floats = st.one_of(
    st.floats(-1e150, 1e150, allow_nan=False, allow_infinity=False),
    st.sampled_from([np.nan, np.inf, -np.inf, 0.1185, 1e-300]),
)


@given(values=hnp.arrays(np.float64, st.tuples(st.integers(1, 4), st.just(6)), elements=any_floats))
def test_public_api_never_panics_on_arbitrary_floats(thesis: Robot, values: np.ndarray) -> None:
    calls: list[Callable[[], Any]] = [
        lambda: thesis.ik(values, strict=False),
        lambda: thesis.ik_details(values),
        lambda: thesis.fk(values, strict=False),
        lambda: thesis.fk_details(values, chained=False, max_iterations=5),
        lambda: thesis.assess(values),
        lambda: thesis.check_trajectory(values),
        lambda: thesis.jacobian(values[0]),
        lambda: thesis.singularity(values[0]),
        lambda: thesis.platform_points(values[0]),
        lambda: thesis.crank_tips(values[0]),
        lambda: thesis.fk(np.zeros(6), guess=values[0], strict=False),
    ]
    for call in calls:
        try:
            call()
        except BaseException as error:
            assert not is_panic(error), repr(error)
            assert isinstance(error, ParaposeError), repr(error)


@pytest.mark.parametrize("method", ["jacobian", "platform_jacobian", "singularity"])
def test_overflowing_finite_pose_raises_a_typed_error(thesis: Robot, method: str) -> None:
    with pytest.raises(ParaposeError):
        getattr(thesis, method)(np.full(6, 1e160))


# --- kinematic inputs: joint limits and magnitudes (issue 12) --------------------------------------


@pytest.mark.parametrize("angle_deg", [370.0, 100.0, -90.001])
def test_fk_refuses_angles_outside_the_joint_limits(angle_deg: float) -> None:
    robot = Robot.preset("thesis")
    theta = np.radians([10.0, -5.0, 0.0, 0.0, 5.0, -10.0])
    theta[2] = np.radians(angle_deg)
    with pytest.raises(InvalidInputError) as caught:
        robot.fk(theta)
    assert caught.value.code == "outside_joint_limits"
    assert "leg 3" in str(caught.value) and "outside its joint limits [-90, 90] deg" in str(caught.value)
    poses, ok = robot.fk(np.vstack([np.zeros(6), theta]), strict=False)
    assert ok.tolist() == [True, False] and np.isnan(poses[1]).all()
    with pytest.raises(InvalidInputError, match="sample 1, leg 3"):
        robot.check_joint_limits(np.vstack([np.zeros(6), theta]))


def test_fk_within_the_limits_still_converges_where_370_deg_used_to() -> None:
    robot = Robot.preset("thesis")
    ten = np.radians([10.0, -5.0, 0.0, 0.0, 5.0, -10.0])
    assert np.isfinite(robot.fk(ten)).all()


@pytest.mark.parametrize(
    ("call", "argument"),
    [
        ("ik", [0.0, 0.0, 1e300, 0.0, 0.0, 0.0]),
        ("ik", [[0.0, 0.0, 0.1185, 0.0, 0.0, 0.0], [-1e300, 0.0, 0.1185, 0.0, 0.0, 0.0]]),
        ("fk", [1e300, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ("jacobian", [0.0, 0.0, 0.1185, 1e300, 0.0, 0.0]),
        ("condition_number", [0.0, 0.0, 1e300, 0.0, 0.0, 0.0]),
    ],
)
def test_huge_finite_values_are_out_of_range(call: str, argument: list[float]) -> None:
    robot = Robot.preset("thesis")
    with pytest.raises(InvalidInputError) as caught:
        getattr(robot, call)(argument)
    assert caught.value.code == "out_of_range" and "out of range" in str(caught.value)
    assert "NaN" not in str(caught.value)
