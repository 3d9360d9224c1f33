"""Pose trajectories: time-stamped platform poses (SI: s, m, rad).

Every helper returns a :class:`Trajectory`:

- :func:`thesis_trajectory` — the thesis's analytic trajectories (docs/design.md §6);
- :func:`load_trajectory_csv` — a pose CSV file with a ``t_s`` column (format:
  :mod:`parapose.files.posecsv`; units in the header), optionally resampled to a fixed rate;
- :func:`jerk_limited_move` — a time-optimal point-to-point move from rest to rest under per-axis
  velocity, acceleration and jerk limits, all six axes finishing together (computed by
  `ruckig <https://github.com/pantor/ruckig>`_, the maintained Online Trajectory Generation
  library).

Check a trajectory against a robot before it is used: ``trajectory.check(robot)`` (the robot's
:meth:`~parapose.Robot.check_trajectory` report).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._arrays import as_vector
from ..errors import InvalidInputError
from ..files.posecsv import read_pose_csv, write_pose_csv
from ..files.tables import Table
from ..files.units import DEG, MM, MRAD, S
from ..ranges import (
    MAX_RUN_SAMPLES,
    MAX_SIMULATION_SAMPLES,
    MOVE_DURATION_S,
    RUN_DURATION_S,
    TRAJECTORY_RATE_HZ,
    require,
    require_samples,
    too_many_samples,
)

if TYPE_CHECKING:
    from ..robot.feasibility import TrajectoryReport
    from ..robot.robot import Robot

__all__ = [
    "Sine",
    "Trajectory",
    "jerk_limited_move",
    "load_trajectory_csv",
    "read_sine",
    "thesis_names",
    "thesis_trajectory",
]

_GRID_TOLERANCE = 1e-9
"""Relative to one sample period: a time this close to a grid point is on it (resampling)."""


@dataclass(frozen=True)
class Trajectory:
    """Platform poses at sample times.

    Attributes
    ----------
    name : str
        Where it came from.
    times : ndarray, shape (N,)
        Sample times, s, strictly increasing.
    poses : ndarray, shape (N, 6)
        Poses, m and rad.
    """

    name: str
    times: NDArray[np.float64]
    poses: NDArray[np.float64]

    def __post_init__(self) -> None:
        times = np.ascontiguousarray(self.times, dtype=np.float64)
        poses = np.ascontiguousarray(self.poses, dtype=np.float64)
        if times.ndim != 1 or times.size == 0 or poses.shape != (times.size, 6):
            raise InvalidInputError(
                f"Trajectory {self.name!r}: expected times (N,) and poses (N, 6) with N >= 1, got "
                f"{times.shape} and {poses.shape}",
                code="wrong_shape",
            )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "poses", poses)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.times[-1] - self.times[0])

    def __len__(self) -> int:
        return int(self.times.size)

    def start_rates(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Velocity and acceleration at the first sample, each (6,): m/s, rad/s and m/s², rad/s².

        The parabola through the first three samples (for equal steps ``h``: velocity
        ``(-3 p0 + 4 p1 - p2) / (2 h)``, acceleration ``(p0 - 2 p1 + p2) / h²``); the first two
        samples' slope and zero acceleration for a trajectory of two; zeros for one. What a move to
        the start should arrive with, so that the trajectory continues it without a velocity jump.
        Raises :class:`~parapose.InvalidInputError` when the first sample times do not increase.
        """
        p, t = self.poses, self.times
        if len(self) < 2:
            return np.zeros(6), np.zeros(6)
        steps = np.diff(t[:3])
        if not (np.isfinite(steps).all() and (steps > 0).all()):
            raise InvalidInputError(
                f"Trajectory {self.name!r}: the first sample times {t[:3].tolist()} do not increase; "
                "sample times must be finite and strictly increasing",
                code="time_not_increasing",
            )
        h1 = float(t[1] - t[0])
        v1 = (p[1] - p[0]) / h1  # the slope at t0 + h1/2
        if len(self) < 3:
            return v1, np.zeros(6)
        h2 = float(t[2] - t[1])
        acceleration = 2.0 * ((p[2] - p[1]) / h2 - v1) / (h1 + h2)
        return v1 - acceleration * h1 / 2.0, acceleration

    def resample(self, rate_hz: float) -> Trajectory:
        """The trajectory on the fixed grid ``t0 + k / rate_hz``, by linear interpolation.

        The grid starts at the first sample time ``t0`` and ends at the last grid point not after
        the last sample time (a grid point within 1e-9 of a period of it counts as on it, so a file
        written at 100 Hz resamples to 100 Hz exactly). Each of the six pose components is
        interpolated linearly between the two neighbouring samples (``numpy.interp``): exact for
        piecewise-linear motion, second-order accurate otherwise; angles are interpolated as
        numbers (no wrapping at ±π, fine for the small angles of these robots).

        Parameters
        ----------
        rate_hz : float
            Sample rate, Hz, > 0 and at most 100 kHz (:data:`~parapose.ranges.TRAJECTORY_RATE_HZ`).

        Raises
        ------
        InvalidInputError
            ``invalid_rate``: a rate that is not finite and > 0; ``out_of_range``: above 100 kHz;
            ``too_many_samples``: a grid of more than :data:`~parapose.ranges.MAX_RUN_SAMPLES`
            samples (refused before it is allocated);
            ``time_not_increasing``: sample times that are not finite and strictly increasing.
        """
        rate = _rate(rate_hz)
        times = self.times
        steps = np.diff(times)
        bad = np.flatnonzero(~np.isfinite(times[1:]) | ~(steps > 0)) + 1
        if not math.isfinite(times[0]) or bad.size:
            index = 0 if not math.isfinite(times[0]) else int(bad[0])
            raise InvalidInputError(
                f"Trajectory {self.name!r}: t[{index}] = {times[index]!r} is not finite or does not "
                "increase; sample times must be finite and strictly increasing",
                code="time_not_increasing",
            )
        require_samples("rate_hz", self.duration, rate, MAX_RUN_SAMPLES)
        count = math.floor(self.duration * rate + _GRID_TOLERANCE) + 1
        grid = times[0] + np.arange(count, dtype=np.float64) / rate
        grid[-1] = min(grid[-1], times[-1])
        poses = np.column_stack([np.interp(grid, times, self.poses[:, axis]) for axis in range(6)])
        return Trajectory(self.name, grid, poses)

    def check(self, robot: Robot, **limits: float) -> TrajectoryReport:
        """Feasibility of this trajectory on ``robot``: :meth:`parapose.Robot.check_trajectory`.

        ``limits`` are its keyword arguments (``min_margin``, ``max_condition``,
        ``max_joint_speed`` rad/s). Returns the :class:`~parapose.TrajectoryReport`; call its
        ``raise_if_infeasible()`` to refuse an infeasible trajectory with an error naming the first
        failing sample and leg.
        """
        return robot.check_trajectory(self.poses, self.times, **limits)

    def to_csv(self, path: str | os.PathLike[str], length_unit: str = "mm", angle_unit: str = "deg") -> Path:
        """Write it as a pose CSV file with a ``t_s`` column (read back by :func:`load_trajectory_csv`)."""
        return write_pose_csv(path, self.poses, self.times, angle_unit=angle_unit, length_unit=length_unit)


