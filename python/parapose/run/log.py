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
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import RunLogError
from .mcap_records import LogRecords, read_records

__all__ = ["RunLog", "TrackerSamples", "read_run_log"]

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
        The file ends before its footer, or has a record (summary and footer included) that does not
        decode: what is here is what was readable.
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


_SIX = "six"
_NUMBER = "number"
_NUMBER_OR_NULL = "number or null"
_INT = "integer"
_INT_OR_NULL = "integer or null"
_STR = "string"
_BOOL = "boolean"
_XYZ = "x, y, z"
_XYZW = "x, y, z, w"
_FIELDS: dict[str, dict[str, str]] = {
    "/control/setpoints": {
        "tick": _INT,
        "time_s": _NUMBER_OR_NULL,
        "pose_setpoint": _SIX,
        "joint_setpoints_rad": _SIX,
    },
    "/actuators/state": {"tick": _INT, "joint_angles_rad": _SIX, "voltages_v": _SIX},
    "/loop/timing": {
        "tick": _INT,
        "period_error_ns": _INT,
        "compute_ns": _INT,
        "tracker_age_s": _NUMBER_OR_NULL,
        "feedback": _STR,
        "phase": _STR,
    },
    _POSE_TOPIC: {"translation": _XYZ, "rotation": _XYZW},
    _TRACKER_TOPIC: {
        "tick": _INT,
        "sequence": _INT,
        "arrival_ns": _INT,
        "capture_ns": _INT_OR_NULL,
        "accepted": _BOOL,
        "pose": _SIX,
    },
    "/events": {"name": _STR, "message": _STR},
    "/stop": {"code": _INT, "name": _STR, "message": _STR, "tick": _INT},
}
"""The fields the reader uses, per topic, and their JSON kinds (docs/run-log.md)."""
_OPTIONAL: dict[str, dict[str, str]] = {"/actuators/state": {"flags": _INT}}


_NUMBER_TYPES = frozenset({int, float})
_NUMBER_OR_NULL_TYPES = frozenset({int, float, type(None)})
# ``json.loads`` makes only the exact built-in types (no subclasses), so ``type(v) in`` is the test.


def _is_six(value: Any) -> bool:
    return (
        type(value) is list
        and len(value) == 6
        and all(map(_NUMBER_OR_NULL_TYPES.__contains__, map(type, value)))
    )


def _has_numbers(keys: str) -> Callable[[Any], bool]:
    """A check of a JSON object with every key of ``keys`` (one character each), numbers or null."""

    def check(value: Any) -> bool:
        return (
            type(value) is dict
            and all(map(value.__contains__, keys))
            and all(map(_NUMBER_OR_NULL_TYPES.__contains__, map(type, map(value.__getitem__, keys))))
        )

    return check


_IS_KIND: dict[str, Callable[[Any], bool]] = {
    _SIX: _is_six,
    _XYZ: _has_numbers("xyz"),
    _XYZW: _has_numbers("xyzw"),
    _INT: lambda value: type(value) is int,
    _INT_OR_NULL: lambda value: value is None or type(value) is int,
    _NUMBER: lambda value: type(value) in _NUMBER_TYPES,
    _NUMBER_OR_NULL: lambda value: type(value) in _NUMBER_OR_NULL_TYPES,
    _STR: lambda value: type(value) is str,
    _BOOL: lambda value: type(value) is bool,
}
"""Whether a decoded JSON value is of a kind of :data:`_FIELDS`."""


