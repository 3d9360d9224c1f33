"""The metrics of a run of the runtime (docs/design.md §7), from its MCAP log: :func:`run_metrics`.

The same metrics, units and formatting as :class:`parapose.sim.result.SimulationResult` (the core's
``pose_metrics``: ``x, y, z`` in mm, angles in rad, ``lag_s`` in s), of the running phase (the
stopping ramp left out), with the pose setpoint as the reference, against three responses:

- ``metrics``: the true pose, from a truth recording (:func:`parapose.emulate.truth.read_truth`)
  interpolated at the ticks' ``CLOCK_MONOTONIC`` instants (same machine, same clock); None without one;
- ``metrics_measured``: the runtime's pose estimate (``/platform/pose``) at every logged tick;
- ``metrics_tracker``: the accepted tracker samples against the setpoint at their capture instant,
  ``arrival_ns − tracker_latency_s`` (the metadata of the log), interpolated on the ticks; None
  when there are fewer than :data:`MIN_TRACKER_SAMPLES` inside the running phase. The tracker pose is
  in the tracker frame: this compares like with like when that frame is the base frame (the
  emulators, or a registered tracker).

The times are the ticks' trajectory times ``time_s``: the lag needs them uniform (a log with skipped
ticks, or the tracker's samples, gives a NaN lag, as the core does for non-uniform times).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..emulate.truth import TruthRecording
from ..errors import InvalidInputError, RunLogError
from ..sim.metrics import UNITS, json_nulls, metrics_dict
from .log import RunLog

__all__ = ["MIN_TRACKER_SAMPLES", "RunMetrics", "run_metrics"]

MIN_TRACKER_SAMPLES = 10
"""Fewest accepted tracker samples inside the running phase for ``metrics_tracker``."""

Metrics = dict[str, dict[str, float]]


@dataclass(frozen=True)
class RunMetrics:
    """The metrics of one logged run; ``{axis: {metric: value}}`` in the units of :data:`UNITS`.

    Attributes
    ----------
    metrics, metrics_measured, metrics_tracker : dict or None
        Against the true pose, the estimate and the tracker samples (see the module docs).
    ticks : int
        Logged ticks of the running phase.
    tracker_samples : int
        Tracker samples used by ``metrics_tracker`` (0 when it is None).
    duration_s : float
        Trajectory time from the first to the last running tick, s.
    stop : str or None
        The stop's name (``finished``, ...); None for a log without ``/stop``.
    notes : tuple of str
        Why a metric set is None.
    """

    metrics: Metrics | None
    metrics_measured: Metrics
    metrics_tracker: Metrics | None
    ticks: int
    tracker_samples: int
    duration_s: float
    stop: str | None
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (NaN as None), with the units."""
        return json_nulls(
            {
                "metrics": self.metrics,
                "metrics_measured": self.metrics_measured,
                "metrics_tracker": self.metrics_tracker,
                "ticks": self.ticks,
                "tracker_samples": self.tracker_samples,
                "duration_s": self.duration_s,
                "stop": self.stop,
                "notes": list(self.notes),
                "units": UNITS,
            }
        )


def _metrics(
    times_s: NDArray[np.float64],
    reference: NDArray[np.float64],
    response: NDArray[np.float64],
    steady_state_fraction: float,
    max_lag_s: float,
) -> Metrics:
    try:
        raw = _core.pose_metrics(
            np.ascontiguousarray(times_s), reference, response, steady_state_fraction, max_lag_s
        )
    except _core.SimulationError as error:
        raise InvalidInputError(f"metrics of the run: {error.args[-1]}") from None
    return metrics_dict(raw)


def _finite(log: RunLog, name: str, values: NDArray[np.float64]) -> None:
    bad = np.flatnonzero(~np.isfinite(values).reshape(values.shape[0], -1).all(axis=1))
    if bad.size:
        raise RunLogError(
            f"{log.path}: {name} is not finite at {bad.size} running tick(s), first tick "
            f"{int(log.tick[bad[0]])} (the runtime logs null there); the metrics need every value",
            code="non_finite",
        )


