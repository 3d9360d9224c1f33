"""Calibration measurements: pairs of (actuator angles, measured tracker pose), SI, in memory.

:class:`Measurements` is the one form every source of :mod:`parapose.calibrate.data` produces (a CSV
file, a run's MCAP log through :mod:`parapose.calibrate.logdata`) and what synthesis, the emulators
and the solver take.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._arrays import as_rows
from ..errors import CalibrationError, InvalidInputError

__all__ = ["Measurements"]


@dataclass(frozen=True)
class Measurements:
    """N calibration measurements, SI.

    Attributes
    ----------
    angles : ndarray, shape (N, 6)
        Measured joint values: actuator angles, rad, or (``joint_unit == "m"``) strut readings, m.
    poses : ndarray, shape (N, 6)
        Measured tracker poses of the target in the tracker frame, m and rad.
    times_s : ndarray, shape (N,), or None
        Sample times, s.
    true_poses : ndarray, shape (N, 6), or None
        Noise-free poses (synthetic or emulated data only), m and rad.
    source : str
        Where the data came from.
    joint_unit : str
        ``"rad"`` (a 6-RSS robot's cranks) or ``"m"`` (a 6-UPS robot's struts).
    """

    angles: NDArray[np.float64]
    poses: NDArray[np.float64]
    times_s: NDArray[np.float64] | None = None
    true_poses: NDArray[np.float64] | None = None
    source: str = "<arrays>"
    joint_unit: str = "rad"

    @classmethod
    def from_arrays(
        cls,
        angles: ArrayLike,
        poses: ArrayLike,
        times_s: ArrayLike | None = None,
        true_poses: ArrayLike | None = None,
        source: str = "<arrays>",
        joint_unit: str = "rad",
    ) -> Measurements:
        """Check shapes and finiteness and build the measurements.

        Raises
        ------
        InvalidInputError
            Not (N, 6), or NaN/inf.
        CalibrationError
            ``mismatched_rows``: angles, poses, times or true poses with different row counts.
        """
        angle_rows, _ = as_rows(angles, 6, "angles")
        pose_rows, _ = as_rows(poses, 6, "poses")
        counts = {"angles": angle_rows.shape[0], "poses": pose_rows.shape[0]}
        times = None if times_s is None else np.asarray(times_s, dtype=np.float64).reshape(-1)
        truth = None if true_poses is None else as_rows(true_poses, 6, "true_poses")[0]
        if times is not None:
            counts["times"] = times.shape[0]
        if truth is not None:
            counts["true poses"] = truth.shape[0]
        if len(set(counts.values())) > 1:
            listed = ", ".join(f"{count} {name}" for name, count in counts.items())
            raise CalibrationError(
                f"{source}: the measurements do not pair up ({listed}); every row needs its six "
                "angles and its measured pose",
                code="mismatched_rows",
            )
        for name, array in (("angles", angle_rows), ("poses", pose_rows), ("times", times), ("true", truth)):
            if array is not None and not np.isfinite(array).all():
                raise InvalidInputError(f"{source}: {name} contain NaN or infinite values")
        return cls(angle_rows.copy(), pose_rows.copy(), times, truth, source, joint_unit)

    @property
    def samples(self) -> int:
        """Number of measurements N."""
        return int(self.angles.shape[0])
