"""Pose trajectories: time-stamped platform poses, starting with the thesis's analytic ones."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import _core
from .errors import InvalidInputError

__all__ = ["Trajectory", "thesis_names", "thesis_trajectory"]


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

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.times[-1] - self.times[0])


def thesis_names() -> list[str]:
    """Names of the thesis trajectories (DESIGN.md §6)."""
    return list(_core.thesis_trajectory_names())


def thesis_trajectory(name: str, duration: float | None = None, rate_hz: float = 1000.0) -> Trajectory:
    """Sample a thesis trajectory.

    Parameters
    ----------
    name : str
        ``thesis-fk``, ``thesis-linear``, ``thesis-nonlinear`` or ``thesis-experiment``.
    duration : float, optional
        Length, s; default the thesis's (10 s, 20 s for the experiment).
    rate_hz : float
        Sample rate, Hz.

    Raises
    ------
    InvalidInputError
        Unknown name, or a non-positive duration or rate.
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
    times = np.arange(round(length * rate_hz) + 1, dtype=np.float64) / rate_hz
    return Trajectory(name, times, _core.thesis_trajectory(name, times))
