"""Synthetic MCAP logs of known content, written as the runtime writes them (``logger.rs``: the same
topics, schema names, JSON field names, ``null`` for non-finite numbers, log time = wall clock =
CLOCK_MONOTONIC + a fixed offset), with the ``mcap`` package's writer: what the tests of
``parapose.run.log`` read back."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer
from numpy.typing import NDArray

EPOCH_OFFSET_NS = 1_797_000_000_000_000_000 - 5_000_000_000_000
"""Wall clock − CLOCK_MONOTONIC of the synthetic logger, ns."""
START_NS = 5_000_000_000_000
"""CLOCK_MONOTONIC of tick 0, ns."""


def quaternion_xyzw(alpha: float, beta: float, gamma: float) -> list[float]:
    """The runtime's ``quaternion_xyzw``: ``q = qz(γ) qy(β) qx(α)`` as (x, y, z, w)."""
    sr, cr = math.sin(alpha / 2), math.cos(alpha / 2)
    sp, cp = math.sin(beta / 2), math.cos(beta / 2)
    sy, cy = math.sin(gamma / 2), math.cos(gamma / 2)
    return [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]


def _num(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _six(values: NDArray[np.float64]) -> list[float | None]:
    return [_num(v) for v in values]


@dataclass
class SyntheticRun:
    """What a log holds, per tick (N ticks, every tick; the writer decimates) and per tracker sample."""

    monotonic_ns: NDArray[np.int64]
    time_s: NDArray[np.float64]
    phase: list[str]
    pose_setpoint: NDArray[np.float64]
    pose_estimate: NDArray[np.float64]
    joint_setpoints_rad: NDArray[np.float64]
    joint_angles_rad: NDArray[np.float64]
    voltages_v: NDArray[np.float64]
    tracker_age_s: NDArray[np.float64]
    actuator_flags: NDArray[np.int64] | None = None
    """The replies' status bits per tick; None: a log without them (as before the runtime logged them)."""
    feedback: list[str] = field(default_factory=list)
    tracker_tick: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    tracker_arrival_ns: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    tracker_capture_ns: list[int | None] = field(default_factory=list)
    tracker_accepted: list[bool] = field(default_factory=list)
    tracker_pose: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    metadata: dict[str, str] = field(default_factory=lambda: {"period_s": "0.001", "mode": "setpoint"})

    def __post_init__(self) -> None:
        if not self.feedback:
            self.feedback = ["fused"] * len(self.phase)

    @property
    def ticks(self) -> int:
        return len(self.phase)


def moving_run(n: int = 400, period_s: float = 1e-3, stopping: int = 20, seed: int = 0) -> SyntheticRun:
    """A run of ``n`` ticks (the last ``stopping`` in the stopping phase) of arbitrary known signals."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    time_s = k * period_s
    setpoint = np.column_stack(
        [
            0.01 * np.sin(2 * time_s),
            0.005 * time_s,
            0.12 + 0.0 * time_s,
            0.1 * time_s,
            -0.05 * time_s,
            0.2 * time_s,
        ]
    )
    return SyntheticRun(
        monotonic_ns=START_NS + k * round(period_s * 1e9) + rng.integers(0, 20_000, n),
        time_s=time_s,
        phase=["running"] * (n - stopping) + ["stopping"] * stopping,
        pose_setpoint=setpoint,
        pose_estimate=setpoint + 1e-5 * rng.standard_normal((n, 6)),
        joint_setpoints_rad=rng.uniform(-0.5, 0.5, (n, 6)),
        joint_angles_rad=rng.uniform(-0.5, 0.5, (n, 6)),
        voltages_v=rng.uniform(-5, 5, (n, 6)),
        tracker_age_s=np.where(k < 3, np.nan, 0.01),
        actuator_flags=np.where((k >= 50) & (k < 60), 2, 0) | np.where(k >= n - stopping, 4, 0),
        feedback=["fused"] * (n // 2) + ["angle_only"] * (n - n // 2),
    )


def write_log(
    path: Path,
    run: SyntheticRun,
    *,
    decimation: int = 1,
    stop: bool = True,
    finish: bool = True,
    chunk_size: int = 1024 * 1024,
    tracker_topic: bool = True,
) -> dict[str, Any] | None:
    """Write ``run`` as the runtime would: returns the stop message written (None without one).

    ``finish=False`` leaves the file without its summary and footer (a cut run); ``decimation``
    logs every n-th tick's samples (events, tracker samples and the stop always).
    """
    stream = path.open("wb")
    writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.NONE)
    writer.start(profile="", library="tests/runlog_synth")
    schema = lambda name: writer.register_schema(name, "jsonschema", json.dumps({"title": name}).encode())  # noqa: E731
    frame, log, setpoints, actuators, timing, tracker, stop_schema = (
        schema(name)
        for name in (
            "foxglove.FrameTransform",
            "foxglove.Log",
            "parapose.Setpoints",
            "parapose.ActuatorState",
            "parapose.LoopTiming",
            "parapose.TrackerSample",
            "parapose.StopReason",
        )
    )
    channel = lambda topic, schema_id: writer.register_channel(topic, "json", schema_id)  # noqa: E731
    ids = {
        "/platform/pose": channel("/platform/pose", frame),
        "/platform/setpoint": channel("/platform/setpoint", frame),
        "/control/setpoints": channel("/control/setpoints", setpoints),
        "/actuators/state": channel("/actuators/state", actuators),
        "/loop/timing": channel("/loop/timing", timing),
        "/events": channel("/events", log),
        "/stop": channel("/stop", stop_schema),
    }
    if tracker_topic:
        ids["/tracker/pose"] = channel("/tracker/pose", tracker)
    writer.add_metadata("parapose.run", run.metadata)
    sequence = 0

    def emit(topic: str, log_time: int, message: dict[str, Any]) -> None:
        nonlocal sequence
        sequence += 1
        stamped = {"timestamp": {"sec": log_time // 10**9, "nsec": log_time % 10**9}, **message}
        data = json.dumps(stamped, allow_nan=False).encode()
        writer.add_message(ids[topic], log_time=log_time, data=data, publish_time=log_time, sequence=sequence)

    def transform(child: str, pose: NDArray[np.float64]) -> dict[str, Any]:
        x, y, z, w = quaternion_xyzw(*pose[3:])
        return {
            "parent_frame_id": "base",
            "child_frame_id": child,
            "translation": {"x": _num(pose[0]), "y": _num(pose[1]), "z": _num(pose[2])},
            "rotation": {"x": _num(x), "y": _num(y), "z": _num(z), "w": _num(w)},
        }

    start_wall = int(run.monotonic_ns[0]) + EPOCH_OFFSET_NS
    emit(
        "/events",
        start_wall,
        {"level": 2, "message": "started at tick 0", "name": "started", "file": "", "line": 0},
    )
    for tick in range(run.ticks):
        t = int(run.monotonic_ns[tick]) + EPOCH_OFFSET_NS
        if tick % decimation == 0:
            emit("/platform/pose", t, transform("platform", run.pose_estimate[tick]))
            emit("/platform/setpoint", t, transform("platform_setpoint", run.pose_setpoint[tick]))
            emit(
                "/control/setpoints",
                t,
                {
                    "tick": tick,
                    "time_s": _num(run.time_s[tick]),
                    "pose_setpoint": _six(run.pose_setpoint[tick]),
                    "joint_setpoints_rad": _six(run.joint_setpoints_rad[tick]),
                },
            )
            emit(
                "/actuators/state",
                t,
                {
                    "tick": tick,
                    "joint_angles_rad": _six(run.joint_angles_rad[tick]),
                    "voltages_v": _six(run.voltages_v[tick]),
                    **({} if run.actuator_flags is None else {"flags": int(run.actuator_flags[tick])}),
                },
            )
            emit(
                "/loop/timing",
                t,
                {
                    "tick": tick,
                    "period_error_ns": 1000 + tick,
                    "compute_ns": 20_000 + tick,
                    "tracker_age_s": _num(run.tracker_age_s[tick]),
                    "feedback": run.feedback[tick],
                    "phase": run.phase[tick],
                },
            )
        for i in np.flatnonzero(run.tracker_tick == tick) if tracker_topic else ():
            emit(
                "/tracker/pose",
                t,
                {
                    "tick": tick,
                    "sequence": int(i),
                    "arrival_ns": int(run.tracker_arrival_ns[i]),
                    "capture_ns": run.tracker_capture_ns[i],
                    "accepted": bool(run.tracker_accepted[i]),
                    "pose": _six(run.tracker_pose[i]),
                },
            )
    written = None
    if stop:
        t = int(run.monotonic_ns[-1]) + EPOCH_OFFSET_NS + 1000
        written = {
            "code": 0,
            "name": "finished",
            "message": "the trajectory ran to its end",
            "tick": run.ticks - 1,
            "time_s": _num(run.time_s[-1]),
            "index": None,
            "value": None,
            "timing": {"period_ns": 1_000_000, "ticks": run.ticks},
            "telemetry_dropped": 0,
        }
        emit("/stop", t, written)
    if finish:
        writer.finish()
    else:
        writer.flush()  # the chunks so far, no summary, no footer
    stream.close()
    return written
