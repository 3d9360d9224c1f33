"""Figures of robots, workspaces, kinematic round trips and closed-loop runs (matplotlib, no pyplot).

Every function builds and returns a :class:`matplotlib.figure.Figure` (rendered with the Agg
canvas, never registered with pyplot, so nothing leaks between calls); :func:`save_figure` writes it
as PNG. Inputs are SI (m, rad, s); the figures show mm and degrees.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FormatStrFormatter, MaxNLocator, NullFormatter
from numpy.typing import ArrayLike, NDArray

from ..robot.robot import Robot
from .metrics import AXES

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..robot.kinds import AnyRobot
    from ..robot.workspace import Workspace, WorkspaceSlice
    from .result import SimulationResult

__all__ = [
    "comparison_figure",
    "robot_figure",
    "roundtrip_figure",
    "run_error_figure",
    "run_tracking_figure",
    "save_figure",
    "tracking_error_figure",
    "tracking_figure",
    "workspace_conditioning_figure",
    "workspace_figure",
]

_AXIS_LABELS = ("x (mm)", "y (mm)", "z (mm)", "α (deg)", "β (deg)", "γ (deg)")
_FEASIBLE_MAP = ListedColormap(["#eeeeee", "#4c9f70"])
_DPI = 120
_LOG_TICKS = tuple(mantissa * 10.0**exponent for exponent in range(6) for mantissa in (1, 2, 3, 5))


def save_figure(figure: Figure, path: str | os.PathLike[str]) -> Path:
    """Write ``figure`` as a PNG file at ``path`` and return the path."""
    out = Path(path)
    figure.savefig(out, dpi=_DPI, format="png")
    return out


def _pose_label(pose: NDArray[np.float64]) -> str:
    x, y, z = pose[:3] * 1e3
    a, b, g = np.degrees(pose[3:])
    return f"(x, y, z) = ({x:.1f}, {y:.1f}, {z:.1f}) mm, (α, β, γ) = ({a:.1f}, {b:.1f}, {g:.1f}) deg"


def _closed(points: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.vstack([points, points[:1]])


def _draw_robot(axes: Any, points: dict[str, NDArray[np.float64]], dims: int) -> None:
    """Draw base, cranks and couplers (6-RSS) or struts (6-UPS, no ``"tip"``) and the platform (mm)
    on 3-D (``dims=3``, Axes3D) or top-view (2) axes."""

    def line(a: NDArray[np.float64], b: NDArray[np.float64], **style: object) -> None:
        axes.plot(*np.stack([a, b])[:, :dims].T, **style)

    base, joint = points["base"], points["platform"]
    axes.plot(*_closed(base)[:, :dims].T, color="0.55", linestyle="--", linewidth=1, label="base (B1…B6)")
    axes.plot(*_closed(joint)[:, :dims].T, color="tab:green", linewidth=2, label="platform (A1…A6)")
    axes.scatter(*base[:, :dims].T, color="0.3", s=18, zorder=3)
    for leg in range(6):
        if "tip" not in points:
            line(base[leg], joint[leg], color="tab:blue", linewidth=3, label="strut" if leg == 0 else None)
            continue
        centre, tip = points["centre"][leg], points["tip"][leg]
        line(base[leg], centre, color="0.55", linewidth=1)
        line(centre, tip, color="tab:blue", linewidth=3, label="crank" if leg == 0 else None)
        line(tip, joint[leg], color="tab:orange", linewidth=1.5, label="coupler" if leg == 0 else None)
    axes.scatter(*joint[:, :dims].T, color="tab:green", s=18, zorder=3)
    axes.scatter(
        *points["origin"][:dims], color="tab:green", marker="+", s=80, label="platform origin (pose)"
    )
    centroid = base[:, :2].mean(axis=0)
    for leg in range(6):
        for anchor, colour in ((base[leg], "0.25"), (joint[leg], "tab:green")):
            outward = anchor[:2] - centroid
            offset = 14.0 * outward / max(float(np.linalg.norm(outward)), 1e-9)
            position = [anchor[0] + offset[0], anchor[1] + offset[1], anchor[2]][:dims]
            axes.text(*position, str(leg + 1), color=colour, fontsize=9, ha="center", va="center")


def robot_figure(robot: AnyRobot, pose: ArrayLike) -> Figure:
    """The robot at ``pose``: a 3-D view and a top view side by side.

    Parameters
    ----------
    robot : Robot or StewartRobot
        The robot (cranks and couplers of a 6-RSS, struts of a 6-UPS).
    pose : array_like, shape (6,)
        A reachable pose, m and rad.

    Raises
    ------
    UnreachablePoseError
        When the pose cannot be reached (the cranks have no position then).
    """
    pose = np.asarray(pose, dtype=np.float64)
    joints = robot.ik(pose)
    points = {
        "base": robot.base_joints * 1e3,
        "platform": robot.platform_points(pose) * 1e3,
        "origin": pose[:3] * 1e3,
    }
    if isinstance(robot, Robot):
        points["centre"] = (robot.base_joints + robot.crank_offsets[:, None] * robot.crank_axes) * 1e3
        points["tip"] = robot.crank_tips(joints) * 1e3
    figure = Figure(figsize=(13, 6.2), layout="constrained")
    view = figure.add_subplot(1, 2, 1, projection="3d")
    _draw_robot(view, points, 3)
    stacked = np.vstack([points["base"], points.get("tip", points["base"]), points["platform"]])
    view.set_box_aspect(tuple(np.ptp(stacked, axis=0) + 1.0))
    view.set(xlabel="x (mm)", ylabel="y (mm)", zlabel="z (mm)", title="3-D view")
    top = figure.add_subplot(1, 2, 2)
    _draw_robot(top, points, 2)
    top.set(xlabel="x (mm)", ylabel="y (mm)", title="top view (numbers: legs at B_i and A_i)", aspect="equal")
    top.fill(*points["platform"][:, :2].T, color="tab:green", alpha=0.08)
    top.grid(alpha=0.3)
    figure.legend(*top.get_legend_handles_labels(), loc="outside lower center", ncols=5)
    figure.suptitle(f"robot '{robot.name}' at {_pose_label(pose)}")
    return figure


def _zoom(axes: Axes, pieces: tuple[WorkspaceSlice, ...] | list[WorkspaceSlice]) -> None:
    """Limit ``axes`` to the feasible cells of ``pieces`` plus a quarter of their size (mm)."""
    extents = np.array([extent for piece in pieces if (extent := piece.extent()) is not None]) * 1e3
    if extents.size == 0:
        return
    lo, hi = extents[:, [0, 2]].min(axis=0), extents[:, [1, 3]].max(axis=0)
    pad = 0.25 * (hi - lo).max() + 2.0
    axes.set(xlim=(lo[0] - pad, hi[0] + pad), ylim=(lo[1] - pad, hi[1] + pad))


def _slice_title(piece: WorkspaceSlice) -> str:
    return f"z = {piece.z * 1e3:.1f} mm, feasible {piece.area * 1e6:.0f} mm²"


def workspace_figure(workspace: Workspace) -> Figure:
    """The feasible region of every slice of ``workspace``, one panel per height (x, y in mm)."""
    count = len(workspace.slices)
    cols = min(count, 3)
    rows = math.ceil(count / cols)
    figure = Figure(figsize=(4.2 * cols, 4.0 * rows + 0.6), layout="constrained")
    panels = figure.subplots(rows, cols, squeeze=False)
    for axes, piece in zip(panels.flat[:count], workspace.slices, strict=True):
        extent = (piece.x[0] * 1e3, piece.x[-1] * 1e3, piece.y[0] * 1e3, piece.y[-1] * 1e3)
        axes.imshow(piece.feasible, origin="lower", extent=extent, cmap=_FEASIBLE_MAP, vmin=0, vmax=1)
        axes.plot(0, 0, "k+", markersize=8)
        axes.set(title=_slice_title(piece), xlabel="x (mm)", ylabel="y (mm)")
        _zoom(axes, workspace.slices)
    for axes in panels.flat[count:]:
        axes.set_visible(False)
    handles = [
        Patch(color=_FEASIBLE_MAP(1), label="feasible"),
        Patch(color=_FEASIBLE_MAP(0), label="not feasible"),
        Line2D([], [], color="k", marker="+", linestyle="", markersize=8, label="x = y = 0"),
    ]
    figure.legend(handles=handles, loc="outside lower center", ncols=3)
    figure.suptitle(f"workspace slices, {_thresholds(workspace)}")
    return figure


def _thresholds(workspace: Workspace) -> str:
    orientation = ", ".join(f"{v:.1f}" for v in np.degrees(workspace.orientation))
    limit = "" if not np.isfinite(workspace.max_condition) else f", condition ≤ {workspace.max_condition:g}"
    return f"orientation (α, β, γ) = ({orientation}) deg, margin ≥ {workspace.min_margin:g}{limit}"


def workspace_conditioning_figure(workspace: Workspace, piece: WorkspaceSlice) -> Figure:
    """Condition-number map of one slice (log colour scale), feasible boundary outlined.

    Parameters
    ----------
    workspace : Workspace
        The sampling the slice belongs to (for its orientation and thresholds).
    piece : WorkspaceSlice
        The slice to map.
    """
    figure = Figure(figsize=(7.5, 6.2), layout="constrained")
    axes = figure.add_subplot()
    reachable = np.isfinite(piece.condition)
    x_mm, y_mm = piece.x * 1e3, piece.y * 1e3
    if reachable.any():
        values = np.ma.masked_where(~reachable, piece.condition)
        lowest, highest = float(values.min()), float(values.max())
        norm = LogNorm(vmin=lowest, vmax=highest)
        mesh = axes.pcolormesh(x_mm, y_mm, values, norm=norm, cmap="viridis_r", shading="nearest")
        bar = figure.colorbar(
            mesh, ax=axes, label="condition number of dθ/dpose (rotations × platform radius)"
        )
        bar.set_ticks([tick for tick in _LOG_TICKS if lowest <= tick <= highest], labels=None, minor=False)
        bar.ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
        bar.ax.yaxis.set_minor_formatter(NullFormatter())
        axes.contour(x_mm, y_mm, piece.feasible.astype(float), levels=[0.5], colors="red", linewidths=1.2)
        best = np.unravel_index(
            np.argmin(np.where(reachable, piece.condition, np.inf)), piece.condition.shape
        )
        axes.plot(
            x_mm[best[1]],
            y_mm[best[0]],
            "r*",
            markersize=12,
            label=f"best condition {piece.condition[best]:.2f}",
        )
    axes.plot([], [], color="red", label="feasible boundary")
    axes.set_facecolor("#dddddd")
    axes.legend(loc="upper right", fontsize=8, title="grey: unreachable", title_fontsize=8)
    axes.set(xlabel="x (mm)", ylabel="y (mm)", aspect="equal", title=f"conditioning at {_slice_title(piece)}")
    _zoom(axes, [piece])
    figure.suptitle(_thresholds(workspace), fontsize=10)
    return figure


def roundtrip_figure(
    times: ArrayLike, setpoint: ArrayLike, fk_poses: ArrayLike, iterations: ArrayLike, title: str
) -> Figure:
    """IK → FK round trip of a trajectory: setpoint and FK pose per axis, the errors and FK iterations.

    Parameters
    ----------
    times : array_like, shape (N,)
        Sample times, s.
    setpoint : array_like, shape (N, 6)
        The trajectory fed to IK, m and rad.
    fk_poses : array_like, shape (N, 6)
        FK of the IK angles, m and rad.
    iterations : array_like, shape (N,)
        Newton iterations per FK solve.
    title : str
        Figure title.
    """
    t = np.asarray(times, dtype=np.float64)
    wanted, got = np.asarray(setpoint, dtype=np.float64), np.asarray(fk_poses, dtype=np.float64)
    scale = np.array([1e3, 1e3, 1e3, *(3 * [180.0 / math.pi])])
    figure = Figure(figsize=(14, 9.5), layout="constrained")
    panels = figure.subplots(3, 3, sharex=True)
    for axis, axes in enumerate(panels[:2].flat):
        axes.plot(
            t, wanted[:, axis] * scale[axis], color="tab:blue", linewidth=2.5, label="setpoint (IK input)"
        )
        axes.plot(
            t, got[:, axis] * scale[axis], color="tab:orange", linestyle="--", linewidth=1.2, label="FK pose"
        )
        axes.set(ylabel=_AXIS_LABELS[axis])
        axes.ticklabel_format(axis="y", useOffset=False)
    figure.legend(*panels[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=2)
    error = got - wanted
    position_error = np.linalg.norm(error[:, :3], axis=1)
    angle_error = np.abs(error[:, 3:]).max(axis=1)
    panels[2, 0].plot(t, position_error, color="tab:red")
    panels[2, 0].set(
        ylabel="|position error| (m)", title=f"position error (max {np.nanmax(position_error):.2g} m)"
    )
    panels[2, 1].plot(t, angle_error, color="tab:purple")
    panels[2, 1].set(
        ylabel="max |angle error| (rad)", title=f"orientation error (max {np.nanmax(angle_error):.2g} rad)"
    )
    panels[2, 2].plot(t, np.asarray(iterations), color="0.3", drawstyle="steps-mid")
    panels[2, 2].set(ylabel="iterations", title="FK Newton iterations (chained warm start)")
    panels[2, 2].yaxis.set_major_locator(MaxNLocator(integer=True))
    for axes in panels[2]:
        axes.set_xlabel("t (s)")
    for axes in panels.flat:
        axes.grid(alpha=0.3)
    for axes in panels[2, :2]:
        axes.yaxis.set_major_formatter(FormatStrFormatter("%.1e"))
    figure.suptitle(title)
    return figure


# --- closed-loop simulations -------------------------------------------------------------------------

_SI_TO_PLOT = np.array([1e3, 1e3, 1e3, *(3 * [180.0 / math.pi])])
"""Per axis, m and rad to the figures' mm and degrees."""
_RUN_COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:pink")