def _rate(rate_hz: float) -> float:
    """A trajectory's sample rate, Hz: ``invalid_rate`` unless finite and > 0, ``out_of_range``
    above :data:`~parapose.ranges.TRAJECTORY_RATE_HZ`."""
    rate = float(rate_hz)
    if not (math.isfinite(rate) and rate > 0):
        raise InvalidInputError(f"rate_hz: {rate_hz!r}, must be finite and > 0", code="invalid_rate")
    return require(rate, TRAJECTORY_RATE_HZ, "rate_hz", "Hz")


@dataclass(frozen=True)
class Sine:
    """A pose that moves every axis on one sine: ``pose(t) = centre + amplitude · sin(2π t / period +
    phase)`` (the circle of docs/design.md §3b: x = 50 sin(t/2) mm, y = 50 cos(t/2) mm, ...).

    Attributes
    ----------
    period_s : float
        Period, s (> 0).
    centre, amplitude : tuple of 6 floats
        Pose at the centre and amplitude per axis, m and rad.
    phase_rad : tuple of 6 floats
        Phase per axis, rad (π/2 for a cosine).
    """

    period_s: float
    centre: tuple[float, ...]
    amplitude: tuple[float, ...]
    phase_rad: tuple[float, ...]

    def sample(self, duration_s: float, rate_hz: float) -> Trajectory:
        """``round(duration · rate) + 1`` samples at ``k / rate_hz`` (name ``"sine"``)."""
        times = np.arange(round(duration_s * rate_hz) + 1, dtype=np.float64) / rate_hz
        angle = 2.0 * math.pi / self.period_s * times[:, None] + np.asarray(self.phase_rad)
        return Trajectory("sine", times, np.asarray(self.centre) + np.asarray(self.amplitude) * np.sin(angle))


