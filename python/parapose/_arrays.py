"""Input coercion shared by the public API: shapes, dtypes, finiteness, with typed errors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidInputError

__all__ = ["MAX_ABS_VALUE", "as_rows", "as_vector", "nonfinite_rows"]

MAX_ABS_VALUE = 1e6
"""Largest magnitude of a pose or angle component (m, rad) or of a rate (m/s, rad/s): a finite value
beyond it is out of range (no robot's pose is 1000 km away), refused as such rather than overflowing
to infinity inside the kinematics and reported as NaN."""


def as_rows(values: Any, columns: int, name: str) -> tuple[NDArray[np.float64], bool]:
    """Coerce ``values`` to a C-contiguous float64 array of shape ``(N, columns)``.

    Parameters
    ----------
    values : array_like, shape (columns,) or (N, columns)
        A single row or a batch of rows.
    columns : int
        The required row length.
    name : str
        The argument's name, for error messages.

    Returns
    -------
    rows : ndarray, shape (N, columns)
        The rows (a 1-D input becomes one row).
    single : bool
        True when the input was a single row (callers return a 1-D result then).

    Raises
    ------
    InvalidInputError
        When the values are not real numbers or the shape is neither ``(columns,)`` nor
        ``(N, columns)`` with ``N >= 1``; ``out_of_range`` for a finite value beyond
        :data:`MAX_ABS_VALUE` in magnitude.
    """
    if type(values) is np.ndarray and values.dtype == np.float64 and values.flags.c_contiguous:
        # Fast path for what the API itself passes around: no copy, no conversion.
        if values.ndim == 2 and values.shape[1] == columns and values.shape[0] > 0:
            return _in_range(values, name), False
        if values.shape == (columns,):
            return _in_range(values.reshape(1, columns), name), True
    try:
        array = np.asarray(values)
    except (ValueError, TypeError) as error:
        raise InvalidInputError(
            f"{name}: cannot be read as an array of numbers ({error}); "
            f"pass a (N, {columns}) array or a list of rows of {columns} numbers"
        ) from None
    if array.dtype.kind not in "iuf":
        raise InvalidInputError(
            f"{name}: expected real numbers, got an array of dtype {array.dtype}; "
            f"pass floats (SI units: m and rad)"
        )
    single = array.ndim == 1
    if single:
        array = array.reshape(1, -1)
    if array.ndim != 2 or array.shape[1] != columns or array.shape[0] == 0:
        raise InvalidInputError(
            f"{name}: expected shape ({columns},) or (N, {columns}) with N >= 1, got {np.shape(values)}"
        )
    return _in_range(np.ascontiguousarray(array, dtype=np.float64), name), single


def _in_range(rows: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    """``rows``, once no finite value's magnitude exceeds :data:`MAX_ABS_VALUE` (NaN and infinities
    pass: the callers report them as such, per sample)."""
    huge = np.abs(rows) > MAX_ABS_VALUE
    huge &= np.isfinite(rows)
    if huge.any():
        sample, column = (int(index[0]) for index in np.nonzero(huge))
        where = f"sample {sample}, " if rows.shape[0] > 1 else ""
        raise InvalidInputError(
            f"{name}: {where}component {column} (0-based) is {rows[sample, column]:g}, out of range: "
            f"values are m and rad (m/s, rad/s for rates), at most {MAX_ABS_VALUE:g} in magnitude",
            code="out_of_range",
        )
    return rows


def as_vector(values: Any, length: int, name: str) -> NDArray[np.float64]:
    """Coerce ``values`` to a finite float64 vector of shape ``(length,)``.

    Raises
    ------
    InvalidInputError
        On a wrong shape or dtype, a NaN/infinite entry, or ``out_of_range`` (see :func:`as_rows`).
    """
    rows, single = as_rows(values, length, name)
    if not single:
        raise InvalidInputError(f"{name}: expected shape ({length},), got {np.shape(values)}")
    vector = rows[0]
    # For a handful of values plain Python is cheaper than a NumPy ufunc call.
    if not all(map(math.isfinite, vector.tolist())):
        raise InvalidInputError(f"{name}: contains NaN or infinite values: {vector.tolist()}")
    return vector


def nonfinite_rows(rows: NDArray[np.float64]) -> NDArray[np.intp]:
    """Indices of the rows that contain a NaN or infinite value."""
    return np.flatnonzero(~np.isfinite(rows).all(axis=1))