def _axis_panels(figure: Figure) -> list[Axes]:
    """Six panels for x, y, z (left column) and α, β, γ (right column), sharing the time axis."""
    panels = figure.subplots(3, 2, sharex=True)
    for axes in panels[-1]:
        axes.set_xlabel("t (s)")
    for axes in panels.flat:
        axes.grid(alpha=0.3)
    return [panels[row, col] for col in range(2) for row in range(3)]


def _mark_events(axes: Axes, result: SimulationResult) -> None:
    """Vertical lines at the disturbance steps (grey) and where a run that did not complete stopped (red)."""
    for step in result.scenario.disturbances:
        axes.axvline(step.time_s, color="0.35", linewidth=0.8, linestyle=":")
    if result.stop_time_s is not None:
        axes.axvline(result.stop_time_s, color="red", linewidth=1, linestyle=":")


def _run_title(result: SimulationResult, what: str) -> str:
    """``scenario, controller: what``, and where a run that did not complete stopped."""
    stop = (
        "" if result.stop_time_s is None else f"\nstopped at t = {result.stop_time_s:.3f} s, {result.message}"
    )
    return f"{result.scenario.name}, controller {result.controller}: {what}{stop}"


def _metric_text(value: float, unit: str) -> str:
    """A metric for a title: three significant digits, ``n/a`` when undefined."""
    return f"{value:.3g} {unit}" if math.isfinite(value) else "n/a"


