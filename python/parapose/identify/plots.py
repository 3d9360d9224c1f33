"""Figures of an identification: fitted vs measured responses and their errors per experiment
(thesis fig. 3.6–3.11, 3.13–3.24), and the Pareto fronts with points A, B, C (fig. 3.12).

Built with matplotlib's object API (no pyplot), saved as PNG by :func:`parapose.sim.plots.save_figure`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..sim.plots import save_figure

if TYPE_CHECKING:
    from .results import IdentificationResult

__all__ = ["pareto_figure", "response_figure", "save_figures"]


def _grid(count: int) -> tuple[int, int]:
    columns = min(count, 3)
    return math.ceil(count / columns), columns


def response_figure(result: IdentificationResult, experiment: str) -> Figure:
    """Measured and fitted angle (deg) of every actuator over ``experiment``, with the error below."""
    fits = [fit for fit in result.actuators if experiment in fit.traces]
    rows, columns = _grid(len(fits))
    figure = Figure(figsize=(4.2 * columns, 3.6 * rows), layout="constrained")
    grid = figure.add_gridspec(2 * rows, columns, height_ratios=[3, 1] * rows)
    held_out = " (held out)" if experiment == result.validation else ""
    figure.suptitle(f"{result.kind} model: {experiment} response{held_out}")
    for index, fit in enumerate(fits):
        trace = fit.traces[experiment]
        row, column = divmod(index, columns)
        top = figure.add_subplot(grid[2 * row, column])
        bottom = figure.add_subplot(grid[2 * row + 1, column], sharex=top)
        top.plot(trace.time_s, np.degrees(trace.measured_rad), lw=0.8, color="0.55", label="measured")
        top.plot(trace.time_s, np.degrees(trace.simulated_rad), lw=1.2, color="C0", label="model")
        error = fit.errors[experiment]
        top.set_title(
            f"actuator {fit.actuator}: RMS {error['rms_deg']:.3f} deg, max {error['max_abs_deg']:.3f} deg"
        )
        top.set_ylabel("angle (deg)")
        top.legend(loc="best", fontsize="small")
        bottom.plot(trace.time_s, np.degrees(trace.measured_rad - trace.simulated_rad), lw=0.7, color="C3")
        bottom.set_ylabel("error (deg)")
        bottom.set_xlabel("t (s)")
    return figure


def pareto_figure(result: IdentificationResult) -> Figure:
    """The Pareto front J1 (pulse) vs J2 (sine), rad, per actuator, with points A, B, C marked."""
    fits = [fit for fit in result.actuators if fit.front_rad]
    rows, columns = _grid(len(fits))
    figure = Figure(figsize=(4.0 * columns, 3.4 * rows), layout="constrained")
    figure.suptitle("Pareto fronts of NSGA-II (J1 pulse, J2 sine)")
    for index, fit in enumerate(fits):
        axes = figure.add_subplot(rows, columns, index + 1)
        front = np.asarray(fit.front_rad)
        axes.plot(front[:, 0], front[:, 1], ".", color="0.4", ms=4, label="front")
        for name, marker in (("A", "s"), ("B", "o"), ("C", "^"), ("B_polished", "*")):
            if name in fit.points:
                j1, j2 = fit.points[name]["objectives_rad"]
                axes.plot([j1], [j2], marker, ms=9, label=name.replace("_", " "))
        axes.set_title(f"actuator {fit.actuator}")
        axes.xaxis.set_major_locator(MaxNLocator(4))
        axes.set_xlabel("J1 (rad)")
        axes.set_ylabel("J2 (rad)")
        axes.legend(loc="best", fontsize="small")
    return figure


def save_figures(result: IdentificationResult, out_dir: Path) -> list[Path]:
    """Write ``response_<experiment>.png`` for every experiment with signals and, for the nonlinear
    model, ``pareto.png``; returns the paths."""
    names = sorted({name for fit in result.actuators for name in fit.traces})
    paths = [save_figure(response_figure(result, name), out_dir / f"response_{name}.png") for name in names]
    if any(fit.front_rad for fit in result.actuators):
        paths.append(save_figure(pareto_figure(result), out_dir / "pareto.png"))
    return paths
