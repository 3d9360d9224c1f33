"""Pose and joint-angle CSV files: a header that names every column with its unit, SI inside.

File format
-----------
Lines starting with ``#`` (and blank lines) are comments. The first other line is the header; every
following line is one sample. Each header cell is ``<quantity>_<unit>``:

- ``t_s`` (optional): sample time, s, strictly increasing;
- pose files: ``x``, ``y``, ``z`` in ``mm`` or ``m`` and ``alpha``, ``beta``, ``gamma`` in ``deg`` or
  ``rad`` (``R = Rz(gamma) Ry(beta) Rx(alpha)``), e.g. ``t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg``;
- joint-angle files: ``theta1`` … ``theta6`` in ``deg`` or ``rad``;
- strut files (a 6-UPS robot's joint values): ``q1`` … ``q6`` in ``mm`` or ``m``.

Columns may come in any order; columns of other quantities (e.g. the angles in a file read as
poses) are ignored. Every value read must be a finite number. Reading converts to SI (m, rad, s);
writing converts from SI to the units asked for.

Every problem is an :class:`~parapose.errors.InvalidInputError` naming the file, the line and what to
change.

Examples
--------
>>> from parapose.files.posecsv import read_pose_csv, write_pose_csv
>>> write_pose_csv("poses.csv", poses, times_s=times)          # doctest: +SKIP
>>> times, poses = read_pose_csv("poses.csv")                   # doctest: +SKIP
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError
from .csv import Fail, Row, check_time_step, check_width, number_cell, read_rows
from .units import UNITS_OF, Unit

__all__ = [
    "joint_columns",
    "read_angle_csv",
    "read_joint_csv",
    "read_pose_csv",
    "read_strut_csv",
    "write_angle_csv",
    "write_pose_csv",
    "write_strut_csv",
]


_TIME = "t"
_NUMBER_FORMAT = "{:.15g}"
"""15 significant digits: exact for every decimal a person writes, within 1e-15 relative otherwise."""


@dataclass(frozen=True)
class _Schema:
    """The six quantities a file of one kind holds, in order, with their kind (length or angle)."""

    what: str
    """What one row is, for messages: "pose" or "joint angles"."""
    quantities: tuple[tuple[str, str], ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.quantities)

    def kind(self, name: str) -> str:
        return "time" if name == _TIME else dict(self.quantities)[name]

    def example_header(self, length_unit: str = "mm", angle_unit: str = "deg") -> str:
        unit = {"length": length_unit, "angle": angle_unit}
        return ",".join(["t_s", *(f"{name}_{unit[kind]}" for name, kind in self.quantities)])


_POSE = _Schema(
    "pose",
    (
        ("x", "length"),
        ("y", "length"),
        ("z", "length"),
        ("alpha", "angle"),
        ("beta", "angle"),
        ("gamma", "angle"),
    ),
)
_ANGLES = _Schema("joint angles", tuple((f"theta{leg}", "angle") for leg in range(1, 7)))
_STRUTS = _Schema("strut readings", tuple((f"q{leg}", "length") for leg in range(1, 7)))


@dataclass(frozen=True)
class _Column:
    """A header cell understood: which quantity, at which position, in which unit."""

    name: str
    index: int
    unit: Unit


def _error(path: str | os.PathLike[str], line: int | None, problem: str) -> InvalidInputError:
    where = f"{os.fspath(path)}" + ("" if line is None else f", line {line}")
    return InvalidInputError(f"{where}: {problem}")


def _fail(path: str | os.PathLike[str]) -> Fail:
    """:func:`_error` for the readers of :mod:`parapose.files.csv` (their codes: ``invalid_input``)."""
    return lambda _code, line, problem: _error(path, line, problem)


def _parse_header(
    path: str | os.PathLike[str], line: int, cells: Sequence[str], schema: _Schema
) -> tuple[list[_Column], _Column | None]:
    """Map the header cells to the schema's six columns (in schema order) and the optional time column."""
    wanted = {*schema.names, _TIME}
    found: dict[str, _Column] = {}
    for index, cell in enumerate(cells):
        name, _, unit = cell.rpartition("_")
        if cell in wanted:
            choices = " or ".join(f"{cell}_{u}" for u in UNITS_OF[schema.kind(cell)])
            raise _error(path, line, f"column {cell!r} has no unit; name it {choices}")
        if name not in wanted:
            continue
        units = UNITS_OF[schema.kind(name)]
        if unit not in units:
            raise _error(
                path,
                line,
                f"column {cell!r}: unknown unit {unit!r}; use " + " or ".join(f"{name}_{u}" for u in units),
            )
        if name in found:
            raise _error(path, line, f"column {name!r} appears twice; keep one")
        found[name] = _Column(name, index, units[unit])
    missing = [name for name in schema.names if name not in found]
    if missing:
        raise _error(
            path,
            line,
            f"missing {schema.what} column(s) {', '.join(missing)}; the header must name every column with "
            f"its unit, e.g. {schema.example_header()} (t_s optional)",
        )
    return [found[name] for name in schema.names], found.get(_TIME)


