"""CSV files with the unit in every header cell: rows with their line numbers, number cells, time.

A file is read into :class:`Row` objects: blank lines, lines starting with ``#`` and rows of empty
cells are skipped, the others keep their 1-based line number so every refusal can name it. A reader
gives ``fail(code, line, problem)``, which builds its own error (the pose and angle files raise
:class:`~parapose.errors.InvalidInputError` naming ``"<file>, line <n>: "``, the experiment files
:class:`~parapose.errors.ExperimentFileError` naming ``"<file>:<n>: "``); the codes are stable:
``file_not_found``, ``unreadable``, ``wrong_length``, ``not_a_number``, ``non_finite``,
``duplicated_time``, ``non_monotonic_time``. Header cells are ``<quantity>_<unit>`` with the units
of :data:`parapose.files.units.UNITS_OF`.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Fail", "Row", "check_time_step", "check_width", "number_cell", "read_rows"]

Fail = Callable[[str, "int | None", str], Exception]
"""``fail(code, line, problem)``: the reader's refusal (``line`` 1-based, None: the whole file)."""


@dataclass(frozen=True)
class Row:
    """One row of a CSV file that is neither blank nor a comment.

    Attributes
    ----------
    line : int
        Its 1-based line number in the file.
    cells : tuple of str
        Its cells, surrounding spaces stripped.
    """

    line: int
    cells: tuple[str, ...]


def read_rows(path: str | os.PathLike[str], fail: Fail, *, missing_code: str = "file_not_found") -> list[Row]:
    """The rows of the UTF-8 CSV file at ``path`` (a byte-order mark is ignored).

    Raises ``fail(missing_code, None, ...)`` for a missing file (the experiment files keep their
    ``unreadable``) and ``fail("unreadable", None, ...)`` for a directory, no permission or bad UTF-8.
    """
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise fail(missing_code, None, "file not found; check the path") from None
    except (OSError, UnicodeDecodeError) as error:
        raise fail("unreadable", None, f"cannot read the file ({error}); give a UTF-8 CSV file") from None
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = tuple(cell.strip() for cell in next(csv.reader([stripped])))
        if any(cells):
            rows.append(Row(number, cells))
    return rows


def check_width(row: Row, columns: int, fail: Fail) -> None:
    """Refuse (``wrong_length``) a row without exactly one value per header column."""
    if len(row.cells) != columns:
        raise fail(
            "wrong_length", row.line, f"{len(row.cells)} values but the header names {columns} columns"
        )


def number_cell(text: str, label: str, line: int, fail: Fail) -> float:
    """The finite number in a cell; ``label`` names the cell in messages (``"column y: 'abc'"``).

    Raises ``fail("not_a_number", ...)`` or ``fail("non_finite", ...)``.
    """
    try:
        value = float(text)
    except ValueError:
        raise fail("not_a_number", line, f"{label} is not a number") from None
    if not math.isfinite(value):
        raise fail("non_finite", line, f"{label} is not finite; give a finite number (or drop the sample)")
    return value


def check_time_step(previous_s: float, time_s: float, line: int, fail: Fail) -> None:
    """Refuse a sample time ``t_s`` that does not increase: ``duplicated_time`` when it repeats the
    previous row's, ``non_monotonic_time`` when it is before it."""
    if time_s == previous_s:
        raise fail(
            "duplicated_time",
            line,
            f"time {time_s:g} s repeats the previous row's (t_s = {time_s:g} does not increase); sample "
            "times must strictly increase",
        )
    if time_s < previous_s:
        raise fail(
            "non_monotonic_time",
            line,
            f"time {time_s:g} s is before the previous row's {previous_s:g} s (t_s = {time_s:g} does not "
            "increase); sample times must strictly increase: sort by time",
        )