def tracking_figure(result: SimulationResult) -> Figure:
    """Setpoint, true pose and measured pose per axis (as the thesis's figs 4.30–4.35), mm and deg.

    Parameters
    ----------
    result : SimulationResult
        A recorded run (``record=True``).
    """
    t = result.signal("time")
    setpoint = result.signal("pose_setpoint") * _SI_TO_PLOT
    true = result.signal("pose_true") * _SI_TO_PLOT
    measured = result.signal("pose_measured") * _SI_TO_PLOT
    figure = Figure(figsize=(14, 9.5), layout="constrained")
    for axis, axes in enumerate(_axis_panels(figure)):
        if result.scenario.measurement_differs:
            axes.plot(t, measured[:, axis], color="tab:orange", linewidth=0.6, alpha=0.7, label="measured")
        axes.plot(t, true[:, axis], color="tab:blue", linewidth=1.6, label="true pose")
        axes.plot(t, setpoint[:, axis], color="black", linestyle="--", linewidth=1.0, label="setpoint")
        axes.set(ylabel=_AXIS_LABELS[axis])
        axes.ticklabel_format(axis="y", useOffset=False)
        _mark_events(axes, result)
    handles, labels = figure.axes[0].get_legend_handles_labels()
    figure.legend(handles[::-1], labels[::-1], loc="outside lower center", ncols=3)
    figure.suptitle(_run_title(result, "pose tracking"))
    return figure