def _parse_cell(path: str | os.PathLike[str], row: Row, column: _Column) -> float:
    """The finite number in ``column`` of a row, in the file's unit."""
    text = row.cells[column.index]
    return number_cell(text, f"column {column.name}: {text!r}", row.line, _fail(path))


def _read(
    path: str | os.PathLike[str], schema: _Schema
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64]]:
    rows = read_rows(path, _fail(path))
    if not rows:
        raise _error(
            path,
            None,
            f"the file is empty; it needs a header such as {schema.example_header()} and data rows",
        )
    header, data = rows[0], rows[1:]
    columns, time_column = _parse_header(path, header.line, header.cells, schema)
    if not data:
        raise _error(path, header.line, "the header is not followed by any data row; add one row per sample")
    values = np.empty((len(data), len(columns)), dtype=np.float64)
    times: list[float] = []
    for index, row in enumerate(data):
        check_width(row, len(header.cells), _fail(path))
        values[index] = [_parse_cell(path, row, column) for column in columns]
        if time_column is not None:
            times.append(_parse_cell(path, row, time_column))
            if index:
                check_time_step(times[index - 1], times[index], row.line, _fail(path))
    for index, column in enumerate(columns):
        values[:, index] = column.unit.to_si(values[:, index])
    return (None if time_column is None else np.array(times, dtype=np.float64)), values


def _write(
    path: str | os.PathLike[str],
    schema: _Schema,
    values_si: ArrayLike,
    times_s: ArrayLike | None,
    units: Mapping[str, str],
    extra_columns: Mapping[str, ArrayLike] | None,
) -> Path:
    values = np.asarray(values_si, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != len(schema.quantities):
        raise InvalidInputError(f"{schema.what}: expected shape (N, 6), got {values.shape}")
    converted: list[NDArray[np.float64]] = []
    header = [] if times_s is None else ["t_s"]
    for index, (name, kind) in enumerate(schema.quantities):
        unit = units[kind]
        if unit not in UNITS_OF[kind]:
            raise InvalidInputError(f"{kind} unit {unit!r} unknown; use {' or '.join(UNITS_OF[kind])}")
        converted.append(UNITS_OF[kind][unit].from_si(values[:, index]))
        header.append(f"{name}_{unit}")
    table = [np.column_stack(converted)]
    if times_s is not None:
        table.insert(0, np.asarray(times_s, dtype=np.float64).reshape(-1, 1))
    for name, column in (extra_columns or {}).items():
        header.append(name)
        table.append(np.asarray(column, dtype=np.float64).reshape(-1, 1))
    if any(part.shape[0] != values.shape[0] for part in table):
        raise InvalidInputError(
            f"{schema.what}: times and extra columns need one value per row ({values.shape[0]})"
        )
    out = Path(path)
    lines = [",".join(header)]
    lines.extend(",".join(_NUMBER_FORMAT.format(v) for v in row) for row in np.hstack(table))
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


def read_pose_csv(
    path: str | os.PathLike[str], prefix: str = ""
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64]]:
    """Read a pose CSV file.

    Parameters
    ----------
    path : path-like
        The file (format in the module docstring).
    prefix : str
        Read the columns ``<prefix>x_mm`` … instead of ``x_mm`` … (e.g. ``"true_"`` for the true
        poses a calibration data file may carry beside the measured ones).

    Returns
    -------
    times_s : ndarray, shape (N,), or None
        Sample times, s, when the file has a ``t_s`` column.
    poses : ndarray, shape (N, 6)
        Poses ``(x, y, z, alpha, beta, gamma)``, m and rad.

    Raises
    ------
    InvalidInputError
        With the file, the line and what to fix.
    """
    if not prefix:
        return _read(path, _POSE)
    prefixed = _Schema(f"{prefix}pose", tuple((prefix + name, kind) for name, kind in _POSE.quantities))
    return _read(path, prefixed)


