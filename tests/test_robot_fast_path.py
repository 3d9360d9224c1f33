"""The per-call fast paths of ``Robot.ik``, ``Robot.fk`` and ``Robot.jacobian`` against the
checked batch paths they short-cut: the same values for good input, and for every bad input the
same outcome (the same exception type, message and code, or the same returned value).

The fast path (``parapose._core.RobotModel.ik_one`` and siblings) answers only a float64 ``(6,)``
input whose values are finite and in range and whose solution is ok; it returns None for anything
else and the public method then runs the batch path (``Robot._ik_batch`` and siblings). The tests
call both routes with each input.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import parapose
from parapose.errors import ParaposeError

ROBOT = parapose.Robot.preset("thesis")
HOME = ROBOT.home
GOOD_POSE = HOME + np.array([0.004, -0.003, 0.002, 0.02, -0.01, 0.03])
GOOD_THETA = ROBOT.ik(GOOD_POSE)


def outcome(call: Callable[[], Any]) -> tuple[str, Any]:
    """What a call gives: ``("value", array)`` or ``("error", (type, message, code))``."""
    try:
        return "value", call()
    except ParaposeError as error:
        return "error", (type(error), str(error), getattr(error, "code", None))


def assert_same_outcome(fast: Callable[[], Any], checked: Callable[[], Any]) -> None:
    kind, value = outcome(fast)
    expected_kind, expected = outcome(checked)
    assert kind == expected_kind, (value, expected)
    if kind == "error":
        assert value == expected
    elif isinstance(expected, tuple):  # strict=False: (values, ok)
        for a, b in zip(value, expected, strict=True):
            np.testing.assert_array_equal(a, b)
    else:
        np.testing.assert_array_equal(value, expected)
        assert np.asarray(value).dtype == np.asarray(expected).dtype


def mirrored_pose() -> np.ndarray:
    pose = HOME.copy()
    pose[2] = 2.0 * ROBOT.crank_offsets[0] - HOME[2]
    return pose


POSE_INPUTS = {
    "good": GOOD_POSE,
    "good list": GOOD_POSE.tolist(),
    "good float32": GOOD_POSE.astype(np.float32),
    "good int": np.zeros(6, dtype=np.int64),
    "batch of two": np.vstack([GOOD_POSE, HOME]),
    "strided view": np.repeat(GOOD_POSE, 2)[::2],
    "nan": np.array([np.nan, 0, 0.12, 0, 0, 0]),
    "inf": np.array([0, np.inf, 0.12, 0, 0, 0]),
    "-inf angle": np.array([0, 0, 0.12, 0, 0, -np.inf]),
    "out of range": np.array([2e6, 0, 0.12, 0, 0, 0]),
    "out of range angle": np.array([0, 0, 0.12, 0, 0, -1.5e6]),
    "at the range": np.array([0, 0, 0.12, 0, 0, 1e6]),
    "unreachable": np.array([0, 0, 0.4, 0, 0, 0]),
    "outside limits": HOME + np.array([0, 0, 0.02, 0, 0, 0]),
    "other assembly": mirrored_pose(),
    "five values": np.zeros(5),
    "seven values": np.zeros(7),
    "2-d single row": GOOD_POSE.reshape(1, 6),
    "0-d": np.float64(0.1),
    "empty": np.zeros((0, 6)),
    "strings": np.array(["a"] * 6),
    "objects": np.array([object()] * 6, dtype=object),
    "bool": np.ones(6, dtype=bool),
    "complex": np.zeros(6, dtype=complex),
    "none": None,
    "text": "pose",
}


@pytest.mark.parametrize("name", POSE_INPUTS)
def test_ik_fast_path_gives_what_the_batch_path_gives(name: str) -> None:
    value = POSE_INPUTS[name]
    assert_same_outcome(lambda: ROBOT.ik(value), lambda: ROBOT._ik_batch(value, True))
    assert_same_outcome(lambda: ROBOT.ik(value, strict=False), lambda: ROBOT._ik_batch(value, False))


@pytest.mark.parametrize("name", POSE_INPUTS)
def test_jacobian_fast_path_gives_what_the_checked_path_gives(name: str) -> None:
    value = POSE_INPUTS[name]
    assert_same_outcome(lambda: ROBOT.jacobian(value), lambda: ROBOT._jacobian_checked(value))


THETA_INPUTS = {
    "good": GOOD_THETA,
    "good list": GOOD_THETA.tolist(),
    "home": np.zeros(6),
    "nan": np.array([np.nan, 0, 0, 0, 0, 0]),
    "inf": np.array([0, 0, 0, 0, 0, np.inf]),
    "out of range": np.array([0, 0, 0, 0, 0, 3e6]),
    "outside limits": np.array([0, 0, 0, 0, 0, 3.0]),
    "at the limits": ROBOT.joint_limits[:, 1].copy(),
    "no convergence": np.array([1.2, -1.2, 1.2, -1.2, 1.2, -1.2]),
    "five values": np.zeros(5),
    "batch of two": np.vstack([GOOD_THETA, GOOD_THETA]),
    "strings": np.array(["a"] * 6),
    "none": None,
}

GUESSES = {
    "none": None,
    "good": GOOD_POSE,
    "list": GOOD_POSE.tolist(),
    "nan": np.array([np.nan, 0, 0.12, 0, 0, 0]),
    "out of range": np.array([0, 0, 0.12, 0, 0, 5e6]),
    "wrong shape": np.zeros(4),
    "far away": np.array([0.3, 0.3, -0.5, 1.0, 1.0, 1.0]),
}


@pytest.mark.parametrize("theta_name", THETA_INPUTS)
@pytest.mark.parametrize("guess_name", GUESSES)
def test_fk_fast_path_gives_what_the_batch_path_gives(theta_name: str, guess_name: str) -> None:
    theta, guess = THETA_INPUTS[theta_name], GUESSES[guess_name]
    assert_same_outcome(lambda: ROBOT.fk(theta, guess), lambda: ROBOT._fk_batch(theta, guess, True))
    assert_same_outcome(
        lambda: ROBOT.fk(theta, guess, strict=False), lambda: ROBOT._fk_batch(theta, guess, False)
    )


def test_good_single_inputs_take_the_fast_path(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = parapose.Robot.preset("thesis")

    def refuse(*_: Any) -> None:
        raise AssertionError("the batch path ran")

    for name in ("_ik_batch", "_fk_batch", "_jacobian_checked"):
        monkeypatch.setattr(robot, name, refuse)
    np.testing.assert_array_equal(robot.ik(GOOD_POSE), ROBOT.ik(GOOD_POSE[None])[0])
    np.testing.assert_array_equal(robot.fk(GOOD_THETA), ROBOT.fk(GOOD_THETA[None])[0])
    np.testing.assert_array_equal(robot.fk(GOOD_THETA, GOOD_POSE), ROBOT.fk(GOOD_THETA[None], GOOD_POSE)[0])
    np.testing.assert_array_equal(robot.jacobian(GOOD_POSE), ROBOT._jacobian_checked(GOOD_POSE))


def test_a_pose_gives_the_same_bits_alone_and_in_a_batch() -> None:
    rng = np.random.default_rng(3)
    poses = HOME + rng.uniform(-1, 1, (200, 6)) * np.array([0.02, 0.02, 0.01, 0.05, 0.05, 0.05])
    batch, ok = ROBOT.ik(poses, strict=False)
    for pose, angles, good in zip(poses, batch, ok, strict=True):
        if good:
            np.testing.assert_array_equal(ROBOT.ik(pose), angles)


# The 6-UPS robot: StewartRobot.ik's fast path (UpsModel.ik_strict) against its batch path.
STEWART = parapose.StewartRobot.preset("linuxcnc-hexapod")
STEWART_HOME = STEWART.home
STEWART_GOOD = STEWART_HOME + np.array([0.01, -0.02, 0.015, 0.03, -0.02, 0.05])

STEWART_POSE_INPUTS = {
    **{
        name: value
        for name, value in POSE_INPUTS.items()
        if name not in ("good", "batch of two", "strided view")
    },
    "good": STEWART_GOOD,
    "good list": STEWART_GOOD.tolist(),
    "batch of two": np.vstack([STEWART_GOOD, STEWART_HOME]),
    "strided view": np.repeat(STEWART_GOOD, 2)[::2],
    "2-d single row": STEWART_GOOD.reshape(1, 6),
    "outside the stroke": STEWART_HOME + np.array([0, 0, 0.4, 0, 0, 0]),
    "past a cone": STEWART_HOME + np.array([0.3, 0, -0.1, 0, 0, 0]),
    "one bad row": np.vstack([STEWART_GOOD, STEWART_HOME + np.array([0, 0, 0.4, 0, 0, 0])]),
    "strut on its base joint": np.array([*(STEWART.base_joints[0] - STEWART.platform_joints[0]), 0, 0, 0]),
}


@pytest.mark.parametrize("name", STEWART_POSE_INPUTS)
def test_stewart_ik_fast_path_gives_what_the_batch_path_gives(name: str) -> None:
    value = STEWART_POSE_INPUTS[name]
    assert_same_outcome(lambda: STEWART.ik(value), lambda: STEWART._ik_batch(value, True))
    assert_same_outcome(lambda: STEWART.ik(value, strict=False), lambda: STEWART._ik_batch(value, False))


def test_good_stewart_inputs_take_the_fast_path(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = parapose.StewartRobot.preset("linuxcnc-hexapod")

    def refuse(*_: Any) -> None:
        raise AssertionError("the batch path ran")

    monkeypatch.setattr(robot, "_ik_batch", refuse)
    batch = np.vstack([STEWART_GOOD, STEWART_HOME])
    np.testing.assert_array_equal(robot.ik(STEWART_GOOD), STEWART._ik_batch(STEWART_GOOD, True))
    np.testing.assert_array_equal(robot.ik(batch), STEWART._ik_batch(batch, True))
    # A pose gives the same bits alone as in a batch.
    np.testing.assert_array_equal(robot.ik(batch)[1], robot.ik(STEWART_HOME))
