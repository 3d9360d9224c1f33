"""The ``.mcap`` calibration source: a synthetic log of a known robot holding the poses of a plan
(angles and tracker poses from ``calibrate.synthesize``) gives back the same measurements, only from
samples taken while still; the bad inputs are clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import parapose
from parapose.calibrate import read_measurements, synthesize
from parapose.calibrate.logdata import MAX_JOINT_SPEED_RAD_S, STILL_WINDOW_S
from parapose.calibrate.measurements import Measurements
from parapose.errors import CalibrationError
from runlog_synth import EPOCH_OFFSET_NS, START_NS, SyntheticRun, write_log

PERIOD_NS = 5_000_000  # 200 Hz ticks keep the log small
DWELL_TICKS = 120  # 0.6 s
MOVE_TICKS = 40  # 0.2 s
TRACKER_PERIOD_NS = 34_482_759  # 29 Hz
LATENCY_S = 0.035


def _known_data() -> Measurements:
    robot = parapose.Robot.preset("thesis")
    offsets = np.array(
        [
            [0, 0, 0, 0, 0, 0],
            [4e-3, 0, 2e-3, 0, 0.02, 0],
            [-3e-3, 5e-3, -4e-3, 0.03, 0, -0.02],
            [2e-3, -4e-3, 6e-3, -0.02, 0.03, 0.05],
            [0, 0, -6e-3, 0, -0.04, 0.01],
        ]
    )
    angles = robot.ik(robot.home + offsets)
    return synthesize(robot, angles, noise_mm=0.0)


def _tour(data: Measurements, *, moving: bool = True) -> tuple[SyntheticRun, list[tuple[int, int]]]:
    """Hold each measurement's angles for a dwell, with linear joint moves between; a tracker sample at
    29 Hz throughout, the measured pose during a dwell and a wrong pose while moving. Returns the run
    and each dwell's (first, last) tick."""
    angles, dwells, pose_of_tick = [], [], []
    previous = data.angles[0] + 0.05  # the tour starts elsewhere: every dwell begins after a move
    for i, target in enumerate(data.angles):
        if moving or i > 0:
            ramp = np.linspace(0, 1, MOVE_TICKS, endpoint=False)[:, None]
            angles.append(previous + ramp * (target - previous))
            pose_of_tick += [-1] * MOVE_TICKS
        start = sum(len(a) for a in angles)
        angles.append(np.repeat(target[None, :], DWELL_TICKS, axis=0) if moving else np.zeros((0, 6)))
        pose_of_tick += [i] * (DWELL_TICKS if moving else 0)
        dwells.append((start, start + DWELL_TICKS - 1))
        previous = target
    theta = np.concatenate(angles)
    n = theta.shape[0]
    monotonic_ns = START_NS + np.arange(n) * PERIOD_NS
    capture_ns = np.arange(START_NS + 3_000_000, monotonic_ns[-1], TRACKER_PERIOD_NS)
    arrival_ns = capture_ns + round(LATENCY_S * 1e9)
    arrival_ns = arrival_ns[arrival_ns <= monotonic_ns[-1]]
    capture_ns = capture_ns[: arrival_ns.size]
    read_tick = np.searchsorted(monotonic_ns, arrival_ns, side="left")
    tick_at_capture = np.searchsorted(monotonic_ns, capture_ns, side="right") - 1
    which = np.array(pose_of_tick)[tick_at_capture]
    poses = np.where((which >= 0)[:, None], data.poses[np.maximum(which, 0)], data.poses[0] + 0.01)
    zeros = np.zeros((n, 6))
    run = SyntheticRun(
        monotonic_ns=monotonic_ns,
        time_s=np.arange(n) * PERIOD_NS * 1e-9,
        phase=["running"] * n,
        pose_setpoint=zeros,
        pose_estimate=zeros,
        joint_setpoints_rad=theta,
        joint_angles_rad=theta,
        voltages_v=zeros,
        tracker_age_s=np.full(n, 0.01),
        tracker_tick=read_tick,
        tracker_arrival_ns=arrival_ns,
        tracker_capture_ns=[None] * arrival_ns.size,
        tracker_accepted=[True] * arrival_ns.size,
        tracker_pose=poses,
        metadata={"epoch_offset_ns": str(EPOCH_OFFSET_NS), "tracker_latency_s": str(LATENCY_S)},
    )
    return run, dwells


