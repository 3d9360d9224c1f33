"""The tracking metrics' names and units (docs/design.md §7) and their report form, shared by the
simulator's results (:mod:`parapose.sim.result`), the runs' metrics (:mod:`parapose.run.metrics`) and
tuning.

Metric units: ``x, y, z`` in **mm** and ``alpha, beta, gamma`` in **rad**, for ``itae`` (mm·s² or
rad·s²), ``nitae``, ``rms``, ``max_abs`` and ``steady_state``; ``lag_s`` in s. Undefined metrics are
NaN (``null`` in JSON).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core

__all__ = ["AXES", "METRICS", "UNITS", "json_nulls", "metrics_dict"]

AXES: tuple[str, ...] = tuple(_core.AXIS_NAMES)
"""Pose axes, in pose order: ``x, y, z, alpha, beta, gamma``."""
METRICS: tuple[str, ...] = tuple(_core.METRIC_NAMES)
"""Metric names: ``itae, nitae, rms, max_abs, steady_state, lag_s``."""
UNITS: dict[str, str] = {
    **{axis: "mm" for axis in AXES[:3]},
    **{axis: "rad" for axis in AXES[3:]},
    "itae": "mm s^2 | rad s^2",
    "nitae": "mm | rad",
    "rms": "mm | rad",
    "max_abs": "mm | rad",
    "steady_state": "mm | rad",
    "lag_s": "s",
}
"""Units of the metrics: per axis, and per metric (``mm | rad``: mm for x, y, z, rad for the angles)."""

_TO_REPORT = np.array([1e3, 1e3, 1e3, 1.0, 1.0, 1.0])
"""Per axis, SI (m, rad) to the metric units (mm, rad)."""
_LAG = METRICS.index("lag_s")


def metrics_dict(values: NDArray[np.float64]) -> dict[str, dict[str, float]]:
    """The core's ``(6 axes, 6 metrics)`` SI array as ``{axis: {metric: value}}`` in mm and rad."""
    scale = np.where(np.arange(len(METRICS)) == _LAG, 1.0, _TO_REPORT[:, None])
    report = np.asarray(values, dtype=np.float64) * scale
    return {
        axis: {metric: float(report[i, j]) for j, metric in enumerate(METRICS)} for i, axis in enumerate(AXES)
    }


def json_nulls(value: Any) -> Any:
    """``value`` with NaN and infinite floats as None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {key: json_nulls(item) for key, item in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