def _window_start_s(result: SimulationResult) -> float:
    """Start of the steady-state window of a run, s."""
    return (1.0 - result.scenario.steady_state_fraction) * result.duration_s


def tracking_error_figure(result: SimulationResult) -> Figure:
    """Tracking error ``setpoint − pose`` per axis, of the true and of the measured pose, mm and deg.

    The steady-state window is shaded; each panel's title gives the steady-state error and the
    normalised ITAE of the true pose.

    Parameters
    ----------
    result : SimulationResult
        A recorded run (``record=True``).
    """
    t = result.signal("time")
    true = result.error() * _SI_TO_PLOT
    measured = result.error(measured=True) * _SI_TO_PLOT
    figure = Figure(figsize=(14, 9.5), layout="constrained")
    window = _window_start_s(result)
    for axis, axes in enumerate(_axis_panels(figure)):
        name = _AXIS_LABELS[axis].split()[0]
        unit = "mm" if axis < 3 else "deg"
        if result.scenario.measurement_differs:
            axes.plot(
                t, measured[:, axis], color="tab:orange", linewidth=0.6, alpha=0.6, label="measured pose"
            )
        axes.plot(t, true[:, axis], color="tab:blue", linewidth=1.2, label="true pose")
        axes.axvspan(window, result.duration_s, color="0.5", alpha=0.12, label="steady-state window")
        axes.axhline(0.0, color="black", linewidth=0.6)
        metrics = result.metrics[AXES[axis]]
        scale = 1.0 if axis < 3 else 180.0 / math.pi  # the metrics are in mm and rad
        axes.set(
            ylabel=f"error {name} ({unit})",
            title=f"{name}: steady state {_metric_text(metrics['steady_state'] * scale, unit)}, "
            f"nITAE {_metric_text(metrics['nitae'] * scale, unit)}",
        )
        _mark_events(axes, result)
    figure.legend(*figure.axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=3)
    figure.suptitle(_run_title(result, "tracking error (setpoint − pose)"))
    return figure


