"""TOML documents read key by key: units, ranges, stable codes, did-you-mean and locations.

:func:`read_text` and :func:`parse_toml` turn a file into a document (``file_not_found``,
``unreadable``, ``toml_syntax`` with tomllib's line and column); :class:`Table` reads a table of it
with typed getters that convert file units to SI and check ranges, and :meth:`Table.finish` refuses
any key no getter read, suggesting the closest known one. Every refusal is an instance of the
reader's error class (a :class:`~parapose.errors.FileError`; the scenario, run and controller files
raise :class:`~parapose.errors.ScenarioError`) with a stable ``code``, the ``field`` as written in
the file (``"feedback.latency_ms"``, ``"disturbances[1].time_s"``) and a message that starts with
that location and says what to change.
"""

from __future__ import annotations

import difflib
import math
import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from ..errors import FileError
from ..ranges import Range
from .units import ONE, UNITS_OF, Unit, stem

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib  # type: ignore[import-not-found, unused-ignore]

__all__ = [
    "REQUIRED",
    "Fail",
    "Table",
    "check_number",
    "count",
    "describe",
    "did_you_mean",
    "looks_like_path",
    "parse_toml",
    "read_number",
    "read_numbers",
    "read_text",
    "suggest_key",
    "unit_of_key",
]

REQUIRED: Any = object()
"""The ``default`` of a :class:`Table` getter for a key that must be given."""

Fail = Callable[[str, str], Exception]
"""``fail(code, message)``: the reader's refusal about a whole file (its source already in it)."""


def count(number: int, noun: str) -> str:
    """``number`` with ``noun`` in the singular or plural ("1 value", "2 values")."""
    return f"{number} {noun}" if number == 1 else f"{number} {noun}s"


def describe(value: object) -> str:
    """A TOML value's type for messages, spelled as in TOML: "a boolean (true)", "an array of 2 values"."""
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, list):
        return f"an array of {count(len(value), 'value')}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, int):
        return f"an integer ({value!r})"
    if isinstance(value, float):
        return f"a number ({value!r})"
    return f"a value of type {type(value).__name__} ({value!r})"


def did_you_mean(word: str, allowed: Iterable[str], cutoff: float = 0.6) -> str:
    """``"; did you mean 'x'?"`` for the allowed word closest to ``word`` (difflib), else ``""``."""
    close = difflib.get_close_matches(word, list(allowed), n=1, cutoff=cutoff)
    return f"; did you mean '{close[0]}'?" if close else ""


def suggest_key(key: str, allowed: Iterable[str], cutoff: float = 0.6) -> str:
    """Suggest as :func:`did_you_mean` does, but when ``key`` differs from an allowed key only by its
    unit suffix (``l_at_m`` for ``l_at_mm``), name that key and its unit."""
    allowed = list(allowed)
    same_stem = [name for name in allowed if stem(name) == stem(key)]
    if same_stem:
        return f"; did you mean '{same_stem[0]}'? ({unit_of_key(same_stem[0]).phrase})"
    return did_you_mean(key, allowed, cutoff)


def unit_of_key(key: str) -> Unit:
    """The unit a key's suffix announces (``_mm``, ``_deg`` …; none: dimensionless)."""
    suffix = key[len(stem(key)) + 1 :]
    return next((units[suffix] for units in UNITS_OF.values() if suffix in units), ONE)


