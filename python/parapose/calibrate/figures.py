"""Calibration figures (matplotlib, no pyplot): residuals before/after and the singular values.

Like :mod:`parapose.sim.plots`, every function returns a :class:`matplotlib.figure.Figure`; write it with
:func:`parapose.sim.plots.save_figure`.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .identifiability import DEGENERATE_RCOND, Identifiability
from .validation import AXES, PoseErrors

__all__ = ["pose_error_figure", "singular_value_figure"]

_UNITS = ("mm", "mm", "mm", "deg", "deg", "deg")


def pose_error_figure(before: PoseErrors, after: PoseErrors, title: str) -> Figure:
    """Per-measurement pose errors of the nominal and the calibrated model, one panel per axis."""
    figure = Figure(figsize=(10, 6.5), layout="constrained")
    axes = figure.subplots(2, 3, sharex=True)
    factor = np.array([1e3, 1e3, 1e3, *(3 * [180.0 / np.pi])])
    samples = np.arange(before.errors.shape[0])
    for index, ax in enumerate(axes.flat):
        ax.plot(
            samples, before.errors[:, index] * factor[index], ".", color="#c44e52", label="before (nominal)"
        )
        ax.plot(
            samples, after.errors[:, index] * factor[index], ".", color="#4c72b0", label="after (calibrated)"
        )
        ax.axhline(0.0, color="black", linewidth=0.5)
        ax.set_title(f"{AXES[index]} ({_UNITS[index]})")
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("measurement")
    axes[0, 0].legend(loc="best", fontsize="small")
    figure.suptitle(title)
    return figure


def singular_value_figure(analysis: Identifiability) -> Figure:
    """Singular values of the scaled identification Jacobian: all parameters and the kept ones."""
    figure = Figure(figsize=(8, 4.5), layout="constrained")
    ax = figure.subplots()
    every = np.maximum(analysis.all_singular_values, 1e-18)
    ax.semilogy(np.arange(1, every.size + 1), every, "o", color="#999999", label="all parameters")
    kept = analysis.singular_values
    ax.semilogy(np.arange(1, kept.size + 1), kept, ".", color="#4c72b0", label="estimated parameters")
    if kept.size:
        ax.axhline(kept[0] * DEGENERATE_RCOND, color="#c44e52", linestyle="--", label="refusal threshold")
    ax.set_xlabel("index")
    ax.set_ylabel("singular value (scaled, dimensionless)")
    ax.set_title(
        f"identification Jacobian: {len(analysis.free)} estimated, {len(analysis.fixed)} fixed, "
        f"condition {analysis.condition:.3g}"
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return figure
