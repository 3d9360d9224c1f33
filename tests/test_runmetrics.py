"""run_metrics against a hand-computed case: constant known errors of the estimate, the truth and the
tracker on a linear setpoint (so every interpolation is exact)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from parapose.cli.main import main
from parapose.emulate.truth import TruthRecorder, TruthRecording
from parapose.errors import InvalidInputError, RunLogError
from parapose.run.log import read_run_log
from parapose.run.metrics import run_metrics
from parapose.sim.metrics import METRICS
from runlog_synth import EPOCH_OFFSET_NS, START_NS, SyntheticRun, write_log

PERIOD_NS = 1_000_000
VELOCITY = np.array([0.01, -0.02, 0.005, 0.1, 0.05, -0.1])  # m/s, rad/s
HOME = np.array([0.0, 0.01, 0.12, 0.0, 0.0, 0.0])
D_ESTIMATE = np.array([1e-4, -2e-4, 0.0, 1e-3, 0.0, 2e-3])
D_TRUE = np.array([-3e-5, 0.0, 5e-5, 0.0, -4e-4, 0.0])
D_TRACKER = np.array([0.0, 7e-5, -1e-5, 2e-4, 0.0, 0.0])
LATENCY_S = 0.035


def _setpoint(t_s: np.ndarray) -> np.ndarray:
    return HOME + np.outer(t_s, VELOCITY)


def _run(n: int = 1200, stopping: int = 50) -> SyntheticRun:
    k = np.arange(n)
    time_s = k * PERIOD_NS * 1e-9
    monotonic_ns = START_NS + k * PERIOD_NS
    setpoint = _setpoint(time_s)
    # A tracker sample read every 30 ticks, 200 µs after arrival; rejected ones are wild.
    read = np.arange(60, n, 30)
    arrival_ns = monotonic_ns[read] - 200_000
    capture_s = (arrival_ns - round(LATENCY_S * 1e9) - START_NS) * 1e-9
    accepted = [i % 4 != 1 for i in range(read.size)]
    wild = np.where(np.array(accepted)[:, None], 0.0, 0.05)
    return SyntheticRun(
        monotonic_ns=monotonic_ns,
        time_s=time_s,
        phase=["running"] * (n - stopping) + ["stopping"] * stopping,
        pose_setpoint=setpoint,
        pose_estimate=setpoint + D_ESTIMATE,
        joint_setpoints_rad=np.zeros((n, 6)),
        joint_angles_rad=np.zeros((n, 6)),
        voltages_v=np.zeros((n, 6)),
        tracker_age_s=np.full(n, 0.01),
        tracker_tick=read,
        tracker_arrival_ns=arrival_ns,
        tracker_capture_ns=[None] * read.size,
        tracker_accepted=accepted,
        tracker_pose=_setpoint(capture_s) + D_TRACKER + wild,
        metadata={"epoch_offset_ns": str(EPOCH_OFFSET_NS), "tracker_latency_s": str(LATENCY_S)},
    )


def _expected(error: np.ndarray, duration_s: float, axis: int) -> dict[str, float]:
    """The metrics of a constant error (mm for x, y, z): trapezoidal ITAE of t|e| is exact."""
    e = abs(error[axis]) * (1e3 if axis < 3 else 1.0)
    return {"itae": e * duration_s**2 / 2, "nitae": e / 2, "rms": e, "max_abs": e, "steady_state": e}


def _check(metrics: dict[str, dict[str, float]], error: np.ndarray, duration_s: float) -> None:
    for axis, name in enumerate(("x", "y", "z", "alpha", "beta", "gamma")):
        for metric, value in _expected(error, duration_s, axis).items():
            assert metrics[name][metric] == pytest.approx(value, rel=1e-9, abs=1e-12), (name, metric)
        assert set(metrics[name]) == set(METRICS)


def test_metrics_of_a_known_run(tmp_path: Path) -> None:
    run = _run()
    write_log(tmp_path / "run.mcap", run)
    log = read_run_log(tmp_path / "run.mcap")
    # The truth, sampled half a period off the ticks and beyond both ends, on the same clock.
    truth_ns = START_NS - PERIOD_NS // 2 + np.arange(run.ticks + 1) * PERIOD_NS
    truth = TruthRecording(truth_ns, _setpoint((truth_ns - START_NS) * 1e-9) + D_TRUE)
    result = run_metrics(log, truth)
    duration_s = (run.ticks - 50 - 1) * PERIOD_NS * 1e-9
    assert result.ticks == run.ticks - 50 and result.duration_s == pytest.approx(duration_s)
    _check(result.metrics_measured, D_ESTIMATE, duration_s)
    assert result.metrics is not None
    _check(result.metrics, D_TRUE, duration_s)
    # The tracker: accepted samples captured in the running phase, at arrival − latency.
    capture_ns = run.tracker_arrival_ns - round(LATENCY_S * 1e9)
    inside = np.array(run.tracker_accepted) & (capture_ns <= run.monotonic_ns[run.ticks - 51])
    assert result.tracker_samples == int(inside.sum()) >= 10
    assert result.metrics_tracker is not None
    first = (capture_ns[inside][0] - START_NS) * 1e-9
    last = (capture_ns[inside][-1] - START_NS) * 1e-9
    span = last - first
    # ITAE is over time from the first sample: a constant error gives e·span²/2 as well.
    _check(result.metrics_tracker, D_TRACKER, span)
    document = result.to_dict()
    assert document["stop"] == "finished" and document["units"]["x"] == "mm" and document["notes"] == []


def test_without_truth_or_tracker_the_metrics_say_why(tmp_path: Path) -> None:
    run = _run()
    run.tracker_tick = run.tracker_tick[:5]
    run.tracker_arrival_ns = run.tracker_arrival_ns[:5]
    write_log(tmp_path / "run.mcap", run)
    result = run_metrics(read_run_log(tmp_path / "run.mcap"))
    assert result.metrics is None and result.metrics_tracker is None
    assert any("no truth" in note for note in result.notes)
    assert any("fewer than 10" in note for note in result.notes)


def test_a_truth_that_misses_the_run_is_refused(tmp_path: Path) -> None:
    run = _run()
    write_log(tmp_path / "run.mcap", run)
    truth = TruthRecording(run.monotonic_ns[100:], run.pose_setpoint[100:])
    with pytest.raises(InvalidInputError, match="outside the truth recording"):
        run_metrics(read_run_log(tmp_path / "run.mcap"), truth)


def test_a_null_estimate_is_an_error_not_a_nan(tmp_path: Path) -> None:
    run = _run()
    run.pose_estimate[300, 2] = np.nan
    write_log(tmp_path / "run.mcap", run)
    with pytest.raises(RunLogError, match="first tick 300") as caught:
        run_metrics(read_run_log(tmp_path / "run.mcap"))
    assert caught.value.code == "non_finite"


def test_cli_reports_the_metrics_of_a_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = _run()
    run.actuator_flags = np.where(np.arange(run.ticks) < 7, 2, 0)
    write_log(tmp_path / "run.mcap", run)
    truth_ns = START_NS - PERIOD_NS + np.arange(run.ticks + 2) * PERIOD_NS
    recorder = TruthRecorder(tmp_path / "truth.csv")
    for ns, pose in zip(truth_ns, _setpoint((truth_ns - START_NS) * 1e-9) + D_TRUE, strict=True):
        recorder.add(int(ns), pose)
    recorder.close()
    assert main(["runlog", str(tmp_path / "run.mcap"), "--truth", str(tmp_path / "truth.csv"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["stop"]["name"] == "finished" and report["running_ticks"] == run.ticks - 50
    assert report["metrics"]["z"]["max_abs"] == pytest.approx(D_TRUE[2] * 1e3)
    assert report["metrics_tracker"]["y"]["rms"] == pytest.approx(D_TRACKER[1] * 1e3)
    assert report["units"]["x"] == "mm" and report["problems"] == []
    assert report["actuator_flag_ticks"] == {"fault": 0, "at_limit": 7, "stopped": 0}
    # A cut log: read as far as it goes, with the problem said; --strict refuses it.
    write_log(tmp_path / "cut.mcap", run, stop=False)
    assert main(["runlog", str(tmp_path / "cut.mcap")]) == 0
    text = capsys.readouterr().out
    assert "none (the run was cut)" in text and "problem: the log has no /stop" in text
    assert "fault 0, at_limit 7, stopped 0" in text
    assert main(["runlog", str(tmp_path / "cut.mcap"), "--strict"]) == 1
    assert "no /stop" in capsys.readouterr().err
