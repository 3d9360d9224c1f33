"""The ranges of the values in files that size a buffer or a loop: rates, latencies, durations,
steps, counts, iteration limits, population sizes.

One table for every reader (robot, scenario, run and experiment files, the tuner), so a value such
as ``rate_hz = 1e12`` or ``duration_s = 1e9`` is refused when the file is read, naming its key,
instead of reaching an allocation. Ranges are in SI units; a reader states them in the file's unit.
The Rust core has the same ranges for values built in code (``crates/parapose-core/src/ranges.rs``).
The documented ranges of each file are in ``docs/*-file.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import InvalidInputError

__all__ = [
    "CALIBRATION_CANDIDATES",
    "CALIBRATION_POSES",
    "EXPERIMENT_RATE_HZ",
    "EXPERIMENT_SAMPLES",
    "FK_ITERATIONS",
    "LATENCY_S",
    "LOG_DECIMATION",
    "LOOP_RATE_HZ",
    "MAX_BATCH_VARIANTS",
    "MAX_RESPONSE_STEPS",
    "MAX_RUN_SAMPLES",
    "MAX_SIMULATION_SAMPLES",
    "MISSED_REPLIES",
    "MOVE_ANGULAR_ACCELERATION",
    "MOVE_ANGULAR_JERK",
    "MOVE_ANGULAR_SPEED",
    "MOVE_DURATION_S",
    "MOVE_LINEAR_ACCELERATION",
    "MOVE_LINEAR_JERK",
    "MOVE_LINEAR_SPEED",
    "RESPONSE_SUBSTEPS",
    "RUN_DURATION_S",
    "SIMULATION_STEP_S",
    "STOP_PHASE_S",
    "TRACKER_RATE_HZ",
    "TRACKER_TIMEOUT_S",
    "TRAJECTORY_RATE_HZ",
    "TUNING_GENERATIONS",
    "TUNING_POPULATION",
    "WORKSPACE_AXIS_POINTS",
    "WORKSPACE_SLICES",
    "Range",
    "require",
    "require_samples",
    "too_many_samples",
]


@dataclass(frozen=True)
class Range:
    """A range ``[minimum, maximum]`` of a value, SI (``minimum`` excluded when ``open_minimum``).

    Attributes
    ----------
    minimum, maximum : float
        The bounds, SI.
    open_minimum : bool
        Whether ``minimum`` itself is refused (a duration ``> 0``).
    """

    minimum: float
    maximum: float
    open_minimum: bool = False

    def contains(self, value: float) -> bool:
        """Whether ``value`` (SI) is finite and in the range."""
        if not math.isfinite(value) or value > self.maximum:
            return False
        return value > self.minimum if self.open_minimum else value >= self.minimum

    def describe(self, per_si: float = 1.0, unit: str = "") -> str:
        """The range in a file's unit (``per_si`` of them make one SI unit), e.g. ``"in [1, 20000] Hz"``
        or ``"> 0 and <= 86400 s"``."""
        low, high = self.minimum * per_si, self.maximum * per_si
        with_unit = f" {unit}" if unit else ""
        if self.open_minimum:
            return f"> {low:g} and <= {high:g}{with_unit}"
        return f"in [{low:g}, {high:g}]{with_unit}"


LOOP_RATE_HZ = Range(1.0, 20_000.0)
"""A real-time loop's rate, Hz (``[loop] rate_hz``)."""
SIMULATION_STEP_S = Range(1.0 / 20_000.0, 1.0)
"""The simulation step, s: the same rates as a loop (``[simulation] step_ms``)."""
TRACKER_RATE_HZ = Range(1.0, 10_000.0)
"""A pose tracker's rate, Hz (the thesis's C-Track: 29 Hz)."""
LATENCY_S = Range(0.0, 10.0)
"""A tracker's capture-to-arrival latency, s."""
RUN_DURATION_S = Range(0.0, 24 * 3600.0, open_minimum=True)
"""A trajectory's duration, s (a run or a simulation): at most 24 h."""
STOP_PHASE_S = Range(0.0, 10.0)
"""The hold and the ramp of a controlled stop, s."""
TRACKER_TIMEOUT_S = Range(0.0, 60.0, open_minimum=True)
"""How long a run may go without a tracker sample before degrading or stopping, s."""
MOVE_DURATION_S = Range(0.0, 7600.0)
"""A jerk-limited move's duration, s: ruckig (0.19) plans none longer (its ErrorTrajectoryDuration;
measured: 7599.9993 s plans, 7599.9994 s does not)."""
MOVE_LINEAR_SPEED = Range(1e-4, 10.0)
"""The move to the start: linear speed limit, m/s (0.1 mm/s to 10 m/s: its duration is the distance
over it, so a tiny limit would mean a move of days)."""
MOVE_ANGULAR_SPEED = Range(math.radians(0.01), math.radians(3600.0))
"""The move to the start: angular speed limit, rad/s (0.01 to 3600 deg/s)."""
MOVE_LINEAR_ACCELERATION = Range(1e-4, 1000.0)
"""The move to the start: linear acceleration limit, m/s² (0.1 mm/s² to 1000 m/s²)."""
MOVE_ANGULAR_ACCELERATION = Range(math.radians(0.01), math.radians(1e5))
"""The move to the start: angular acceleration limit, rad/s² (0.01 to 10⁵ deg/s²)."""
MOVE_LINEAR_JERK = Range(1e-4, 1e5)
"""The move to the start: linear jerk limit, m/s³ (0.1 mm/s³ to 10⁵ m/s³)."""
MOVE_ANGULAR_JERK = Range(math.radians(0.01), math.radians(1e7))
"""The move to the start: angular jerk limit, rad/s³ (0.01 to 10⁷ deg/s³)."""
LOG_DECIMATION = Range(1, 1_000_000)
"""Log every n-th tick."""
MISSED_REPLIES = Range(1, 1000)
"""Consecutive ticks without an actuator reply before the stop."""
EXPERIMENT_RATE_HZ = Range(1.0, 100_000.0)
"""The sample rate of a recorded actuator experiment, Hz (1 / its time step)."""
EXPERIMENT_SAMPLES = Range(20, 10_000_000)
"""Samples of a recorded actuator experiment."""
FK_ITERATIONS = Range(1, 1000)
"""Newton iterations of one forward-kinematics solve (it converges in 2-6)."""
TRAJECTORY_RATE_HZ = Range(0.0, 100_000.0, open_minimum=True)
"""The sample rate of a trajectory built in code, Hz (a thesis trajectory, a resampled CSV file, a
jerk-limited move): > 0 and at most 100 kHz, five times the fastest loop."""
RESPONSE_SUBSTEPS = Range(1, 10_000)
"""RK4 steps per sample of an actuator response (the nonlinear motor at 1 kHz needs about 10)."""
CALIBRATION_POSES = Range(1, 10_000)
"""Poses of a calibration plan (the greedy D-optimal choice costs poses x candidates)."""
CALIBRATION_CANDIDATES = Range(1, 100_000)
"""Random candidate poses a calibration plan draws (its Jacobian is candidates x 6 x parameters)."""
WORKSPACE_AXIS_POINTS = Range(2, 2001)
"""Grid points along x or y of a workspace slice."""
WORKSPACE_SLICES = Range(1, 1000)
"""Heights (slices) of one workspace sampling."""
TUNING_POPULATION = Range(2, 10_000)
"""GA population of the tuner and of the actuator identifications."""
TUNING_GENERATIONS = Range(1, 100_000)
"""GA generations of the tuner and of the actuator identifications."""