def _tracker_metrics(
    running: RunLog, steady_state_fraction: float, max_lag_s: float
) -> tuple[Metrics | None, int, str | None]:
    samples = running.tracker.select(running.tracker.accepted)
    if len(samples) < MIN_TRACKER_SAMPLES:
        return None, 0, f"{len(samples)} accepted tracker sample(s) (fewer than {MIN_TRACKER_SAMPLES})"
    latency = running.metadata.get("tracker_latency_s")
    if latency is None:
        return None, 0, "the log's metadata has no tracker_latency_s (the capture instants are unknown)"
    monotonic = running.require_monotonic()
    capture_ns = samples.arrival_ns - round(float(latency) * 1e9)
    inside = (capture_ns >= monotonic[0]) & (capture_ns <= monotonic[-1])
    if np.count_nonzero(inside) < MIN_TRACKER_SAMPLES:
        return (
            None,
            0,
            f"{np.count_nonzero(inside)} accepted tracker sample(s) captured in the running phase "
            f"(fewer than {MIN_TRACKER_SAMPLES})",
        )
    at = (capture_ns[inside] - monotonic[0]).astype(np.float64)
    ticks = (monotonic - monotonic[0]).astype(np.float64)
    times = np.interp(at, ticks, running.time_s)
    reference = np.column_stack([np.interp(at, ticks, running.pose_setpoint[:, i]) for i in range(6)])
    response = samples.pose[inside]
    _finite(running, "a tracker pose", response)
    return _metrics(times, reference, response, steady_state_fraction, max_lag_s), len(response), None


def run_metrics(
    log: RunLog,
    truth: TruthRecording | None = None,
    steady_state_fraction: float = 0.25,
    max_lag_s: float = 1.5,
) -> RunMetrics:
    """The metrics of the running phase of ``log`` (see the module docs).

    Parameters
    ----------
    log : RunLog
        :func:`parapose.run.log.read_run_log`'s result.
    truth : TruthRecording, optional
        The robot emulator's true pose (``parapose emulate tracker --record-truth``).
    steady_state_fraction : float
        The last fraction of the running phase the ``steady_state`` metric averages over.
    max_lag_s : float
        Largest lag searched, s.

    Raises
    ------
    RunLogError
        ``no_running_ticks``; ``non_finite`` (a null setpoint or estimate in the running phase);
        ``no_clock`` (a truth recording, but the log cannot be put on its clock).
    InvalidInputError
        The truth recording does not cover the run (by more than 2 ms), bad options.
    """
    running = log.running()
    if len(running) < 2:
        raise RunLogError(
            f"{log.path}: {len(running)} logged tick(s) in the running phase; the metrics need at least 2",
            code="no_running_ticks",
        )
    _finite(running, "the pose setpoint", running.pose_setpoint)
    _finite(running, "the pose estimate", running.pose_estimate)
    options = (steady_state_fraction, max_lag_s)
    measured = _metrics(running.time_s, running.pose_setpoint, running.pose_estimate, *options)
    notes = []
    true: Metrics | None = None
    if truth is None:
        notes.append("metrics: no truth recording given")
    else:
        true_pose = truth.at(running.require_monotonic())
        true = _metrics(running.time_s, running.pose_setpoint, true_pose, *options)
    tracker, samples, note = _tracker_metrics(running, *options)
    if note is not None:
        notes.append(f"metrics_tracker: {note}")
    return RunMetrics(
        metrics=true,
        metrics_measured=measured,
        metrics_tracker=tracker,
        ticks=len(running),
        tracker_samples=samples,
        duration_s=float(running.time_s[-1] - running.time_s[0]),
        stop=None if log.stop is None else str(log.stop.get("name")),
        notes=tuple(notes),
    )