def check_number(value: object, unit: Unit, fail: Fail, what: str = "value") -> float:
    """The finite number ``value`` (not a boolean) as a float in its file ``unit``; else
    ``fail(code, problem)`` (``wrong_type``, ``non_finite``) naming ``what`` ("value", "element 2")."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(
            "wrong_type",
            f"{what} must be a number, got {describe(value)}; write a plain number such as 1.5 "
            f"({unit.phrase})",
        )
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the doubles
        number = math.inf
    if not math.isfinite(number):
        raise fail(
            "non_finite", f"{what} is {number}, which is not finite; give a finite number ({unit.phrase})"
        )
    return number


def read_number(value: object, unit: Unit, fail: Fail, what: str = "value") -> float:
    """:func:`check_number` converted to SI."""
    return unit.to_si(check_number(value, unit, fail, what))


def read_numbers(value: object, length: int, unit: Unit, fail: Fail) -> tuple[float, ...]:
    """The array ``value`` of exactly ``length`` finite numbers in ``unit``, converted to SI;
    ``fail(code, problem)`` (``wrong_type``, ``wrong_length``, ``non_finite``)."""
    if not isinstance(value, list):
        raise fail(
            "wrong_type",
            f"expected an array of {length} numbers, got {describe(value)}; "
            f"write e.g. [{', '.join(['0.0'] * length)}] ({unit.phrase})",
        )
    if len(value) != length:
        raise fail(
            "wrong_length",
            f"has {count(len(value), 'value')}, needs exactly {length}; "
            f"give {length} numbers ({unit.phrase})",
        )
    return tuple(read_number(item, unit, fail, f"element {i}") for i, item in enumerate(value))


def read_text(
    path: str | os.PathLike[str],
    what: str,
    fail: Fail,
    *,
    hint: str = "",
    encoding: str = "utf-8",
    missing_code: str = "file_not_found",
) -> str:
    """The text of the ``what`` file at ``path`` (``"robot"``, ``"scenario"``, …).

    Raises ``fail("file_not_found", ...)`` (``hint`` appended to "check the path"; the actuator
    model files keep their ``missing_code`` ``unreadable``) or ``fail("unreadable", ...)`` for a
    directory, a file without permission or one that is not UTF-8.
    """
    try:
        return Path(path).read_text(encoding=encoding)
    except FileNotFoundError:
        raise fail(missing_code, f"{what} file not found; check the path{hint}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise fail(
            "unreadable", f"cannot read the {what} file ({error}); give a readable UTF-8 TOML file"
        ) from None


def parse_toml(text: str, fail: Fail) -> dict[str, Any]:
    """The TOML document of ``text``; a syntax error is ``fail("toml_syntax", ...)`` naming tomllib's
    line and column."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise fail(
            "toml_syntax", f"invalid TOML: {error}; fix the syntax there (see https://toml.io)"
        ) from None


