"""How a calibration plan is driven (on the twin or through the runtime on the emulators): the
drive's settings (dwell, averaging, move limits), the tour (a jerk-limited move from home to each pose,
a dwell, back) and the outcome of the emulated calibration."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..sim.result import SimulationResult
from ..sim.trajectory import Trajectory, jerk_limited_move
from .data import Measurements
from .plan import CalibrationPlan
from .solve import CalibrationResult
from .validation import Validation

if TYPE_CHECKING:
    from ..run.metrics import RunMetrics


__all__ = ["EMULATOR_DRIVE", "TWIN_DRIVE", "DriveSettings", "EmulatedCalibration", "plan_tour"]


@dataclass(frozen=True)
class DriveSettings:
    """How the plan is driven (SI).

    Attributes
    ----------
    dwell_s : float
        Rest at each pose before the next move, s.
    average_s : float
        The end of the dwell over which angles and tracker pose are averaged, s (< ``dwell_s``).
    max_velocity, max_acceleration, max_jerk : tuple of 2 float
        Limits of the moves: (position in m/s…, angles in rad/s…).
    controller : str
        The controller that holds the poses (any preset; the pairs are valid wherever it puts the
        platform, since the angles are measured, not commanded).
    """

    dwell_s: float = 0.8
    average_s: float = 0.4
    max_velocity: tuple[float, float] = (0.02, 0.2)
    max_acceleration: tuple[float, float] = (0.1, 1.0)
    max_jerk: tuple[float, float] = (1.0, 10.0)
    controller: str = "open-loop"

    def limits(self, index: int) -> NDArray[np.float64]:
        """Per-axis limit array (6,) of the pair ``index`` (0 velocity, 1 acceleration, 2 jerk)."""
        position, angle = (self.max_velocity, self.max_acceleration, self.max_jerk)[index]
        return np.array([position] * 3 + [angle] * 3)


TWIN_DRIVE = DriveSettings()
"""The drive on the twin: the defaults."""

EMULATOR_DRIVE = DriveSettings(
    dwell_s=2.0,
    average_s=1.0,
    max_velocity=(0.03, 0.2),
    max_acceleration=(0.3, 2.0),
    max_jerk=(3.0, 20.0),
    controller="open-loop",
)
"""The drive on the emulators. A sample counts only when the joints held still over the 0.4 s
around it (:mod:`parapose.calibrate.logdata`), and the actuators' PD servo with the motors' friction
takes about 0.7 s to bring a joint to rest after a move (it creeps at ~0.01 rad/s before): a 2 s
dwell leaves about 1.1 s of still samples (some 30 at 29 Hz; 0.8 s left almost none). The moves are
faster than the twin's default (the runtime refuses a tour whose joints would exceed 120 deg/s, so
the angular speed stays at 0.2 rad/s). ``average_s`` is not used there (every still sample of the
dwell is averaged) nor ``controller`` (the runtime's is
:class:`~parapose.calibrate.emulators.RuntimeSettings`'s)."""


def plan_tour(
    home: NDArray[np.float64], poses: NDArray[np.float64], rate_hz: float, drive: DriveSettings
) -> tuple[Trajectory, list[float]]:
    """The trajectory from ``home`` to each pose and back (the straight line between two plan poses
    can leave the workspace; the one from home to a feasible pose stays near it), with a dwell at
    each pose, and the time at which each dwell ends."""
    dt = 1.0 / rate_hz
    times: list[NDArray[np.float64]] = [np.zeros(1)]
    samples: list[NDArray[np.float64]] = [home[None, :]]
    dwell_ends: list[float] = []
    t0 = 0.0
    dwell = max(1, round(drive.dwell_s * rate_hz))
    limits = drive.limits(0), drive.limits(1), drive.limits(2)

    def move(start: NDArray[np.float64], goal: NDArray[np.float64]) -> None:
        nonlocal t0
        path = jerk_limited_move(start, goal, *limits, rate_hz)
        times.append(t0 + path.times[1:])
        samples.append(path.poses[1:])
        t0 += float(path.times[-1])

    for goal in poses:
        move(home, goal)
        times.append(t0 + dt * np.arange(1, dwell + 1, dtype=np.float64))
        samples.append(np.repeat(goal[None, :], dwell, axis=0))
        t0 += dwell * dt
        dwell_ends.append(t0)
        move(goal, home)
    return Trajectory("calibration-plan", np.concatenate(times), np.concatenate(samples)), dwell_ends


@dataclass(frozen=True)
class EmulatedCalibration:
    """The outcome of :func:`emulate_calibration`.

    Attributes
    ----------
    plan : CalibrationPlan
        The calibration poses.
    validation_poses : ndarray, shape (M, 6)
        The held-out poses (feasible random poses of the same box: they are not fitted, so they need
        no conditioning), m and rad.
    data, held_out : Measurements
        What driving them recorded.
    result : CalibrationResult
        The fit (``result.robot`` is the calibrated robot).
    validation : Validation
        Before/after pose errors on the held-out poses against the twin's true pose.
    experiment : dict
        ``{"ruler": result, "calibrated": result}``: the scenario's trajectory with each model, per
        controller (``{controller: {...}}``); a :class:`~parapose.sim.result.SimulationResult` on the
        twin, a :class:`~parapose.run.metrics.RunMetrics` (against the true pose) on the emulators. Both
        have ``metrics[axis]["steady_state"]``.
    """

    plan: CalibrationPlan
    validation_poses: NDArray[np.float64]
    data: Measurements
    held_out: Measurements
    result: CalibrationResult
    validation: Validation
    experiment: dict[str, dict[str, SimulationResult | RunMetrics]]