def comparison_figure(results: Sequence[SimulationResult]) -> Figure:
    """Tracking error of the true pose per axis for several runs of one scenario, mm and deg.

    Parameters
    ----------
    results : sequence of SimulationResult
        Recorded runs of the same scenario (e.g. :func:`parapose.sim.simulation.compare`'s).
    """
    figure = Figure(figsize=(14, 9.5), layout="constrained")
    panels = _axis_panels(figure)
    for index, result in enumerate(results):
        colour = _RUN_COLOURS[index % len(_RUN_COLOURS)]
        t = result.signal("time")
        error = result.error() * _SI_TO_PLOT
        label = result.controller if result.completed else f"{result.controller} ({result.status})"
        for axis, axes in enumerate(panels):
            axes.plot(t, error[:, axis], color=colour, linewidth=1.0, label=label)
            if not result.completed:
                axes.plot(t[-1], error[-1, axis], color=colour, marker="x", markersize=8)
    for axis, axes in enumerate(panels):
        axes.axhline(0.0, color="black", linewidth=0.6)
        axes.axvspan(_window_start_s(results[0]), results[0].duration_s, color="0.5", alpha=0.12)
        axes.set(ylabel=f"error {_AXIS_LABELS[axis]}")
    figure.legend(*panels[0].get_legend_handles_labels(), loc="outside lower center", ncols=len(results))
    figure.suptitle(
        f"{results[0].scenario.name}: tracking error of the true pose (setpoint − pose); "
        "shaded: steady-state window"
    )
    return figure