def test_a_log_gives_back_the_measurements_of_the_still_samples(tmp_path: Path) -> None:
    data = _known_data()
    run, dwells = _tour(data)
    write_log(tmp_path / "calibration.mcap", run)
    got = read_measurements(tmp_path / "calibration.mcap")
    # Independently: the samples whose window of ticks around the capture fits a line (np.polyfit)
    # flatter than the threshold; among them all those captured half a window inside a dwell.
    capture_ns = run.tracker_arrival_ns - round(LATENCY_S * 1e9)
    half_ns = round(STILL_WINDOW_S * 0.5e9)
    t = run.monotonic_ns
    still = []
    for i, c in enumerate(capture_ns):
        window = (t >= c - half_ns) & (t <= c + half_ns)
        slope = np.polyfit((t[window] - c) * 1e-9, run.joint_angles_rad[window], 1)[0]
        if c - half_ns >= t[0] and c + half_ns <= t[-1] and np.all(np.abs(slope) < MAX_JOINT_SPEED_RAD_S):
            still.append(i)
    in_dwell = [
        i for a, b in dwells for i, c in enumerate(capture_ns) if t[a] + half_ns <= c <= t[b] - half_ns
    ]
    assert got.samples == len(still) and set(in_dwell) <= set(still) and len(in_dwell) >= data.samples
    for row in range(got.samples):
        match = np.flatnonzero(np.all(data.poses == got.poses[row], axis=1))
        assert match.size == 1, f"row {row}: a pose taken while moving"
        np.testing.assert_allclose(got.angles[row], data.angles[match[0]], rtol=0, atol=1e-15)
    held = {int(np.flatnonzero(np.all(data.poses == p, axis=1))[0]) for p in got.poses}
    assert held == set(range(data.samples))  # every held pose is measured
    assert got.times_s is not None and np.all(np.diff(got.times_s) > 0)


def _log(tmp_path: Path, run: SyntheticRun, **options: bool) -> Path:
    path = tmp_path / "calibration.mcap"
    write_log(path, run, **options)
    return path


@pytest.mark.parametrize(
    ("change", "code", "fragment"),
    [
        ("no_tracker_topic", "no_poses", "data without poses"),
        ("none_accepted", "no_poses", "none accepted"),
        ("no_angles", "no_angles", "data without angles"),
        ("no_latency", "mismatched_timestamps", "tracker_latency_s"),
        ("shifted", "mismatched_timestamps", "mismatched timestamps"),
        ("always_moving", "no_still_samples", "hold each pose"),
    ],
)
def test_bad_logs_are_clear_errors(tmp_path: Path, change: str, code: str, fragment: str) -> None:
    data = _known_data()
    run, _ = _tour(data, moving=change != "always_moving")
    options = {}
    if change == "no_tracker_topic":
        options["tracker_topic"] = False
    elif change == "none_accepted":
        run.tracker_accepted = [False] * len(run.tracker_accepted)
    elif change == "no_angles":
        run.joint_angles_rad[:] = np.nan
    elif change == "no_latency":
        del run.metadata["tracker_latency_s"]
    elif change == "shifted":
        run.tracker_arrival_ns = run.tracker_arrival_ns + 3_600 * 10**9  # an hour later: another clock
    with pytest.raises(CalibrationError, match=fragment) as caught:
        read_measurements(_log(tmp_path, run, **options))
    assert caught.value.code == code


def test_a_separate_pose_file_is_refused_for_a_log(tmp_path: Path) -> None:
    run, _ = _tour(_known_data())
    with pytest.raises(parapose.errors.InvalidInputError, match="no separate pose file"):
        read_measurements(_log(tmp_path, run), tmp_path / "poses.csv")
