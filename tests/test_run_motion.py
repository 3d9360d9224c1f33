"""The supervisor's motion limits from the run file: ``[safety]``'s setpoint-rate and oscillation keys
(derived by default, given, or off) reach the runtime, a run reports the limits in force and the peaks
it saw, and a limit crossed is its own stop naming the joint."""

from __future__ import annotations

import math

import numpy as np
import pytest

from parapose import Robot
from parapose.run import load_run_string, run_experiment
from runfiles import thesis_run

BASE = thesis_run(
    0.5,
    sections="""
[tracker]
kind = "none"
[loop]
realtime = false
[safety]
max_missed_replies = 50
""",
)


class _FollowingRobot:
    """Actuators that are where they were told to be (setpoint mode), from the trajectory's start."""

    def __init__(self, start_angles: np.ndarray) -> None:
        self.angles = tuple(float(a) for a in start_angles)

    def read_state(self, timeout_s: float) -> tuple[tuple[float, ...], None, int]:
        return self.angles, None, 0

    def exchange(
        self, sequence: int, mode: str, values: tuple[float, ...], timeout_s: float
    ) -> tuple[tuple[float, ...], None, int]:
        self.angles = tuple(values)
        return self.angles, None, 0


def _run(tmp_path, extra: str) -> dict:
    run = load_run_string(BASE + extra)
    start = Robot.preset("thesis").ik(run.trajectory.poses[0])
    result = run_experiment(run, tmp_path, actuators=_FollowingRobot(np.asarray(start)), figures=False)
    return result.report


def test_the_keys_are_derived_given_or_off() -> None:
    derived = load_run_string(BASE).limits
    assert derived["max_setpoint_rate_rad_s"] is None and derived["max_oscillation_rad"] is None
    given = load_run_string(
        BASE
        + "max_setpoint_rate_deg_s = 90.0\nmax_setpoint_oscillation_deg = 2.0\noscillation_cutoff_hz = 20\n"
    ).limits
    assert given["max_setpoint_rate_rad_s"] == pytest.approx(math.pi / 2)
    assert given["max_oscillation_rad"] == pytest.approx(math.radians(2.0))
    assert given["oscillation_cutoff_hz"] == 20.0
    off = load_run_string(BASE + "check_setpoint_rate = false\ncheck_setpoint_oscillation = false\n").limits
    assert off["max_setpoint_rate_rad_s"] == math.inf and off["max_oscillation_rad"] == math.inf


def test_a_run_reports_the_derived_limits_and_its_peaks(tmp_path) -> None:
    report = _run(tmp_path, "")
    assert report["stop"]["name"] == "finished", report["stop"]
    motion = report["motion"]
    # Derived: 3 × the trajectory's peak joint speed + 0.35 rad a period (1 kHz).
    assert 350.0 < motion["max_setpoint_rate_rad_s"] < 360.0
    assert 0.07 <= motion["max_oscillation_rad"] < 0.08
    # The peak is the trajectory's own joint speed (1-3 rad/s) plus what the controller adds; on a
    # loaded machine missed replies step the PI's setpoint (8 rad/s seen), still far below the limit.
    assert 0.0 < motion["peak_setpoint_rate_rad_s"] < 0.1 * motion["max_setpoint_rate_rad_s"]
    assert 0 <= motion["peak_setpoint_rate_joint"] < 6
    assert motion["peak_oscillation_rad"] < motion["max_oscillation_rad"]


def test_a_given_rate_below_the_trajectory_stops_naming_the_joint(tmp_path) -> None:
    report = _run(tmp_path, "max_setpoint_rate_deg_s = 0.01\n")
    stop = report["stop"]
    assert (stop["name"], stop["code"]) == ("joint_setpoint_rate", 24)
    assert 0 <= stop["index"] < 6 and stop["value"] > math.radians(0.01)
    assert "max_setpoint_rate_deg_s" in stop["message"]
    assert report["motion"]["max_setpoint_rate_rad_s"] == pytest.approx(math.radians(0.01))


def test_off_reports_no_limit(tmp_path) -> None:
    report = _run(tmp_path, "check_setpoint_rate = false\ncheck_setpoint_oscillation = false\n")
    assert report["stop"]["name"] == "finished", report["stop"]
    assert report["motion"]["max_setpoint_rate_rad_s"] is None
    assert report["motion"]["max_oscillation_rad"] is None