def _wrapped(error: NDArray[np.float64]) -> NDArray[np.float64]:
    """``error`` (n, 6) with the angle columns wrapped to ``(−π, π]``."""
    out = np.array(error, dtype=np.float64)
    out[:, 3:] = -np.remainder(np.pi - out[:, 3:], 2 * np.pi) + np.pi
    return out


def run_tracking_figure(
    time_s: ArrayLike,
    setpoint: ArrayLike,
    responses: Sequence[tuple[str, ArrayLike, ArrayLike]],
    title: str,
) -> Figure:
    """Setpoint and recorded poses per axis of a run on the robot (mm, deg).

    Parameters
    ----------
    time_s : array_like, shape (n,)
        The ticks' trajectory times, s.
    setpoint : array_like, shape (n, 6)
        The pose setpoint, m and rad.
    responses : sequence of (label, times (m,), poses (m, 6))
        The poses to draw (the estimate, the tracker samples, the emulator's true pose), m and rad.
    title : str
        The figure's title.
    """
    t = np.asarray(time_s, dtype=np.float64)
    target = np.asarray(setpoint, dtype=np.float64) * _SI_TO_PLOT
    figure = Figure(figsize=(14, 9.5), layout="constrained")
    for axis, axes in enumerate(_axis_panels(figure)):
        for index, (label, times, poses) in enumerate(responses):
            values = np.asarray(poses, dtype=np.float64) * _SI_TO_PLOT
            style: dict[str, Any] = (
                {"marker": ".", "linestyle": "none", "markersize": 2} if len(values) < len(t) / 10 else {}
            )
            axes.plot(
                np.asarray(times),
                values[:, axis],
                color=_RUN_COLOURS[index],
                linewidth=1.0,
                label=label,
                **style,
            )
        axes.plot(t, target[:, axis], color="black", linestyle="--", linewidth=1.0, label="setpoint")
        axes.set(ylabel=_AXIS_LABELS[axis])
        axes.ticklabel_format(axis="y", useOffset=False)
    figure.legend(*figure.axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=4)
    figure.suptitle(title)
    return figure


def run_error_figure(
    errors: Sequence[tuple[str, ArrayLike, ArrayLike]],
    window_start_s: float,
    title: str,
) -> Figure:
    """Tracking errors ``setpoint − pose`` per axis of a run on the robot, with the steady-state window
    shaded (mm, deg).

    Parameters
    ----------
    errors : sequence of (label, times (m,), errors (m, 6))
        The errors to draw, m and rad (angles are wrapped to ``(−π, π]``).
    window_start_s : float
        Where the steady-state window begins, s (it ends at the last time).
    title : str
        The figure's title.
    """
    figure = Figure(figsize=(14, 9.5), layout="constrained")
    end = max(float(np.max(times)) for _, times, _ in errors)
    for axis, axes in enumerate(_axis_panels(figure)):
        for index, (label, times, error) in enumerate(errors):
            values = _wrapped(np.asarray(error, dtype=np.float64)) * _SI_TO_PLOT
            axes.plot(
                np.asarray(times), values[:, axis], color=_RUN_COLOURS[index], linewidth=0.9, label=label
            )
        axes.axvspan(window_start_s, end, color="0.5", alpha=0.12)
        axes.axhline(0.0, color="black", linewidth=0.6)
        axes.set(ylabel=f"error {_AXIS_LABELS[axis]}")
    figure.legend(*figure.axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=len(errors))
    figure.suptitle(title + "; shaded: steady-state window")
    return figure
