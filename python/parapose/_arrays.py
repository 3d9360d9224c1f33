"""Input coercion shared by the public API: shapes, dtypes, finiteness, with typed errors."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidInputError

__all__ = ["as_rows", "as_vector", "nonfinite_rows"]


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
        ``(N, columns)`` with ``N >= 1``.
    """
    array = np.asarray(values)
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
    return np.ascontiguousarray(array, dtype=np.float64), single


def as_vector(values: Any, length: int, name: str) -> NDArray[np.float64]:
    """Coerce ``values`` to a finite float64 vector of shape ``(length,)``.

    Raises
    ------
    InvalidInputError
        On a wrong shape or dtype, or a NaN/infinite entry.
    """
    rows, single = as_rows(values, length, name)
    if not single:
        raise InvalidInputError(f"{name}: expected shape ({length},), got {np.shape(values)}")
    vector = rows[0]
    if not np.all(np.isfinite(vector)):
        raise InvalidInputError(f"{name}: contains NaN or infinite values: {vector.tolist()}")
    return vector


def nonfinite_rows(rows: NDArray[np.float64]) -> NDArray[np.intp]:
    """Indices of the rows that contain a NaN or infinite value."""
    return np.flatnonzero(~np.isfinite(rows).all(axis=1))