def read_angle_csv(path: str | os.PathLike[str]) -> tuple[NDArray[np.float64] | None, NDArray[np.float64]]:
    """Read a joint-angle CSV file (``theta1`` … ``theta6``).

    Returns ``(times_s or None, angles)``, angles of shape (N, 6) in rad; see :func:`read_pose_csv`.
    """
    return _read(path, _ANGLES)


def read_strut_csv(path: str | os.PathLike[str]) -> tuple[NDArray[np.float64] | None, NDArray[np.float64]]:
    """Read a strut CSV file (``q1`` … ``q6``, a 6-UPS robot's joint values).

    Returns ``(times_s or None, struts)``, struts of shape (N, 6) in m; see :func:`read_pose_csv`.
    """
    return _read(path, _STRUTS)


def read_joint_csv(
    path: str | os.PathLike[str],
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64], str]:
    """Read the joint values of either robot kind: strut readings when the header names ``q1``
    (``q1_mm`` … ``q6_mm``), else crank angles (``theta1`` … ``theta6``).

    Returns ``(times_s or None, joints (N, 6), unit)``: ``unit`` is ``"m"`` for struts, ``"rad"``
    for angles (the joints in that SI unit); the errors of :func:`read_angle_csv`, which names the
    angle columns (the 6-RSS default) when neither is there.
    """
    rows = read_rows(path, _fail(path))
    struts = bool(rows) and any(cell.rpartition("_")[0] == "q1" for cell in rows[0].cells)
    times, joints = _read(path, _STRUTS if struts else _ANGLES)
    return times, joints, "m" if struts else "rad"


def joint_columns(joints_si: ArrayLike, unit: str, prefix: str = "") -> dict[str, NDArray[np.float64]]:
    """Extra CSV columns of joint values (N, 6) in file units: ``theta1_deg`` … for ``unit`` ``"rad"``,
    ``q1_mm`` … for ``"m"`` (struts); ``prefix`` before each name."""
    joints = np.asarray(joints_si, dtype=np.float64)
    if unit == "m":
        return {f"{prefix}q{leg + 1}_mm": joints[:, leg] * 1e3 for leg in range(6)}
    return {f"{prefix}theta{leg + 1}_deg": np.degrees(joints[:, leg]) for leg in range(6)}


def write_pose_csv(
    path: str | os.PathLike[str],
    poses_si: ArrayLike,
    times_s: ArrayLike | None = None,
    angle_unit: str = "deg",
    length_unit: str = "mm",
    *,
    extra_columns: Mapping[str, ArrayLike] | None = None,
) -> Path:
    """Write poses to a CSV file.

    Parameters
    ----------
    path : path-like
        The file to (over)write.
    poses_si : array_like, shape (N, 6)
        Poses, m and rad.
    times_s : array_like, shape (N,), optional
        Sample times, s, written as the first column ``t_s``.
    angle_unit : {"deg", "rad"}
        Unit of the alpha, beta, gamma columns.
    length_unit : {"mm", "m"}
        Unit of the x, y, z columns.
    extra_columns : mapping of str to array_like (N,), optional
        Further numeric columns appended after the pose, header cell = the key (readers ignore them).

    Returns
    -------
    Path
        The file written.
    """
    units = {"length": length_unit, "angle": angle_unit}
    return _write(path, _POSE, poses_si, times_s, units, extra_columns)


def write_angle_csv(
    path: str | os.PathLike[str],
    angles_si: ArrayLike,
    times_s: ArrayLike | None = None,
    angle_unit: str = "deg",
    *,
    extra_columns: Mapping[str, ArrayLike] | None = None,
) -> Path:
    """Write joint angles (N, 6) rad to a CSV file; see :func:`write_pose_csv` for the other arguments."""
    return _write(path, _ANGLES, angles_si, times_s, {"angle": angle_unit}, extra_columns)


def write_strut_csv(
    path: str | os.PathLike[str],
    struts_si: ArrayLike,
    times_s: ArrayLike | None = None,
    length_unit: str = "mm",
    *,
    extra_columns: Mapping[str, ArrayLike] | None = None,
) -> Path:
    """Write strut readings (N, 6) m to a CSV file; see :func:`write_pose_csv` for the other arguments."""
    return _write(path, _STRUTS, struts_si, times_s, {"length": length_unit}, extra_columns)
