"""parapose.run.log: the runtime's MCAP log read back from synthetic logs of known content."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from parapose.errors import RunLogError
from parapose.run.log import read_run_log
from runlog_synth import EPOCH_OFFSET_NS, moving_run, write_log


def _with_tracker(run, every: int = 7):  # type: ignore[no-untyped-def]
    """Tracker samples read by every ``every``-th tick, arrived 0..3 µs before it (one exactly at it)."""
    ticks = np.arange(5, run.ticks, every)
    run.tracker_tick = ticks
    run.tracker_arrival_ns = run.monotonic_ns[ticks] - (np.arange(ticks.size) % 4) * 1000
    run.tracker_capture_ns = [None if i % 3 == 0 else 123_000 + i for i in range(ticks.size)]
    run.tracker_accepted = [i % 5 != 0 for i in range(ticks.size)]
    run.tracker_pose = run.pose_setpoint[ticks] + 1e-4
    return run


def test_read_back_equals_written(tmp_path: Path) -> None:
    run = _with_tracker(moving_run())
    run.pose_estimate[10, 0] = np.nan  # logged as null
    path = tmp_path / "run.mcap"
    stop = write_log(path, run)
    log = read_run_log(path)
    assert log.complete and not log.truncated and log.problems == ()
    np.testing.assert_array_equal(log.tick, np.arange(run.ticks))
    np.testing.assert_array_equal(log.time_s, run.time_s)
    np.testing.assert_array_equal(log.log_time_ns, run.monotonic_ns + EPOCH_OFFSET_NS)
    for name in ("pose_setpoint", "joint_setpoints_rad", "joint_angles_rad", "voltages_v"):
        np.testing.assert_array_equal(getattr(log, name), getattr(run, name), err_msg=name)
    # The estimate goes through a quaternion: equal to rounding; the null stays NaN.
    assert np.isnan(log.pose_estimate[10, 0]) and np.isfinite(np.delete(log.pose_estimate, 10, axis=0)).all()
    np.testing.assert_allclose(log.pose_estimate, run.pose_estimate, atol=1e-12)
    np.testing.assert_array_equal(log.phase, run.phase)
    np.testing.assert_array_equal(log.feedback, run.feedback)
    np.testing.assert_array_equal(log.period_error_ns, 1000 + np.arange(run.ticks))
    np.testing.assert_array_equal(log.compute_ns, 20_000 + np.arange(run.ticks))
    np.testing.assert_array_equal(np.isnan(log.tracker_age_s), np.isnan(run.tracker_age_s))
    assert log.actuator_flags is not None and run.actuator_flags is not None
    np.testing.assert_array_equal(log.actuator_flags, run.actuator_flags)
    assert log.stop is not None and {k: v for k, v in log.stop.items() if k != "timestamp"} == stop
    assert [e["name"] for e in log.events] == ["started"]
    assert log.metadata == run.metadata
    # Tracker samples, and the clock offset from them (one arrived exactly at its tick: exact).
    t = log.tracker
    np.testing.assert_array_equal(t.tick, run.tracker_tick)
    np.testing.assert_array_equal(t.arrival_ns, run.tracker_arrival_ns)
    np.testing.assert_array_equal(t.capture_ns, [-1 if c is None else c for c in run.tracker_capture_ns])
    np.testing.assert_array_equal(t.accepted, run.tracker_accepted)
    np.testing.assert_array_equal(t.pose, run.tracker_pose)
    assert log.clock_offset_source == "tracker" and log.clock_offset_ns == EPOCH_OFFSET_NS
    assert log.monotonic_ns is not None
    np.testing.assert_array_equal(log.monotonic_ns, run.monotonic_ns)


def test_a_log_without_actuator_flags_reads_as_none(tmp_path: Path) -> None:
    run = moving_run()
    run.actuator_flags = None
    path = tmp_path / "run.mcap"
    write_log(path, run)
    log = read_run_log(path)
    assert log.complete and log.actuator_flags is None
    assert log.running().actuator_flags is None


def test_running_is_the_running_phase(tmp_path: Path) -> None:
    run = moving_run(n=100, stopping=15)
    write_log(tmp_path / "run.mcap", run)
    log = read_run_log(tmp_path / "run.mcap")
    running = log.running()
    assert len(running) == 85 and set(running.phase) == {"running"}
    np.testing.assert_array_equal(running.pose_setpoint, run.pose_setpoint[:85])
    assert running.stop == log.stop


def test_decimated_ticks_join(tmp_path: Path) -> None:
    run = moving_run(n=300)
    run.metadata["epoch_offset_ns"] = str(EPOCH_OFFSET_NS)
    write_log(tmp_path / "run.mcap", run, decimation=4)
    log = read_run_log(tmp_path / "run.mcap")
    kept = np.arange(0, 300, 4)
    np.testing.assert_array_equal(log.tick, kept)
    np.testing.assert_array_equal(log.joint_angles_rad, run.joint_angles_rad[kept])
    np.testing.assert_allclose(log.pose_estimate, run.pose_estimate[kept], atol=1e-12)
    np.testing.assert_array_equal(log.phase, np.array(run.phase)[kept])
    assert log.clock_offset_source == "metadata" and log.monotonic_ns is not None
    np.testing.assert_array_equal(log.monotonic_ns, run.monotonic_ns[kept])


def test_no_tracker_topic_is_empty_and_has_no_clock(tmp_path: Path) -> None:
    write_log(tmp_path / "run.mcap", moving_run(n=50), tracker_topic=False)
    log = read_run_log(tmp_path / "run.mcap")
    assert len(log.tracker) == 0 and log.tracker.pose.shape == (0, 6)
    assert log.monotonic_ns is None and log.clock_offset_source is None
    with pytest.raises(RunLogError, match="CLOCK_MONOTONIC") as caught:
        log.require_monotonic()
    assert caught.value.code == "no_clock"


def test_missing_stop_is_reported(tmp_path: Path) -> None:
    write_log(tmp_path / "run.mcap", moving_run(n=50), stop=False)
    with pytest.raises(RunLogError, match="no /stop") as caught:
        read_run_log(tmp_path / "run.mcap")
    assert caught.value.code == "no_stop"
    partial = caught.value.log
    assert partial is not None and len(partial) == 50 and partial.stop is None  # type: ignore[attr-defined]
    log = read_run_log(tmp_path / "run.mcap", strict=False)
    assert log.stop is None and not log.complete and not log.truncated and len(log) == 50


def test_truncated_file_is_reported_with_what_was_readable(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    run = moving_run(n=400)
    write_log(path, run, chunk_size=4096)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(RunLogError, match="truncated") as caught:
        read_run_log(cut)
    assert caught.value.code == "truncated_log"
    log = read_run_log(cut, strict=False)
    assert log.truncated and log.stop is None and 50 < len(log) < 400
    np.testing.assert_array_equal(log.tick, np.arange(len(log)))  # whole ticks, in order
    np.testing.assert_array_equal(log.joint_angles_rad, run.joint_angles_rad[: len(log)])
    # A finished file without its footer (the writer never finished) is truncated too.
    write_log(tmp_path / "unfinished.mcap", run, finish=False)
    assert read_run_log(tmp_path / "unfinished.mcap", strict=False).truncated


def test_missing_and_foreign_files_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(RunLogError, match="no such file") as caught:
        read_run_log(tmp_path / "absent.mcap")
    assert caught.value.code == "missing_file"
    (tmp_path / "text.mcap").write_text("t_s,x_mm\n0,1\n")
    with pytest.raises(RunLogError, match="not an MCAP file") as caught:
        read_run_log(tmp_path / "text.mcap")
    assert caught.value.code == "not_mcap"
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(RunLogError, match="empty file"):
        read_run_log(tmp_path / "empty.mcap")


def test_a_corrupt_chunk_is_reported(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    write_log(path, moving_run(n=200), chunk_size=4096)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # inside a chunk: its CRC no longer matches
    path.write_bytes(bytes(data))
    log = read_run_log(path, strict=False)
    assert log.truncated and any("does not decode" in p for p in log.problems)
    with pytest.raises(RunLogError) as caught:
        read_run_log(path)
    assert caught.value.code == "corrupt_log"