MAX_RUN_SAMPLES = 100_000_000
"""Most setpoints of a real-time run: rate x duration (27.8 h at 1 kHz, 4.8 GB of setpoints)."""
MAX_SIMULATION_SAMPLES = 10_000_000
"""Most samples of a simulation (2.8 h at 1 kHz): it records about 350 bytes per sample."""
MAX_BATCH_VARIANTS = 100_000
"""Most variants of one batch of simulations (the tuner's largest population is 10⁴; the core's
``MAX_BATCH_VARIANTS``)."""
MAX_RESPONSE_STEPS = 1_000_000_000
"""Most RK4 steps (samples x substeps) of one actuator response: a few seconds to a minute of
compute, where 10¹² would run for days (the core's ``MAX_RESPONSE_STEPS``)."""


def too_many_samples(duration_s: float, rate_hz: float, maximum: int) -> str | None:
    """Say why ``duration_s`` at ``rate_hz`` is too many samples (more than ``maximum``), or None.

    The message names both values and what to lower them to.
    """
    count = round(duration_s * rate_hz) + 1
    if count <= maximum:
        return None
    return (
        f"{duration_s:g} s at {rate_hz:g} Hz is {count:.4g} samples, more than the {maximum:.0e} allowed; "
        f"shorten the duration to at most {(maximum - 1) / rate_hz:g} s or lower the rate"
    )


def require(value: float, within: Range, argument: str, unit: str = "", per_si: float = 1.0) -> float:
    """``value`` as a float when ``within`` contains it (SI), else an ``out_of_range`` error.

    Parameters
    ----------
    value : float
        The argument's value, SI.
    within : Range
        Its range.
    argument : str
        The argument's name, as the caller wrote it (``"rate_hz"``, ``"substeps"``).
    unit, per_si : str, float
        How the message states the range (see :meth:`Range.describe`).

    Raises
    ------
    InvalidInputError
        ``code == "out_of_range"``, naming ``argument`` and the range.
    """
    number = float(value)
    if not within.contains(number):
        with_unit = f" {unit}" if unit else ""
        raise InvalidInputError(
            f"{argument}: {number * per_si:.10g}{with_unit} is out of range; give a value "
            f"{within.describe(per_si, unit)}",
            code="out_of_range",
        )
    return number


def require_samples(argument: str, duration_s: float, rate_hz: float, maximum: int) -> int:
    """The sample count ``round(duration_s * rate_hz) + 1`` when at most ``maximum``, else a
    ``too_many_samples`` error naming ``argument`` (checked before anything is allocated).

    Raises
    ------
    InvalidInputError
        ``code == "too_many_samples"``.
    """
    problem = too_many_samples(duration_s, rate_hz, maximum)
    if problem is not None:
        raise InvalidInputError(f"{argument}: {problem}", code="too_many_samples")
    return round(duration_s * rate_hz) + 1