class Table:
    """A TOML table read key by key: typed getters that name the field, :meth:`finish` refuses the rest.

    A getter returns its ``default`` unchanged (already SI) when the key is absent, and raises
    ``missing_key`` when the default is :data:`REQUIRED`.

    Parameters
    ----------
    value : object
        The parsed table (anything else is refused: ``wrong_type``, "write it as ``header``").
    path : str
        Its dotted path in the file (``""`` for the document's root).
    source : str
        The file, preset or ``"<string>"``, for messages.
    header : str
        How the table is written (``"[feedback]"``), for the refusal of a value that is not a table.
    error : type of FileError
        The reader's error class (its sub-tables refuse with it too).
    """

    def __init__(
        self,
        value: object,
        path: str,
        source: str,
        header: str,
        error: type[FileError],
    ) -> None:
        self.path, self.source, self.error_class = path, source, error
        if not isinstance(value, dict):
            raise self.error(
                "", "wrong_type", f"expected a table, got {describe(value)}; write it as {header}"
            )
        self._values: dict[str, Any] = value
        self._read: list[str] = []

    @classmethod
    def document(cls, text: str, source: str, error: type[FileError]) -> Table:
        """The root table of the TOML ``text`` (``toml_syntax`` naming line and column)."""
        document = parse_toml(text, lambda code, message: error(message, source=source, code=code))
        return cls(document, "", source, "", error)

    def field(self, key: str) -> str:
        """The dotted path of ``key`` in the file."""
        return f"{self.path}.{key}" if self.path and key else self.path or key

    def error(self, key: str, code: str, problem: str) -> FileError:
        """The refusal of ``key`` of this table (``""``: the table itself): ``"<field>: <problem>"``."""
        field = self.field(key)
        return self.error_class(
            f"{field or 'file'}: {problem}", field=field or None, source=self.source, code=code
        )

    def has(self, key: str) -> bool:
        """Whether the table sets ``key``."""
        return key in self._values

    def _get(self, key: str, default: Any, fix: str) -> tuple[bool, Any]:
        """``(present, value)``; ``missing_key`` when absent without a default."""
        self._read.append(key)
        if key in self._values:
            return True, self._values[key]
        if default is REQUIRED:
            unread = [name for name in self._values if name not in self._read]
            close = difflib.get_close_matches(key, unread, n=1, cutoff=0.5)
            found = f"; the table has '{close[0]}': did you mean '{key}'?" if close else ""
            raise self.error(key, "missing_key", "missing" + (f"; {fix}" if fix else "") + found)
        return False, default

    def text(self, key: str, default: Any = REQUIRED, choices: list[str] | None = None, fix: str = "") -> Any:
        """A string (one of ``choices`` when given)."""
        present, value = self._get(key, default, fix)
        if not present:
            return value
        if not isinstance(value, str):
            raise self.error(
                key, "wrong_type", f'expected a string, got {describe(value)}; write it in quotes: "..."'
            )
        if choices is not None and value not in choices:
            listed = ", ".join(f'"{choice}"' for choice in choices)
            raise self.error(
                key, "unknown_choice", f"{value!r} is not one of {listed}{did_you_mean(value, choices, 0.5)}"
            )
        return value

    def boolean(self, key: str, default: bool) -> bool:
        """``true`` or ``false``."""
        present, value = self._get(key, default, "")
        if present and not isinstance(value, bool):
            raise self.error(key, "wrong_type", f"expected true or false, got {describe(value)}")
        return bool(value)

    def integer(self, key: str, default: int, *, within: Range | None = None) -> int:
        """An integer in ``[0, 2**64)`` (a seed), or in ``within`` (a count)."""
        present, value = self._get(key, default, "")
        if present and (isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**64):
            raise self.error(key, "wrong_type", f"expected an integer in [0, 2**64), got {describe(value)}")
        if present and within is not None and not within.contains(value):
            raise self.error(
                key, "out_of_range", f"{value} is out of range; give an integer {within.describe()}"
            )
        return int(value)

    def _fail(self, key: str) -> Fail:
        """The refusal of ``key`` as ``fail(code, problem)``, for :func:`read_number` and its kin."""
        return lambda code, problem: self.error(key, code, problem)

    def number(
        self,
        key: str,
        unit: Unit,
        default: Any = REQUIRED,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
        within: Range | None = None,
        fix: str = "",
    ) -> float:
        """A finite number, range-checked in file units (``minimum``, ``maximum``, ``positive``) or
        against a sizing range of :mod:`parapose.ranges` (SI, ``within``), returned in SI."""
        present, value = self._get(key, default, fix)
        if not present:
            return float(value)
        number = check_number(value, unit, self._fail(key))
        with_unit = f" {unit.symbol}" if unit.symbol else ""
        if within is not None and not within.contains(unit.to_si(number)):
            limits = within.describe(1.0 / unit.to_si(1.0), unit.symbol)
            raise self.error(
                key, "out_of_range", f"{number:g}{with_unit} is out of range; give a value {limits}"
            )
        if (
            (positive and number <= 0)
            or (minimum is not None and number < minimum)
            or (maximum is not None and number > maximum)
        ):
            rules = ["> 0" if positive else "", "" if minimum is None else f">= {minimum:g}"]
            rules.append("" if maximum is None else f"<= {maximum:g}")
            rule = " and ".join(part for part in rules if part)
            raise self.error(
                key, "out_of_range", f"{number:g}{with_unit} is out of range; give {rule}{with_unit}"
            )
        return unit.to_si(number)

    def numbers(self, key: str, length: int, unit: Unit, default: Any = REQUIRED) -> tuple[float, ...]:
        """An array of exactly ``length`` finite numbers in file units, returned in SI."""
        present, value = self._get(key, default, "")
        return read_numbers(value, length, unit, self._fail(key)) if present else tuple(default)

    def table(self, key: str, required: bool = False) -> Table:
        """The sub-table ``[path.key]`` (an empty one when absent and not ``required``)."""
        header = f"[{self.field(key)}]"
        _, value = self._get(key, REQUIRED if required else {}, f"add a {header} table")
        return Table(value, self.field(key), self.source, header, self.error_class)

    def tables(self, key: str) -> list[Table]:
        """The array of tables ``[[path.key]]`` (empty when absent)."""
        _, value = self._get(key, [], "")
        header = f"[[{self.field(key)}]]"
        if not isinstance(value, list):
            raise self.error(
                key, "wrong_type", f"expected an array of tables, got {describe(value)}; write {header}"
            )
        return [
            Table(item, f"{self.field(key)}[{i}]", self.source, header, self.error_class)
            for i, item in enumerate(value)
        ]

    def raw(self) -> dict[str, Any]:
        """The whole table as parsed (for a consumer that checks its keys itself)."""
        self._read.extend(self._values)
        return dict(self._values)

    def finish(self, problem: str | None = None) -> None:
        """Refuse the first key no getter read (``unknown_key``: ``problem``, or the closest known key)."""
        for key in self._values:
            if key not in self._read:
                hint = suggest_key(key, self._read, 0.5) or f"; known keys: {', '.join(self._read)}"
                raise self.error(key, "unknown_key", problem or f"unknown key{hint}")

    def finished(self, value: Any) -> Any:
        """``value``, once this table has no unread key left (:meth:`finish`)."""
        self.finish()
        return value


def looks_like_path(text: str) -> bool:
    """Whether a name given in a file or on the command line is a file's path (``.toml``, a folder in
    it, or an existing file) rather than a preset name."""
    return text.endswith(".toml") or os.sep in text or "/" in text or Path(text).is_file()
