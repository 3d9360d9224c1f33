"""Calibration data from the runtime's MCAP log: one measurement per accepted tracker sample taken
while the robot holds still (the ``.mcap`` source of :func:`parapose.calibrate.read_measurements`).

Pairing: a tracker sample was captured ``tracker_latency_s`` (the log's metadata) before it arrived,
so its angles are the measured actuator angles (``/actuators/state``) linearly interpolated at
``arrival_ns − tracker_latency_s`` on the ticks' ``CLOCK_MONOTONIC`` instants
(:attr:`parapose.run.log.RunLog.monotonic_ns`).

Stillness rule: a calibration plan holds each pose (``parapose.calibrate.emulate`` dwells 0.8 s and
averages 0.4 s of it, what a calibration routine on the real robot records). A sample counts when,
over the :data:`STILL_WINDOW_S` = 0.4 s centred on its capture instant, the least-squares slope of
every joint's angle is below :data:`MAX_JOINT_SPEED_RAD_S` — the slope of a line fitted to the
window's ticks, so the potentiometer noise (σ ≈ 1 mrad gives a slope σ of ≈ 0.4 mrad/s over 0.4 s at
1 kHz) does not reject a still robot, while a move does. The window is centred so that a move that
starts or ends near the capture instant fills half of it (a fitted line is blind to a short move at
the edge of its window: a window that ends at the capture would take a sample 10 ms into a move as
still). Samples during moves, within half a window of the first or last tick, or in the stopping
phase do not count; so a small error of the latency cannot bias the pairs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import CalibrationError
from ..run.log import RunLog
from .measurements import Measurements

__all__ = ["MAX_JOINT_SPEED_RAD_S", "STILL_WINDOW_S", "measurements_from_log", "still_samples"]

STILL_WINDOW_S = 0.4
"""How long around its capture instant (centred) a sample's joints must hold still, s (the
averaging window of :class:`parapose.calibrate.drive.DriveSettings`)."""
MAX_JOINT_SPEED_RAD_S = 0.005
"""Largest fitted joint speed over the window for a still robot, rad/s (0.29 deg/s)."""
_MIN_WINDOW_TICKS = 3


def _slopes(times_s: NDArray[np.float64], angles: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least-squares slope of each column of ``angles`` (n, 6) over ``times_s`` (n,), rad/s."""
    t = times_s - times_s.mean()
    return np.asarray((t @ (angles - angles.mean(axis=0))) / (t @ t))


def still_samples(
    monotonic_ns: NDArray[np.int64],
    angles: NDArray[np.float64],
    capture_ns: NDArray[np.int64],
    window_s: float = STILL_WINDOW_S,
    max_speed_rad_s: float = MAX_JOINT_SPEED_RAD_S,
) -> NDArray[np.bool_]:
    """For each capture instant (M,), whether the joints (``angles`` (N, 6) at the ticks'
    ``monotonic_ns`` (N,)) held still over the ``window_s`` centred on it (see the module docs)."""
    half_ns = round(window_s * 0.5e9)
    starts = np.searchsorted(monotonic_ns, capture_ns - half_ns, side="left")
    ends = np.searchsorted(monotonic_ns, capture_ns + half_ns, side="right")
    still = np.zeros(capture_ns.shape[0], dtype=bool)
    for k, (start, end) in enumerate(zip(starts, ends, strict=True)):
        full = capture_ns[k] - half_ns >= monotonic_ns[0] and capture_ns[k] + half_ns <= monotonic_ns[-1]
        if not full or end - start < _MIN_WINDOW_TICKS:
            continue
        times_s = (monotonic_ns[start:end] - monotonic_ns[start]) * 1e-9
        window = angles[start:end]
        still[k] = bool(np.isfinite(window).all()) and bool(
            np.all(np.abs(_slopes(times_s, window)) < max_speed_rad_s)
        )
    return still


def measurements_from_log(
    log: RunLog,
    window_s: float = STILL_WINDOW_S,
    max_speed_rad_s: float = MAX_JOINT_SPEED_RAD_S,
) -> Measurements:
    """The calibration measurements of a run's log (see the module docs); times are the samples'
    capture instants on the run's trajectory time, s.

    Raises
    ------
    CalibrationError
        ``no_poses`` (no accepted tracker sample), ``no_angles`` (no logged actuator angles),
        ``mismatched_timestamps`` (no sample captured inside the logged ticks, or no
        ``tracker_latency_s`` in the metadata), ``no_still_samples`` (every sample was taken while
        the robot moved).
    """
    where = log.path
    samples = log.tracker.select(log.tracker.accepted)
    if len(samples) == 0:
        found = (
            f"{len(log.tracker)} tracker sample(s), none accepted" if len(log.tracker) else "no /tracker/pose"
        )
        raise CalibrationError(
            f"{where}: data without poses ({found}); record the calibration run with a tracker",
            code="no_poses",
        )
    running = log.running()
    finite = np.asarray(np.isfinite(running.joint_angles_rad).all(axis=1), dtype=bool)
    if not finite.any():
        raise CalibrationError(
            f"{where}: data without angles (no finite /actuators/state joint angles in the running phase)",
            code="no_angles",
        )
    ticks = running.select(finite)
    latency = log.metadata.get("tracker_latency_s")
    if latency is None:
        raise CalibrationError(
            f"{where}: the log's metadata has no tracker_latency_s, so a sample's capture instant (and its "
            "angles) is unknown; record with a runtime that writes it",
            code="mismatched_timestamps",
        )
    monotonic = ticks.require_monotonic()
    capture_ns = samples.arrival_ns - round(float(latency) * 1e9)
    inside = (capture_ns >= monotonic[0]) & (capture_ns <= monotonic[-1])
    if not inside.any():
        raise CalibrationError(
            f"{where}: none of the {len(samples)} tracker samples was captured while the ticks ran "
            f"(captures {int(capture_ns.min())}..{int(capture_ns.max())} ns, ticks {int(monotonic[0])}.."
            f"{int(monotonic[-1])} ns on CLOCK_MONOTONIC): mismatched timestamps",
            code="mismatched_timestamps",
        )
    still = inside & still_samples(monotonic, ticks.joint_angles_rad, capture_ns, window_s, max_speed_rad_s)
    if not still.any():
        raise CalibrationError(
            f"{where}: all {int(inside.sum())} tracker samples inside the run were taken while the joints "
            f"moved faster than {max_speed_rad_s} rad/s over the {window_s} s around them; a calibration "
            "run must hold each pose (parapose calibrate plan, with a dwell)",
            code="no_still_samples",
        )
    at = (capture_ns[still] - monotonic[0]).astype(np.float64)
    x = (monotonic - monotonic[0]).astype(np.float64)
    angles = np.column_stack([np.interp(at, x, ticks.joint_angles_rad[:, j]) for j in range(6)])
    times_s = np.interp(at, x, ticks.time_s)
    return Measurements.from_arrays(angles, samples.pose[still], times_s, source=f"{where} (MCAP log)")
