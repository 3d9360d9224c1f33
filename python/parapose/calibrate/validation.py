"""Pose errors of a model on measurements: the thesis's table 5.5, before and after calibration.

For each measurement the model predicts the platform pose from the actuator angles (FK of its
geometry) and the reference pose (measured, or true when known) is taken into the base frame with
the model's own frames (``tracker⁻¹ ∘ reference ∘ target⁻¹``); the error is their difference per
axis, in the base frame: x, y, z (m) and alpha, beta, gamma (rad). The table gives max |e| and RMS
per axis beside the thesis's hand calibration (table 5.5: 0.6 / 0.6 / 0.4 mm max in x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .frames import compose, invert, pose_error
from .model import predict_platform
from .parameters import AnyRobot

__all__ = ["AXES", "ROWS_HEADER", "THESIS_TABLE_5_5_MM", "PoseErrors", "Validation", "pose_errors"]

AXES = ("x", "y", "z", "alpha", "beta", "gamma")
THESIS_TABLE_5_5_MM = (0.6, 0.6, 0.4)
"""Max error in x, y, z (mm) of the thesis's hand-calibrated inverse kinematics (table 5.5)."""


@dataclass(frozen=True)
class PoseErrors:
    """Per-measurement pose errors of one model.

    Attributes
    ----------
    label : str
        Which model (``"before"``: nominal geometry; ``"after"``: calibrated).
    errors : ndarray, shape (N, 6)
        Predicted minus reference, base frame, m and rad; NaN rows where FK failed.
    """

    label: str
    errors: NDArray[np.float64]

    @property
    def failed(self) -> int:
        """Measurements whose angles the model's FK could not solve."""
        return int((~np.isfinite(self.errors).all(axis=1)).sum())

    @property
    def max_abs(self) -> NDArray[np.float64]:
        """Max |error| per axis (6,), m and rad, over the solved measurements."""
        good = self.errors[np.isfinite(self.errors).all(axis=1)]
        return np.abs(good).max(axis=0) if good.size else np.full(6, np.nan)

    @property
    def rms(self) -> NDArray[np.float64]:
        """RMS error per axis (6,), m and rad, over the solved measurements."""
        good = self.errors[np.isfinite(self.errors).all(axis=1)]
        return np.sqrt((good**2).mean(axis=0)) if good.size else np.full(6, np.nan)

    def summary(self) -> dict[str, object]:
        """JSON-ready: max and RMS per axis in mm (x, y, z) and deg (angles)."""
        scale = np.array([1e3, 1e3, 1e3, *(3 * [180.0 / np.pi])])
        return {
            "max_mm": (self.max_abs[:3] * 1e3).tolist(),
            "rms_mm": (self.rms[:3] * 1e3).tolist(),
            "max_deg": (self.max_abs * scale)[3:].tolist(),
            "rms_deg": (self.rms * scale)[3:].tolist(),
            "failed_fk": self.failed,
        }


ROWS_HEADER = ("axis", "before max", "before RMS", "after max", "after RMS", "thesis max (table 5.5)")
"""The header of :meth:`Validation.rows`."""


@dataclass(frozen=True)
class Validation:
    """Pose errors of the nominal and the calibrated model on one set of measurements.

    Attributes
    ----------
    before, after : PoseErrors
        Nominal model (with frames registered on the calibration data) and calibrated model.
    reference : str
        ``"true"`` (noise-free poses known: synthetic or emulated data) or ``"measured"``.
    samples : int
        Number of measurements.
    noise_rms : ndarray, shape (6,), or None
        The tracker noise floor, RMS per axis (m, rad), estimated from the calibration fit's residuals:
        against measured poses the "after" RMS cannot fall below it.
    """

    before: PoseErrors
    after: PoseErrors
    reference: str
    samples: int
    noise_rms: NDArray[np.float64] | None = None

    def summary(self) -> dict[str, object]:
        """JSON-ready: before, after and the thesis's table 5.5 (max, mm)."""
        return {
            "reference": self.reference,
            "samples": self.samples,
            "before": self.before.summary(),
            "after": self.after.summary(),
            "thesis_table_5_5_max_mm": list(THESIS_TABLE_5_5_MM),
            "noise_floor_rms": None
            if self.noise_rms is None
            else {
                "rms_mm": (self.noise_rms[:3] * 1e3).tolist(),
                "rms_deg": np.degrees(self.noise_rms[3:]).tolist(),
            },
        }

    def rows(self) -> list[list[object]]:
        """Table rows: axis, before max, before RMS, after max, after RMS, thesis max (mm or deg)."""
        rows: list[list[object]] = []
        for index, axis in enumerate(AXES):
            factor = 1e3 if index < 3 else 180.0 / np.pi
            unit = "mm" if index < 3 else "deg"
            values = [
                self.before.max_abs[index],
                self.before.rms[index],
                self.after.max_abs[index],
                self.after.rms[index],
            ]
            thesis = THESIS_TABLE_5_5_MM[index] if index < 3 else None
            rows.append([f"{axis} ({unit})", *(round(float(v * factor), 4) for v in values), thesis])
        return rows


def pose_errors(
    robot: AnyRobot,
    tracker: ArrayLike,
    target: ArrayLike,
    angles: ArrayLike,
    reference: ArrayLike,
    label: str,
) -> PoseErrors:
    """The errors (N, 6) of ``robot`` with frames ``tracker``, ``target`` against reference tracker poses.

    Parameters
    ----------
    robot : Robot or StewartRobot
        The model whose FK predicts the platform pose.
    tracker, target : array_like, shape (6,)
        The model's frames: base frame in the tracker frame; target in the platform frame (m, rad).
    angles : array_like, shape (N, 6)
        Actuator angles, rad.
    reference : array_like, shape (N, 6)
        Tracker poses to compare with (measured or true), tracker frame, m and rad.
    label : str
        Name of the model in tables.
    """
    predicted = predict_platform(robot, angles)
    observed = compose(invert(tracker), compose(np.asarray(reference, dtype=np.float64), invert(target)))
    return PoseErrors(label, pose_error(predicted, observed))