def read_sine(table: Table, step_s: float) -> tuple[Sine, float]:
    """``[trajectory]`` of a sine (docs/scenario-file.md): ``sine_period_s``, ``centre_mm``,
    ``centre_deg``, ``amplitude_mm``, ``amplitude_mrad``, ``phase_deg`` (6) and ``duration_s``;
    returns the sine and the duration, s (at most 24 h and the simulator's sample count at
    ``step_s``)."""
    zero = (0.0, 0.0, 0.0)
    sine = Sine(
        period_s=table.number("sine_period_s", S, positive=True, fix="give the period, e.g. 12.566 (4π s)"),
        centre=table.numbers("centre_mm", 3, MM, zero) + table.numbers("centre_deg", 3, DEG, zero),
        amplitude=table.numbers("amplitude_mm", 3, MM, zero) + table.numbers("amplitude_mrad", 3, MRAD, zero),
        phase_rad=table.numbers("phase_deg", 6, DEG, zero + zero),
    )
    duration_s = table.number("duration_s", S, within=RUN_DURATION_S, fix="give the length of the run, s")
    problem = too_many_samples(duration_s, 1.0 / step_s, MAX_SIMULATION_SAMPLES)
    if problem is not None:
        raise table.error("duration_s", "too_many_samples", problem)
    return sine, duration_s


def thesis_names() -> list[str]:
    """Names of the thesis trajectories (docs/design.md §6)."""
    return list(_core.thesis_trajectory_names())


def thesis_trajectory(name: str, duration: float | None = None, rate_hz: float = 1000.0) -> Trajectory:
    """Sample a thesis trajectory.

    Parameters
    ----------
    name : str
        ``thesis-fk``, ``thesis-linear``, ``thesis-nonlinear`` or ``thesis-experiment``.
    duration : float, optional
        Length, s, > 0 and at most 24 h (:data:`~parapose.ranges.RUN_DURATION_S`); default the
        thesis's (10 s, 20 s for the experiment).
    rate_hz : float
        Sample rate, Hz, > 0 and at most 100 kHz (:data:`~parapose.ranges.TRAJECTORY_RATE_HZ`).

    Returns
    -------
    Trajectory
        ``round(duration · rate_hz) + 1`` samples at ``k / rate_hz``.

    Raises
    ------
    InvalidInputError
        An unknown name, a duration or rate that is not finite and > 0; ``out_of_range``: a
        duration above 24 h or a rate above 100 kHz;
        ``too_many_samples``: more than :data:`~parapose.ranges.MAX_RUN_SAMPLES` samples (refused
        before anything is allocated).
    """
    if name not in thesis_names():
        raise InvalidInputError(
            f"unknown thesis trajectory {name!r}; choose one of {', '.join(thesis_names())}"
        )
    length = _core.thesis_trajectory_duration(name) if duration is None else float(duration)
    if not (np.isfinite(length) and length > 0 and np.isfinite(rate_hz) and rate_hz > 0):
        raise InvalidInputError(
            f"duration ({length}) and rate_hz ({rate_hz}) must be finite and > 0; give e.g. 10 s at 1000 Hz"
        )
    require(length, RUN_DURATION_S, "duration", "s")
    rate = require(rate_hz, TRAJECTORY_RATE_HZ, "rate_hz", "Hz")
    times = np.arange(require_samples("duration", length, rate, MAX_RUN_SAMPLES), dtype=np.float64) / rate
    return Trajectory(name, times, _core.thesis_trajectory(name, times))


def _header_line(path: str | os.PathLike[str]) -> int:
    """1-based number of the header line (the first line that is neither blank nor a comment)."""
    for number, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), start=1):
        if line.strip() and not line.strip().startswith("#"):
            return number
    return 1


def load_trajectory_csv(
    path: str | os.PathLike[str], rate_hz: float | None = None, name: str | None = None
) -> Trajectory:
    """Read a trajectory from a pose CSV file.

    The file format is that of :mod:`parapose.files.posecsv`: a header naming every column with its unit
    (``t_s``, ``x_mm`` or ``x_m``, …, ``alpha_deg`` or ``alpha_rad``, …), one sample per line; the
    time column ``t_s`` is required here and must strictly increase.

    Parameters
    ----------
    path : path-like
        The CSV file.
    rate_hz : float, optional
        Resample to this fixed rate (Hz) with :meth:`Trajectory.resample`; default: keep the file's
        own sample times.
    name : str, optional
        Name of the trajectory; default the file path.

    Raises
    ------
    InvalidInputError
        Naming the file, the line and what to change (a malformed file, no ``t_s`` column, …).
    """
    times, poses = read_pose_csv(path)
    if times is None:
        raise InvalidInputError(
            f"{os.fspath(path)}, line {_header_line(path)}: no t_s column; a trajectory needs sample "
            "times, add a column t_s (s), e.g. t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg",
            code="missing_time",
        )
    trajectory = Trajectory(os.fspath(path) if name is None else name, times, poses)
    return trajectory if rate_hz is None else trajectory.resample(rate_hz)


