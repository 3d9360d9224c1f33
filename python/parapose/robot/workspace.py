"""Workspace sampling: constant-orientation slices of the reachable, well-conditioned region."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._arrays import as_vector
from ..errors import InvalidInputError
from ..ranges import WORKSPACE_AXIS_POINTS, WORKSPACE_SLICES

__all__ = ["Assessable", "Workspace", "WorkspaceSlice", "sample_workspace"]


class Assessable(Protocol):
    """A robot of either kind, as the workspace sees it: its home and a batch assessment
    (:meth:`Robot.assess <parapose.robot.robot.Robot.assess>`,
    :meth:`StewartRobot.assess <parapose.robot.stewart.StewartRobot.assess>`)."""

    @property
    def home(self) -> NDArray[np.float64]: ...

    def assess(self, poses: ArrayLike) -> Any: ...


@dataclass(frozen=True)
class WorkspaceSlice:
    """One horizontal slice ``z = const`` at a fixed orientation.

    Attributes
    ----------
    z : float
        Height of the slice, m.
    x, y : ndarray, shapes (nx,), (ny,)
        Grid coordinates, m.
    feasible : ndarray of bool, shape (ny, nx)
        Reachable within the joint limits, with margin >= ``min_margin`` and condition number
        <= ``max_condition``.
    condition : ndarray, shape (ny, nx)
        Condition number of ``dtheta/dpose``; ``inf`` where unreachable.
    margin : ndarray, shape (ny, nx)
        Smallest IK margin over the legs (negative where unreachable).
    """

    z: float
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    feasible: NDArray[np.bool_]
    condition: NDArray[np.float64]
    margin: NDArray[np.float64]

    @property
    def area(self) -> float:
        """Feasible area of the slice, m^2 (cell count times cell area)."""
        cell = float((self.x[1] - self.x[0]) * (self.y[1] - self.y[0])) if self.x.size > 1 else 0.0
        return float(self.feasible.sum()) * cell

    def extent(self) -> tuple[float, float, float, float] | None:
        """``(x_min, x_max, y_min, y_max)`` of the feasible cells, m; None when none is feasible."""
        if not self.feasible.any():
            return None
        rows, cols = np.nonzero(self.feasible)
        return (
            float(self.x[cols.min()]),
            float(self.x[cols.max()]),
            float(self.y[rows.min()]),
            float(self.y[rows.max()]),
        )


@dataclass(frozen=True)
class Workspace:
    """Constant-orientation workspace slices of a robot.

    Attributes
    ----------
    orientation : ndarray, shape (3,)
        ``(alpha, beta, gamma)`` of every sample, rad.
    slices : tuple of WorkspaceSlice
        One per height.
    min_margin, max_condition : float
        The thresholds that define ``feasible``.
    """

    orientation: NDArray[np.float64]
    slices: tuple[WorkspaceSlice, ...]
    min_margin: float
    max_condition: float

    def summary(self) -> dict[str, Any]:
        """JSON-ready per-slice figures (mm, mm^2)."""
        out = []
        for s in self.slices:
            extent = s.extent()
            finite = s.condition[np.isfinite(s.condition) & s.feasible]
            out.append(
                {
                    "z_mm": s.z * 1e3,
                    "feasible_area_mm2": s.area * 1e6,
                    "extent_mm": None if extent is None else [v * 1e3 for v in extent],
                    "best_condition": float(finite.min()) if finite.size else None,
                    "worst_feasible_condition": float(finite.max()) if finite.size else None,
                }
            )
        return {
            "orientation_deg": np.degrees(self.orientation).tolist(),
            "min_margin": self.min_margin,
            "max_condition": None if not np.isfinite(self.max_condition) else self.max_condition,
            "slices": out,
        }


def _axis(bounds: Sequence[float], resolution_m: float, name: str) -> NDArray[np.float64]:
    try:
        low, high = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name}: expected (min, max) in m, got {bounds!r}") from None
    if not (np.isfinite(low) and np.isfinite(high) and low < high):
        raise InvalidInputError(f"{name}: expected (min, max) with min < max, in m; got {(low, high)}")
    count = int(np.floor((high - low) / resolution_m + 1e-9)) + 1
    if not WORKSPACE_AXIS_POINTS.contains(count):
        raise InvalidInputError(
            f"{name}: {count} grid points at resolution {resolution_m} m; "
            f"choose a resolution that gives {WORKSPACE_AXIS_POINTS.minimum:g} to "
            f"{WORKSPACE_AXIS_POINTS.maximum:g}",
            code="out_of_range",
        )
    return low + resolution_m * np.arange(count, dtype=np.float64)


def sample_workspace(
    robot: Assessable,
    *,
    x_range: Sequence[float] = (-0.08, 0.08),
    y_range: Sequence[float] = (-0.08, 0.08),
    z_values: ArrayLike | None = None,
    orientation: ArrayLike = (0.0, 0.0, 0.0),
    resolution: float = 0.002,
    min_margin: float = 0.0,
    max_condition: float = float("inf"),
) -> Workspace:
    """Sample constant-orientation slices of the workspace on a grid.

    Parameters
    ----------
    robot : Robot or StewartRobot
        The robot, either kind: for a 6-UPS robot "within the limits" means every strut within its
        stroke and every passive joint within its cone, and the margin is the nearest limit as a
        fraction of its range (:class:`~parapose.robot.results.UpsAssessment`).
    x_range, y_range : (float, float)
        Grid bounds, m; with ``resolution`` each gives 2 to 2001 grid points
        (:data:`~parapose.ranges.WORKSPACE_AXIS_POINTS`).
    z_values : array_like, optional
        Slice heights, m, 1 to 1000 of them (:data:`~parapose.ranges.WORKSPACE_SLICES`); default the
        home height and ±10, ±20 mm around it.
    orientation : array_like, shape (3,)
        ``(alpha, beta, gamma)``, rad, of every sample.
    resolution : float
        Grid step, m.
    min_margin, max_condition : float
        A sample is feasible when reachable within the limits, every leg margin >= ``min_margin``
        and the condition number <= ``max_condition``.

    Raises
    ------
    InvalidInputError
        A bad number; ``out_of_range``: an axis of more than 2001 (or fewer than 2) grid points, or
        more than 1000 heights (refused before any pose is assessed).
    """
    for name, value in (("resolution", resolution), ("min_margin", min_margin)):
        if not (isinstance(value, (int, float, np.floating)) and np.isfinite(value)):
            raise InvalidInputError(f"{name}: must be a finite number, got {value!r}")
    if not resolution > 0:
        raise InvalidInputError(f"resolution: must be a positive length in m, got {resolution}")
    if not (isinstance(max_condition, (int, float, np.floating)) and max_condition >= 1):
        raise InvalidInputError(
            f"max_condition: must be a number >= 1 (inf for no limit), got {max_condition!r}"
        )
    x = _axis(x_range, resolution, "x_range")
    y = _axis(y_range, resolution, "y_range")
    try:
        heights = (
            robot.home[2] + np.array([-0.02, -0.01, 0.0, 0.01, 0.02])
            if z_values is None
            else np.atleast_1d(np.asarray(z_values, dtype=np.float64))
        )
    except (TypeError, ValueError):
        raise InvalidInputError(f"z_values: expected heights in m, got {z_values!r}") from None
    if heights.ndim != 1 or heights.size == 0 or not np.all(np.isfinite(heights)):
        raise InvalidInputError(f"z_values: expected finite heights in m, got {heights.tolist()}")
    if not WORKSPACE_SLICES.contains(heights.size):
        raise InvalidInputError(
            f"z_values: {heights.size} heights; give {WORKSPACE_SLICES.minimum:g} to "
            f"{WORKSPACE_SLICES.maximum:g} (each is a slice of up to 2001 x 2001 poses)",
            code="out_of_range",
        )
    rpy = as_vector(orientation, 3, "orientation")
    gx, gy = np.meshgrid(x, y)
    slices = []
    for z in heights:
        poses = np.column_stack(
            [gx.ravel(), gy.ravel(), np.full(gx.size, z), np.broadcast_to(rpy, (gx.size, 3))]
        )
        assessment = robot.assess(poses)
        condition = assessment.condition
        margin = assessment.margins.min(axis=1)
        feasible = assessment.ok & (margin >= min_margin) & (condition <= max_condition)
        shape = gx.shape
        slices.append(
            WorkspaceSlice(
                float(z), x, y, feasible.reshape(shape), condition.reshape(shape), margin.reshape(shape)
            )
        )
    return Workspace(rpy, tuple(slices), float(min_margin), float(max_condition))
