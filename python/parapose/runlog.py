"""The runtime's MCAP log of one run, read into arrays: :func:`read_run_log` → :class:`RunLog`.

The runtime (``crates/parapose-rt/src/logger.rs``, ``docs/run-log.md``) writes JSON messages on these
topics, log time = the tick's wall clock (ns since the Unix epoch):

- ``/platform/pose`` (``foxglove.FrameTransform``): :attr:`RunLog.pose_estimate` (quaternion → rad);
- ``/control/setpoints`` (``parapose.Setpoints``): ``tick``, ``time_s``, ``pose_setpoint``,
  ``joint_setpoints_rad``;
- ``/actuators/state`` (``parapose.ActuatorState``): ``joint_angles_rad``, ``voltages_v``, ``flags``;
- ``/loop/timing`` (``parapose.LoopTiming``): ``period_error_ns``, ``compute_ns``, ``tracker_age_s``,
  ``feedback``, ``phase``;
- ``/tracker/pose`` (``parapose.TrackerSample``): :attr:`RunLog.tracker`, one per new tracker sample;
- ``/events`` (``foxglove.Log``): :attr:`RunLog.events`;
- ``/stop`` (``parapose.StopReason``): :attr:`RunLog.stop`, always the last message.

``/platform/setpoint`` repeats the setpoint as a transform (for Foxglove) and is not read. The
per-tick topics are joined on their ``tick`` field (``/platform/pose`` has none: it shares its log time
with the tick's ``/control/setpoints``), so a log written with tick decimation joins as well; a tick
missing from one of them (a log cut inside a tick) is left out and said in :attr:`RunLog.problems`.

Clocks: the log times are wall clock, the tracker's ``arrival_ns`` and the emulators' capture times
are ``CLOCK_MONOTONIC``. :attr:`RunLog.monotonic_ns` puts the ticks on the monotonic clock with the
logger's offset (wall − monotonic): from the metadata key ``epoch_offset_ns`` when the log has it,
else estimated from the tracker samples as ``min(log time − arrival_ns)`` (exact when the runtime
stamps a sample with its arrival, else within the shortest arrival-to-tick delay, microseconds over
a run), else None (no tracker samples: nothing ties the two clocks).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import RunLogError

__all__ = ["MCAP_MAGIC", "RunLog", "TrackerSamples", "read_run_log"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
"""The 8 bytes every MCAP file starts (and ends) with."""
METADATA_NAME = "parapose.run"
"""The metadata record the runtime writes (period, mode, controller, tracker latency, ...)."""
_TICK_TOPICS = ("/control/setpoints", "/actuators/state", "/loop/timing")
_POSE_TOPIC = "/platform/pose"
_TRACKER_TOPIC = "/tracker/pose"


def _nan_rows(n: int) -> NDArray[np.float64]:
    return np.full((n, 6), np.nan)


@dataclass(frozen=True, eq=False)
class TrackerSamples:
    """The tracker samples the loop read (``/tracker/pose``), in log order; M = 0 when absent.

    Attributes
    ----------
    tick : ndarray of int64, shape (M,)
        The tick that read the sample.
    sequence : ndarray of int64, shape (M,)
        The tracker's sequence number.
    arrival_ns : ndarray of int64, shape (M,)
        When the sample arrived, ``CLOCK_MONOTONIC`` ns of the runtime.
    capture_ns : ndarray of int64, shape (M,)
        The tracker's capture time, ns on the tracker's clock; -1 when the tracker sends none (the
        ASCII C-Track frame).
    accepted : ndarray of bool, shape (M,)
        Whether the supervisor accepted the sample.
    pose : ndarray, shape (M, 6)
        x, y, z (m), alpha, beta, gamma (rad) in the tracker frame.
    log_time_ns : ndarray of int64, shape (M,)
        The message's log time, wall-clock ns.
    """

    tick: NDArray[np.int64]
    sequence: NDArray[np.int64]
    arrival_ns: NDArray[np.int64]
    capture_ns: NDArray[np.int64]
    accepted: NDArray[np.bool_]
    pose: NDArray[np.float64]
    log_time_ns: NDArray[np.int64]

    @classmethod
    def empty(cls) -> TrackerSamples:
        """No samples (a log without ``/tracker/pose``)."""
        ints = np.zeros(0, dtype=np.int64)
        return cls(ints, ints, ints, ints, np.zeros(0, dtype=bool), np.zeros((0, 6)), ints)

    def __len__(self) -> int:
        return int(self.tick.shape[0])

    def select(self, mask: NDArray[np.bool_]) -> TrackerSamples:
        """The samples where ``mask`` (M,) is true."""
        return TrackerSamples(**{f.name: getattr(self, f.name)[mask] for f in fields(self)})


@dataclass(frozen=True, eq=False)
class RunLog:
    """One run's log, per tick (N logged ticks, sorted by tick), SI units.

    Attributes
    ----------
    path : str
        The file read.
    tick : ndarray of int64, shape (N,)
        Tick numbers (gaps of the decimation when the log was decimated).
    time_s : ndarray, shape (N,)
        Trajectory time of the tick, s.
    log_time_ns : ndarray of int64, shape (N,)
        Wall clock of the tick (its MCAP log time), ns since the Unix epoch.
    monotonic_ns : ndarray of int64, shape (N,), or None
        The tick's wake-up on ``CLOCK_MONOTONIC``, ns (see the module docs); None when the log
        cannot tell (``clock_offset_source`` None).
    phase, feedback : ndarray of str, shape (N,)
        ``running`` | ``stopping``; ``fused`` | ``angle_only``.
    pose_setpoint, pose_estimate : ndarray, shape (N, 6)
        x, y, z (m), alpha, beta, gamma (rad); NaN where the runtime logged ``null`` (not finite).
    joint_setpoints_rad, joint_angles_rad : ndarray, shape (N, 6)
        Joint setpoints and measured actuator angles, rad.
    voltages_v : ndarray, shape (N, 6)
        Motor voltages, V.
    period_error_ns, compute_ns : ndarray of int64, shape (N,)
        Wake-up error against the schedule and compute time of the tick, ns.
    tracker_age_s : ndarray, shape (N,)
        Age of the newest tracker sample, s; NaN before the first one.
    actuator_flags : ndarray of int64, shape (N,), or None
        The status bits of the actuators' latest reply (1 fault, 2 a joint at its limit, 4 stopped);
        None for a log written before the runtime logged them.
    tracker : TrackerSamples
        The tracker samples (empty when the log has no ``/tracker/pose``).
    events : list of dict
        The ``/events`` messages (``foxglove.Log``: timestamp, level, message, name, ...).
    stop : dict or None
        The ``/stop`` message (code, name, message, tick, time_s, index, value, timing,
        telemetry_dropped); None when the log has none (the run was cut).
    metadata : dict of str
        The ``parapose.run`` metadata record.
    clock_offset_ns : int or None
        Wall clock − ``CLOCK_MONOTONIC`` of the logger, ns.
    clock_offset_source : {"metadata", "tracker"} or None
        Where :attr:`clock_offset_ns` came from.
    truncated : bool
        The file ends before its footer (or has a record that does not decode): what is here is
        what was readable.
    problems : tuple of str
        What is incomplete about this log, one sentence each (empty for a complete log).
    """

    path: str
    tick: NDArray[np.int64]
    time_s: NDArray[np.float64]
    log_time_ns: NDArray[np.int64]
    monotonic_ns: NDArray[np.int64] | None
    phase: NDArray[np.str_]
    feedback: NDArray[np.str_]
    pose_setpoint: NDArray[np.float64]
    pose_estimate: NDArray[np.float64]
    joint_setpoints_rad: NDArray[np.float64]
    joint_angles_rad: NDArray[np.float64]
    voltages_v: NDArray[np.float64]
    period_error_ns: NDArray[np.int64]
    compute_ns: NDArray[np.int64]
    tracker_age_s: NDArray[np.float64]
    actuator_flags: NDArray[np.int64] | None = None
    tracker: TrackerSamples = field(default_factory=TrackerSamples.empty)
    events: list[dict[str, Any]] = field(default_factory=list)
    stop: dict[str, Any] | None = None
    metadata: dict[str, str] = field(default_factory=dict)
    clock_offset_ns: int | None = None
    clock_offset_source: str | None = None
    truncated: bool = False
    problems: tuple[str, ...] = ()

    _PER_TICK = (
        "tick",
        "time_s",
        "log_time_ns",
        "monotonic_ns",
        "phase",
        "feedback",
        "pose_setpoint",
        "pose_estimate",
        "joint_setpoints_rad",
        "joint_angles_rad",
        "voltages_v",
        "period_error_ns",
        "compute_ns",
        "tracker_age_s",
        "actuator_flags",
    )

    def __len__(self) -> int:
        return int(self.tick.shape[0])

    @property
    def complete(self) -> bool:
        """The file was read to its footer and ends with ``/stop``."""
        return not self.problems

    def select(self, mask: NDArray[np.bool_]) -> RunLog:
        """The ticks where ``mask`` (N,) is true; the tracker samples, events and stop are kept."""
        changes: dict[str, Any] = {}
        for name in self._PER_TICK:
            value = getattr(self, name)
            changes[name] = None if value is None else value[mask]
        return replace(self, **changes)

    def running(self) -> RunLog:
        """The ticks of the running phase (the stopping ramp left out)."""
        return self.select(self.phase == "running")

    def require_monotonic(self) -> NDArray[np.int64]:
        """:attr:`monotonic_ns`, or a :class:`RunLogError` (``no_clock``) saying why it is unknown."""
        if self.monotonic_ns is None:
            raise RunLogError(
                f"{self.path}: the log has no metadata 'epoch_offset_ns' and no tracker samples, so its "
                "ticks cannot be put on CLOCK_MONOTONIC (needed to join the tracker or a truth recording); "
                "record the run with a tracker, or with a runtime that writes 'epoch_offset_ns'",
                code="no_clock",
            )
        return self.monotonic_ns


@dataclass
class _Raw:
    """The records of a file, as read."""

    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    metadata: dict[str, str] = field(default_factory=dict)
    problem: str | None = None
    problem_code: str | None = None


def _read_records(path: Path) -> _Raw:
    """Every message (by topic: log time, data) and the metadata, up to the first unreadable byte."""
    from mcap.exceptions import EndOfFile, McapError
    from mcap.records import Channel, Message, Metadata
    from mcap.stream_reader import CRCValidationError, StreamReader

    try:
        stream = path.open("rb")
    except FileNotFoundError:
        raise RunLogError(
            f"{path}: no such file; give the MCAP log the run wrote", code="missing_file"
        ) from None
    except OSError as error:
        raise RunLogError(f"{path}: cannot open ({error.strerror})", code="missing_file") from None
    raw = _Raw()
    with stream:
        magic = stream.read(len(MCAP_MAGIC))
        if magic != MCAP_MAGIC:
            what = "an empty file" if not magic else f"starts with {magic[:8]!r}"
            raise RunLogError(
                f"{path}: not an MCAP file ({what}); give the .mcap log written by the runtime",
                code="not_mcap",
            )
        stream.seek(0)
        topics: dict[int, str] = {}
        records: Iterator[Any] = StreamReader(stream, validate_crcs=True).records
        try:
            for record in records:
                if isinstance(record, Message):
                    topic = topics.get(record.channel_id)
                    if topic is None:
                        raise McapError(f"message on unknown channel {record.channel_id}")
                    raw.messages.setdefault(topic, []).append((record.log_time, record.data))
                elif isinstance(record, Channel):
                    topics[record.id] = record.topic
                elif isinstance(record, Metadata) and record.name == METADATA_NAME:
                    raw.metadata = dict(record.metadata)
        except EndOfFile:
            raw.problem = "the file ends before its footer (truncated: the run or the copy was cut)"
            raw.problem_code = "truncated_log"
        except (McapError, CRCValidationError, ValueError, UnicodeDecodeError) as error:
            raw.problem = f"a record does not decode ({error}); read up to it"
            raw.problem_code = "corrupt_log"
    return raw


def _decode(path: Path, topic: str, messages: list[tuple[int, bytes]]) -> list[dict[str, Any]]:
    out = []
    for index, (_, data) in enumerate(messages):
        try:
            value = json.loads(data)
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise RunLogError(
                f"{path}: {topic} message {index} is not JSON ({error})", code="bad_message"
            ) from None
        if not isinstance(value, dict):
            raise RunLogError(f"{path}: {topic} message {index} is not a JSON object", code="bad_message")
        out.append(value)
    return out


def _column(path: Path, topic: str, rows: list[dict[str, Any]], name: str) -> list[Any]:
    try:
        return [row[name] for row in rows]
    except KeyError:
        index = next(i for i, row in enumerate(rows) if name not in row)
        raise RunLogError(
            f"{path}: {topic} message {index} has no field '{name}' (fields: {', '.join(rows[index])})",
            code="bad_message",
        ) from None


def _floats(path: Path, topic: str, values: list[Any], width: int | None = None) -> NDArray[np.float64]:
    """JSON numbers (``null`` → NaN) as a float array, (n,) or (n, width)."""
    expected = (len(values),) if width is None else (len(values), width)
    if not values:
        return np.zeros(expected)
    try:
        array = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise RunLogError(
            f"{path}: {topic}: a field is not a number or an array of numbers", code="bad_message"
        ) from None
    if array.shape != expected:
        raise RunLogError(
            f"{path}: {topic}: a field has shape {array.shape[1:]}, expected {expected[1:]}",
            code="bad_message",
        )
    return array


def _ints(values: list[Any]) -> NDArray[np.int64]:
    return np.array([-1 if v is None else int(v) for v in values], dtype=np.int64)


def _euler_from_transforms(path: Path, rows: list[dict[str, Any]]) -> NDArray[np.float64]:
    """``foxglove.FrameTransform`` rows as poses (n, 6): translation m, ``R = Rz(γ) Ry(β) Rx(α)`` rad."""
    from scipy.spatial.transform import Rotation

    translation = _column(path, _POSE_TOPIC, rows, "translation")
    rotation = _column(path, _POSE_TOPIC, rows, "rotation")
    try:
        xyz = [[t["x"], t["y"], t["z"]] for t in translation]
        quaternion = [[q["x"], q["y"], q["z"], q["w"]] for q in rotation]
    except (KeyError, TypeError):
        raise RunLogError(
            f"{path}: {_POSE_TOPIC}: a translation without x, y, z or a rotation without x, y, z, w",
            code="bad_message",
        ) from None
    poses = _nan_rows(len(rows))
    if not rows:
        return poses
    poses[:, :3] = _floats(path, _POSE_TOPIC, xyz, 3)
    q = _floats(path, _POSE_TOPIC, quaternion, 4)
    valid = np.isfinite(q).all(axis=1) & (np.linalg.norm(q, axis=1) > 0.5)
    if valid.any():
        # Extrinsic x-y-z = Rz(γ) Ry(β) Rx(α), the runtime's quaternion_xyzw.
        poses[valid, 3:] = Rotation.from_quat(q[valid]).as_euler("xyz")
    return poses


def _by_tick(path: Path, topic: str, rows: list[dict[str, Any]]) -> dict[int, int]:
    ticks = _column(path, topic, rows, "tick")
    return {int(tick): index for index, tick in enumerate(ticks)}


def _tracker(path: Path, raw: _Raw) -> TrackerSamples:
    messages = raw.messages.get(_TRACKER_TOPIC, [])
    if not messages:
        return TrackerSamples.empty()
    rows = _decode(path, _TRACKER_TOPIC, messages)
    column = lambda name: _column(path, _TRACKER_TOPIC, rows, name)  # noqa: E731
    return TrackerSamples(
        tick=_ints(column("tick")),
        sequence=_ints(column("sequence")),
        arrival_ns=_ints(column("arrival_ns")),
        capture_ns=_ints(column("capture_ns")),
        accepted=np.array([bool(v) for v in column("accepted")], dtype=bool),
        pose=_floats(path, _TRACKER_TOPIC, column("pose"), 6),
        log_time_ns=np.array([t for t, _ in messages], dtype=np.int64),
    )


def _clock_offset(path: Path, raw: _Raw, tracker: TrackerSamples) -> tuple[int | None, str | None]:
    text = raw.metadata.get("epoch_offset_ns")
    if text is not None:
        try:
            return int(text), "metadata"
        except ValueError:
            raise RunLogError(
                f"{path}: metadata epoch_offset_ns {text!r} is not an integer", code="bad_message"
            ) from None
    if len(tracker):
        return int(np.min(tracker.log_time_ns - tracker.arrival_ns)), "tracker"
    return None, None


def read_run_log(path: str | os.PathLike[str], *, strict: bool = True) -> RunLog:
    """Read the MCAP log of one run.

    Parameters
    ----------
    path : path-like
        The ``.mcap`` file the runtime wrote.
    strict : bool
        Raise when the log is incomplete (truncated, or without ``/stop``); with False, return what
        was readable with :attr:`RunLog.problems` saying what is missing.

    Raises
    ------
    RunLogError
        ``missing_file``, ``not_mcap``, ``bad_message``, ``no_stop``; ``truncated_log`` and
        ``corrupt_log`` (the error's ``log`` is what was readable) with ``strict``.
    """
    file = Path(path)
    raw = _read_records(file)
    problems = [] if raw.problem is None else [raw.problem]
    decoded = {topic: _decode(file, topic, raw.messages.get(topic, [])) for topic in _TICK_TOPICS}
    index = {topic: _by_tick(file, topic, decoded[topic]) for topic in _TICK_TOPICS}
    setpoints, actuators, timing = (decoded[topic] for topic in _TICK_TOPICS)
    pose_messages = raw.messages.get(_POSE_TOPIC, [])
    pose_rows = _decode(file, _POSE_TOPIC, pose_messages)
    pose_by_time = {t: i for i, (t, _) in enumerate(pose_messages)}
    setpoint_times = {
        tick: raw.messages["/control/setpoints"][i][0] for tick, i in index[_TICK_TOPICS[0]].items()
    }
    all_ticks = set().union(*(set(i) for i in index.values()))
    ticks = sorted(
        tick
        for tick in all_ticks
        if all(tick in index[topic] for topic in _TICK_TOPICS) and setpoint_times[tick] in pose_by_time
    )
    if len(ticks) < len(all_ticks):
        problems.append(
            f"{len(all_ticks) - len(ticks)} tick(s) lack one of {', '.join(_TICK_TOPICS)}, {_POSE_TOPIC} "
            "and were left out"
        )
    pick = lambda topic, rows: [rows[index[topic][tick]] for tick in ticks]  # noqa: E731
    s_rows = pick("/control/setpoints", setpoints)
    a_rows = pick("/actuators/state", actuators)
    t_rows = pick("/loop/timing", timing)
    s_col = lambda name: _column(file, "/control/setpoints", s_rows, name)  # noqa: E731
    a_col = lambda name: _column(file, "/actuators/state", a_rows, name)  # noqa: E731
    t_col = lambda name: _column(file, "/loop/timing", t_rows, name)  # noqa: E731
    log_time_ns = np.array([setpoint_times[tick] for tick in ticks], dtype=np.int64)
    all_poses = _euler_from_transforms(file, pose_rows)
    pose_estimate = all_poses[np.array([pose_by_time[int(t)] for t in log_time_ns], dtype=np.int64)]
    tracker = _tracker(file, raw)
    offset, offset_source = _clock_offset(file, raw, tracker)
    stops = _decode(file, "/stop", raw.messages.get("/stop", []))
    stop = stops[-1] if stops else None
    if stop is None:
        problems.append("the log has no /stop message (the run was cut before the runtime finalised the log)")
    log = RunLog(
        path=str(file),
        tick=np.array(ticks, dtype=np.int64),
        time_s=_floats(file, "/control/setpoints", s_col("time_s")),
        log_time_ns=log_time_ns,
        monotonic_ns=None if offset is None else log_time_ns - offset,
        phase=np.array(t_col("phase"), dtype=str),
        feedback=np.array(t_col("feedback"), dtype=str),
        pose_setpoint=_floats(file, "/control/setpoints", s_col("pose_setpoint"), 6),
        pose_estimate=pose_estimate,
        joint_setpoints_rad=_floats(file, "/control/setpoints", s_col("joint_setpoints_rad"), 6),
        joint_angles_rad=_floats(file, "/actuators/state", a_col("joint_angles_rad"), 6),
        voltages_v=_floats(file, "/actuators/state", a_col("voltages_v"), 6),
        period_error_ns=_ints(t_col("period_error_ns")),
        compute_ns=_ints(t_col("compute_ns")),
        tracker_age_s=_floats(file, "/loop/timing", t_col("tracker_age_s")),
        actuator_flags=_ints(a_col("flags")) if any("flags" in row for row in a_rows) else None,
        tracker=tracker,
        events=_decode(file, "/events", raw.messages.get("/events", [])),
        stop=stop,
        metadata=raw.metadata,
        clock_offset_ns=offset,
        clock_offset_source=offset_source,
        truncated=raw.problem is not None,
        problems=tuple(problems),
    )
    if strict and problems:
        code = raw.problem_code or ("no_stop" if stop is None else "bad_message")
        raise RunLogError(
            f"{file}: incomplete log: {'; '.join(problems)}. {len(ticks)} tick(s) and {len(tracker)} "
            "tracker sample(s) were readable; read them with read_run_log(path, strict=False)",
            code=code,
            log=log,
        )
    return log