def _decode(
    topic: str, messages: list[tuple[int, bytes]], problems: list[str]
) -> list[tuple[int, dict[str, Any]]]:
    """The messages of ``topic`` that are JSON objects with the fields the reader uses, as (log time,
    row); the others are left out and counted in ``problems``."""
    required = [(name, kind, _IS_KIND[kind]) for name, kind in _FIELDS.get(topic, {}).items()]
    optional = [(name, kind, _IS_KIND[kind]) for name, kind in _OPTIONAL.get(topic, {}).items()]
    out = []
    bad: list[str] = []
    loads = json.loads
    for index, (log_time, data) in enumerate(messages):
        try:
            value = loads(data)
        except (ValueError, UnicodeDecodeError, RecursionError):
            bad.append(f"message {index} is not JSON")
            continue
        if type(value) is not dict:
            bad.append(f"message {index} is not a JSON object")
            continue
        for name, _, is_kind in required:
            if name not in value or not is_kind(value[name]):
                break
        else:
            for name, _, is_kind in optional:
                if name in value and not is_kind(value[name]):
                    break
            else:
                out.append((log_time, value))
                continue
        wrong = [
            f"'{name}' ({kind})"
            for name, kind, is_kind in required
            if name not in value or not is_kind(value[name])
        ] + [
            f"'{name}' ({kind})"
            for name, kind, is_kind in optional
            if name in value and not is_kind(value[name])
        ]
        bad.append(f"message {index} lacks or mistypes {', '.join(wrong)}")
    if bad:
        problems.append(
            f"{topic}: {len(bad)} message(s) left out ({bad[0]}{', ...' if len(bad) > 1 else ''})"
        )
    return out


def _column(rows: list[dict[str, Any]], name: str) -> list[Any]:
    return [row[name] for row in rows]


def _floats(values: list[Any], width: int | None = None) -> NDArray[np.float64]:
    """JSON numbers (``null`` → NaN, checked by :func:`_decode`) as a float array, (n,) or (n, width)."""
    expected = (len(values),) if width is None else (len(values), width)
    if not values:
        return np.zeros(expected)
    return np.array(values, dtype=np.float64).reshape(expected)


def _ints(values: list[Any]) -> NDArray[np.int64]:
    """JSON integers (``null`` → -1) as int64; beyond int64 (a foreign writer) clipped."""
    try:
        return np.array(values, dtype=np.int64)
    except (OverflowError, TypeError):
        pass
    bound = np.iinfo(np.int64)
    return np.array(
        [-1 if v is None else min(max(int(v), bound.min), bound.max) for v in values], dtype=np.int64
    )


def _euler_from_transforms(rows: list[dict[str, Any]]) -> NDArray[np.float64]:
    """``foxglove.FrameTransform`` rows as poses (n, 6): translation m, ``R = Rz(γ) Ry(β) Rx(α)`` rad."""
    from scipy.spatial.transform import Rotation

    poses = _nan_rows(len(rows))
    if not rows:
        return poses
    nan = float("nan")
    xyz = [[nan if row["translation"][k] is None else row["translation"][k] for k in "xyz"] for row in rows]
    quaternion = [[nan if row["rotation"][k] is None else row["rotation"][k] for k in "xyzw"] for row in rows]
    poses[:, :3] = _floats(xyz, 3)
    q = _floats(quaternion, 4)
    with np.errstate(invalid="ignore", over="ignore"):
        valid = np.isfinite(q).all(axis=1) & (np.linalg.norm(q, axis=1) > 0.5)
    if valid.any():
        # Extrinsic x-y-z = Rz(γ) Ry(β) Rx(α), the runtime's quaternion_xyzw.
        poses[valid, 3:] = Rotation.from_quat(q[valid]).as_euler("xyz")
    return poses


def _tracker(rows: list[tuple[int, dict[str, Any]]]) -> TrackerSamples:
    if not rows:
        return TrackerSamples.empty()
    values = [row for _, row in rows]
    return TrackerSamples(
        tick=_ints(_column(values, "tick")),
        sequence=_ints(_column(values, "sequence")),
        arrival_ns=_ints(_column(values, "arrival_ns")),
        capture_ns=_ints(_column(values, "capture_ns")),
        accepted=np.array(_column(values, "accepted"), dtype=bool),
        pose=_floats(_column(values, "pose"), 6),
        log_time_ns=_ints([t for t, _ in rows]),
    )


