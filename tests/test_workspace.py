"""Constant-orientation workspace slices (`Robot.workspace`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from parapose import InvalidInputError, Robot

GRID = {"x_range": (-0.06, 0.06), "y_range": (-0.06, 0.06), "resolution": 0.01}


def cell(values: np.ndarray, target: float) -> int:
    index = int(np.argmin(np.abs(values - target)))
    assert abs(values[index] - target) < 1e-12
    return index


def test_small_grid_at_home_height(thesis: Robot) -> None:
    workspace = thesis.workspace(**GRID, z_values=[thesis.home[2]])
    assert len(workspace.slices) == 1
    piece = workspace.slices[0]
    assert piece.x.shape == piece.y.shape == (13,)
    assert piece.feasible.shape == piece.condition.shape == piece.margin.shape == (13, 13)
    assert piece.z == pytest.approx(0.1185, abs=1e-15)
    np.testing.assert_allclose(piece.x, np.linspace(-0.06, 0.06, 13), rtol=0, atol=1e-15)

    home = (cell(piece.y, 0.0), cell(piece.x, 0.0))
    assert piece.feasible[home]
    assert piece.condition[home] == pytest.approx(thesis.condition_number(thesis.home), rel=1e-12)
    for corner in [(0, 0), (0, -1), (-1, 0), (-1, -1)]:
        assert not piece.feasible[corner]
        assert piece.condition[corner] == np.inf and piece.margin[corner] < 0
    # Measured: 39 cells of 1 cm^2 at 1 cm resolution on a ±100 mm grid; here fewer than all.
    count = int(piece.feasible.sum())
    assert 0 < count < piece.feasible.size
    assert piece.area == pytest.approx(count * 1e-4, rel=1e-9)
    x_min, x_max, y_min, y_max = piece.extent()  # type: ignore[misc]
    assert x_min <= 0.0 <= x_max and y_min <= 0.0 <= y_max
    assert (x_max - x_min) < 0.12 and (y_max - y_min) < 0.12


def test_feasible_cells_are_the_reachable_well_conditioned_poses(thesis: Robot) -> None:
    orientation = (0.02, -0.01, 0.03)
    z = thesis.home[2] + 0.005
    workspace = thesis.workspace(
        **GRID, z_values=[z], orientation=orientation, max_condition=3.5, min_margin=0.1
    )
    piece = workspace.slices[0]
    gx, gy = np.meshgrid(piece.x, piece.y)
    poses = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z), np.tile(orientation, (gx.size, 1))])
    assessment = thesis.assess(poses)
    expected = assessment.ok & (assessment.margins.min(axis=1) >= 0.1) & (assessment.condition <= 3.5)
    np.testing.assert_array_equal(piece.feasible.ravel(), expected)
    np.testing.assert_array_equal(piece.condition.ravel(), assessment.condition)
    np.testing.assert_array_equal(piece.margin.ravel(), assessment.margins.min(axis=1))
    np.testing.assert_allclose(workspace.orientation, orientation, rtol=0, atol=0)
    assert workspace.max_condition == 3.5 and workspace.min_margin == 0.1


def test_thresholds_shrink_the_feasible_set(thesis: Robot) -> None:
    free = thesis.workspace(**GRID, z_values=[thesis.home[2]]).slices[0]
    conditioned = thesis.workspace(**GRID, z_values=[thesis.home[2]], max_condition=2.8).slices[0]
    margined = thesis.workspace(**GRID, z_values=[thesis.home[2]], min_margin=0.5).slices[0]
    for tighter in (conditioned, margined):
        assert not (tighter.feasible & ~free.feasible).any()  # a subset ...
        assert tighter.feasible.sum() < free.feasible.sum()  # ... and a strict one
        assert tighter.area < free.area
    finite = conditioned.condition[conditioned.feasible]
    assert finite.size and finite.max() <= 2.8
    # Below the best condition number anywhere (2.707 at home), nothing is left.
    nothing = thesis.workspace(**GRID, z_values=[thesis.home[2]], max_condition=2.0).slices[0]
    assert not nothing.feasible.any() and nothing.area == 0.0 and nothing.extent() is None


def test_default_slices_and_summary(thesis: Robot) -> None:
    workspace = thesis.workspace(resolution=0.02)
    heights = [piece.z for piece in workspace.slices]
    np.testing.assert_allclose(
        heights, thesis.home[2] + np.array([-0.02, -0.01, 0.0, 0.01, 0.02]), atol=1e-15
    )
    assert all(piece.area > 0 for piece in workspace.slices)
    summary = workspace.summary()
    json.dumps(summary)
    assert summary["max_condition"] is None and len(summary["slices"]) == 5
    home_slice = summary["slices"][2]
    assert home_slice["z_mm"] == pytest.approx(118.5)
    assert home_slice["feasible_area_mm2"] == pytest.approx(workspace.slices[2].area * 1e6)
    assert home_slice["best_condition"] == pytest.approx(thesis.condition_number(thesis.home), rel=1e-12)


@pytest.mark.parametrize(
    ("options", "text"),
    [
        ({"resolution": 0.0}, "resolution"),
        ({"resolution": -0.01}, "resolution"),
        ({"resolution": float("nan")}, "resolution"),
        ({"resolution": float("inf")}, "resolution"),
        ({"x_range": (0.05, -0.05)}, "x_range: expected \\(min, max\\) with min < max"),
        ({"x_range": (0.0, 0.0)}, "x_range"),
        ({"y_range": (0.0, 0.1, 0.2)}, "y_range"),
        ({"y_range": (0.0, float("nan"))}, "y_range"),
        ({"x_range": (0.0, 0.005)}, "x_range: 1 grid points"),
        ({"x_range": (-1.0, 1.0), "resolution": 1e-4}, "x_range: 20001 grid points"),
        ({"z_values": []}, "z_values"),
        ({"z_values": [0.1, float("nan")]}, "z_values"),
        ({"z_values": [[0.1, 0.11]]}, "z_values"),
        ({"orientation": (0.0, 0.0)}, "orientation"),
        ({"orientation": "abc"}, "orientation"),
    ],
)
def test_bad_arguments_raise_invalid_input(thesis: Robot, options: dict, text: str) -> None:
    arguments = {"resolution": 0.02, **options}
    with pytest.raises(InvalidInputError, match=text):
        thesis.workspace(**arguments)


@pytest.mark.parametrize(
    "options",
    [
        {"x_range": ("a", "b")},
        {"x_range": None},
        {"z_values": "abc"},
        {"max_condition": float("nan")},
        {"min_margin": float("nan")},
    ],
)
def test_unvalidated_arguments_raise_invalid_input(thesis: Robot, options: dict) -> None:
    with pytest.raises(InvalidInputError):
        thesis.workspace(resolution=0.02, **options)