_POSE_AXES = ("x", "y", "z", "alpha", "beta", "gamma")


def _limit_vector(values: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        array = np.broadcast_to(np.asarray(values, dtype=np.float64), (6,)).copy()
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"{name}: expected a number or 6 numbers (x, y, z in m/s^n; alpha, beta, gamma in rad/s^n), "
            f"got {values!r}",
            code="wrong_shape",
        ) from None
    bad = np.flatnonzero(~(np.isfinite(array) & (array > 0)))
    if bad.size:
        axis = _POSE_AXES[bad[0]]
        raise InvalidInputError(
            f"{name}[{bad[0]}] ({axis}) is {array[bad[0]]}, must be finite and > 0", code="invalid_limit"
        )
    return array


def _goal_state(
    values: ArrayLike | None, limits: NDArray[np.float64], name: str, limit_name: str
) -> NDArray[np.float64]:
    """A move's goal velocity or acceleration (6,): finite, within ``limits``; None → zeros."""
    if values is None:
        return np.zeros(6)
    state = as_vector(values, 6, name)
    over = np.flatnonzero(np.abs(state) > limits)
    if over.size:
        axis = _POSE_AXES[over[0]]
        raise InvalidInputError(
            f"{name}[{over[0]}] ({axis}) is {state[over[0]]:g}, beyond {limit_name} {limits[over[0]]:g}; "
            f"raise {limit_name} or arrive slower",
            code="invalid_limit",
        )
    return state


_MOVE_LIMITS = "max_velocity, max_acceleration, max_jerk"


def _too_long(duration: str) -> InvalidInputError:
    """``out_of_range``: a move that would last ``duration`` (a phrase), beyond
    :data:`~parapose.ranges.MOVE_DURATION_S`."""
    return InvalidInputError(
        f"{_MOVE_LIMITS}: the move would last {duration}; ruckig plans moves of at most "
        f"{MOVE_DURATION_S.maximum:g} s: raise the limits (its duration grows as distance / speed)",
        code="out_of_range",
    )


def _require_move_samples(duration_s: float, rate_hz: float) -> None:
    """Refuse a move of ``duration_s`` (s) at ``rate_hz`` of more than
    :data:`~parapose.ranges.MAX_RUN_SAMPLES` samples (``too_many_samples``, naming the limits)."""
    problem = too_many_samples(duration_s, rate_hz, MAX_RUN_SAMPLES)
    if problem is not None:
        raise InvalidInputError(
            f"{_MOVE_LIMITS}: the move lasts {duration_s:g} s under these limits; {problem}, or raise "
            "the limits",
            code="too_many_samples",
        )