def _clock_offset(
    raw: LogRecords, tracker: TrackerSamples, problems: list[str]
) -> tuple[int | None, str | None]:
    text = raw.metadata.get("epoch_offset_ns")
    if text is not None:
        try:
            return int(text), "metadata"
        except ValueError:
            problems.append(f"metadata epoch_offset_ns {text[:40]!r} is not an integer; not used")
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

    Any file that starts with the MCAP magic is read, however damaged: cut at any byte, a chunk whose
    CRC does not match, a record that does not decode, a garbled summary or footer. What is read is
    the file's intact prefix (up to the first damaged record), messages without the fields their
    topic needs are left out, and every such thing is one sentence in :attr:`RunLog.problems`.

    Raises
    ------
    RunLogError
        ``missing_file``, ``not_mcap`` (always); with ``strict``, for an incomplete log (the error's
        ``log`` is what was readable): ``truncated_log``, ``corrupt_log``, ``no_stop``, ``bad_message``.
    """
    file = Path(path)
    raw = read_records(file)
    problems = list(raw.problems)
    decoded = {topic: _decode(topic, raw.messages.get(topic, []), problems) for topic in _FIELDS}
    index = {
        topic: {int(row["tick"]): i for i, (_, row) in enumerate(decoded[topic])} for topic in _TICK_TOPICS
    }
    pose_by_time = {t: i for i, (t, _) in enumerate(decoded[_POSE_TOPIC])}
    setpoint_times = {tick: decoded["/control/setpoints"][i][0] for tick, i in index[_TICK_TOPICS[0]].items()}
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
    pick = lambda topic: [decoded[topic][index[topic][tick]][1] for tick in ticks]  # noqa: E731
    s_rows, a_rows, t_rows = (pick(topic) for topic in _TICK_TOPICS)
    log_time_ns = _ints([setpoint_times[tick] for tick in ticks])
    all_poses = _euler_from_transforms([row for _, row in decoded[_POSE_TOPIC]])
    pose_estimate = all_poses[np.array([pose_by_time[int(t)] for t in log_time_ns], dtype=np.int64)]
    tracker = _tracker(decoded[_TRACKER_TOPIC])
    offset, offset_source = _clock_offset(raw, tracker, problems)
    stops = [row for _, row in decoded["/stop"]]
    stop = stops[-1] if stops else None
    if stop is None:
        problems.append("the log has no /stop message (the run was cut before the runtime finalised the log)")
    log = RunLog(
        path=str(file),
        tick=np.array(ticks, dtype=np.int64),
        time_s=_floats([np.nan if v is None else v for v in _column(s_rows, "time_s")]),
        log_time_ns=log_time_ns,
        monotonic_ns=None if offset is None else log_time_ns - offset,
        phase=np.array(_column(t_rows, "phase"), dtype=str),
        feedback=np.array(_column(t_rows, "feedback"), dtype=str),
        pose_setpoint=_floats(_column(s_rows, "pose_setpoint"), 6),
        pose_estimate=pose_estimate,
        joint_setpoints_rad=_floats(_column(s_rows, "joint_setpoints_rad"), 6),
        joint_angles_rad=_floats(_column(a_rows, "joint_angles_rad"), 6),
        voltages_v=_floats(_column(a_rows, "voltages_v"), 6),
        period_error_ns=_ints(_column(t_rows, "period_error_ns")),
        compute_ns=_ints(_column(t_rows, "compute_ns")),
        tracker_age_s=_floats([np.nan if v is None else v for v in _column(t_rows, "tracker_age_s")]),
        actuator_flags=_ints([row.get("flags", 0) for row in a_rows])
        if any("flags" in row for row in a_rows)
        else None,
        tracker=tracker,
        events=[row for _, row in decoded["/events"]],
        stop=stop,
        metadata=raw.metadata,
        clock_offset_ns=offset,
        clock_offset_source=offset_source,
        truncated=raw.problem_code is not None,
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
