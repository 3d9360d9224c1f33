"""Tables of tracking metrics in the reports' units: x, y, z in mm and the angles in degrees (the
metrics arrive in mm and rad, ``parapose.sim.metrics.UNITS``), beside published rows."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from .page import Table

__all__ = ["AXIS_HEADERS", "metric_comparison_table", "metrics_table"]

_AXES = ("x", "y", "z", "alpha", "beta", "gamma")
AXIS_HEADERS = ("x (mm)", "y (mm)", "z (mm)", "α (deg)", "β (deg)", "γ (deg)")
"""The column headers of the six pose axes."""
_TO_SHOWN = (1.0, 1.0, 1.0, *(3 * [180.0 / math.pi]))
_METRIC_HEADERS = {
    "steady_state": "steady state",
    "nitae": "nITAE",
    "itae": "ITAE (·s²)",
    "rms": "RMS",
    "max_abs": "max |e|",
}


def _shown(value: float | None, axis: int) -> str:
    """A metric (mm or rad) as shown (mm or deg), 3 significant digits; ``-`` when undefined."""
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value * _TO_SHOWN[axis] + 0.0:.3g}"


def metrics_table(metrics: Mapping[str, Mapping[str, Any]], title: str) -> Table:
    """One run's metrics, a row per axis: steady state, nITAE, ITAE, RMS, max |e| and lag.

    ``metrics[axis][name]`` in mm and rad (lag in s), axes ``x, y, z, alpha, beta, gamma``.
    """
    rows = []
    for axis, name in enumerate(_AXES):
        values = metrics[name]
        lag = values.get("lag_s")
        rows.append(
            [
                AXIS_HEADERS[axis],
                *(_shown(values.get(key), axis) for key in _METRIC_HEADERS),
                "-" if lag is None or not math.isfinite(lag) else f"{lag:.3g}",
            ]
        )
    return Table(["axis", *_METRIC_HEADERS.values(), "lag (s)"], rows, title)


def metric_comparison_table(
    entries: Sequence[tuple[str, Mapping[str, Mapping[str, Any]] | None, str]],
    references: Sequence[tuple[str, Mapping[str, float | None]]],
    metric: str,
    title: str,
) -> Table:
    """One metric, a row per entry ``(label, metrics or None, status)`` and then the published rows
    ``(label, {axis: value in mm or rad, or None})`` marked as references; a column per axis."""
    rows: list[list[str]] = []
    for label, metrics, status in entries:
        cells = (
            ["-"] * 6 if metrics is None else [_shown(metrics[n].get(metric), a) for a, n in enumerate(_AXES)]
        )
        rows.append([label, *cells, status])
    published = [
        [label, *(_shown(values.get(name), axis) for axis, name in enumerate(_AXES)), "published"]
        for label, values in references
        if any(value is not None for value in values.values())
    ]
    return Table(["", *AXIS_HEADERS, "status"], rows + published, title, reference_rows=len(published))