def jerk_limited_move(
    start_pose: ArrayLike,
    goal_pose: ArrayLike,
    max_velocity: ArrayLike,
    max_acceleration: ArrayLike,
    max_jerk: ArrayLike,
    rate_hz: float = 1000.0,
    *,
    goal_velocity: ArrayLike | None = None,
    goal_acceleration: ArrayLike | None = None,
    name: str = "jerk-limited-move",
) -> Trajectory:
    """A jerk-limited point-to-point move from rest at ``start_pose`` to ``goal_pose``, arriving at
    rest or with ``goal_velocity`` and ``goal_acceleration`` (to hand over to a moving trajectory).

    The move is time-optimal under the per-axis limits with all six pose axes time-synchronised
    (they start and finish together; axes with a shorter own optimum move more slowly), computed by
    ruckig (``Synchronization.Time``) with the duration rounded up to a whole number of sample
    periods (``DurationDiscretization.Discrete``). Each axis is a 7-segment S-curve: velocity,
    acceleration and jerk never exceed their limits, and the move starts with zero velocity and
    acceleration and ends with the goal's (zero by default). The pose axes are treated as
    independent coordinates (the Euler angles α, β, γ are interpolated as numbers).

    Parameters
    ----------
    start_pose, goal_pose : array_like, shape (6,)
        ``(x, y, z, alpha, beta, gamma)``, m and rad.
    max_velocity : float or array_like, shape (6,)
        Limits per axis: m/s for x, y, z and rad/s for the angles (> 0); a number applies to all six.
    max_acceleration : float or array_like, shape (6,)
        m/s², rad/s² (> 0).
    max_jerk : float or array_like, shape (6,)
        m/s³, rad/s³ (> 0).
    rate_hz : float
        Sample rate, Hz, > 0 and at most 100 kHz (:data:`~parapose.ranges.TRAJECTORY_RATE_HZ`).
    goal_velocity, goal_acceleration : array_like, shape (6,), optional
        The state to arrive with, m/s, rad/s and m/s², rad/s² (within the limits; None: zero), e.g.
        :meth:`Trajectory.start_rates` of the trajectory that follows.
    name : str
        Name of the trajectory.

    Returns
    -------
    Trajectory
        Samples at ``k / rate_hz``, ``k = 0 … n`` with ``n / rate_hz`` the duration of the move; the
        first pose is ``start_pose`` and the last exactly ``goal_pose``. A move of zero length has
        one sample.

    Raises
    ------
    InvalidInputError
        A bad pose, limit, goal state or rate (``invalid_rate``; ``out_of_range`` above 100 kHz);
        ``out_of_range`` also for limits so small that the move would last longer than
        :data:`~parapose.ranges.MOVE_DURATION_S` (its duration grows as distance / speed);
        ``too_many_samples``: a move of more than :data:`~parapose.ranges.MAX_RUN_SAMPLES` samples
        (both refused before any sample is allocated); ``ruckig`` not installed.
    """
    start = as_vector(start_pose, 6, "start_pose")
    goal = as_vector(goal_pose, 6, "goal_pose")
    velocity = _limit_vector(max_velocity, "max_velocity")
    acceleration = _limit_vector(max_acceleration, "max_acceleration")
    jerk = _limit_vector(max_jerk, "max_jerk")
    goal_v = _goal_state(goal_velocity, velocity, "goal_velocity", "max_velocity")
    goal_a = _goal_state(goal_acceleration, acceleration, "goal_acceleration", "max_acceleration")
    rate = _rate(rate_hz)
    if np.array_equal(start, goal) and not (goal_v.any() or goal_a.any()):
        return Trajectory(name, np.zeros(1), goal.reshape(1, 6).copy())
    shortest_s = float(np.max(np.abs(goal - start) / velocity))
    if not MOVE_DURATION_S.contains(shortest_s):
        raise _too_long(f"at least {shortest_s:g} s")
    _require_move_samples(shortest_s, rate)
    try:
        import ruckig  # type: ignore[import-not-found]
    except ImportError:  # pragma: no cover - ruckig is a dependency of parapose
        raise InvalidInputError(
            "jerk_limited_move needs the ruckig package: pip install ruckig", code="missing_dependency"
        ) from None
    generator = ruckig.Ruckig(6, 1.0 / rate)
    request = ruckig.InputParameter(6)
    request.current_position = start.tolist()
    request.target_position = goal.tolist()
    request.current_velocity = request.current_acceleration = [0.0] * 6
    request.target_velocity = goal_v.tolist()
    request.target_acceleration = goal_a.tolist()
    request.max_velocity = velocity.tolist()
    request.max_acceleration = acceleration.tolist()
    request.max_jerk = jerk.tolist()
    request.synchronization = ruckig.Synchronization.Time
    request.duration_discretization = ruckig.DurationDiscretization.Discrete
    profile = ruckig.Trajectory(6)
    try:
        result = generator.calculate(request, profile)
    except ValueError:  # its Result enum lacks -101, ErrorTrajectoryDuration: too long a move
        raise _too_long("longer") from None
    except ruckig.RuckigError as error:
        raise InvalidInputError(f"jerk_limited_move: ruckig refused the move ({error})") from None
    if result != ruckig.Result.Working:
        raise InvalidInputError(f"jerk_limited_move: ruckig could not plan the move ({result})")
    _require_move_samples(profile.duration, rate)
    count = round(profile.duration * rate)
    times = np.arange(count + 1, dtype=np.float64) / rate
    poses = np.empty((count + 1, 6))
    for index, time in enumerate(times[:-1]):
        poses[index] = profile.at_time(float(time))[0]
    poses[0] = start
    poses[-1] = goal
    return Trajectory(name, times, poses)
