"""The tables of a robot file, for every robot kind: where a value sits (for messages), how a key's
value is read to SI and written back (:class:`Codec`), and the table readers that refuse unknown,
missing and mistyped keys with a :class:`~parapose.errors.RobotConfigError` naming the key.

:mod:`.robot_file` (6-RSS) and :mod:`.ups_file` (6-UPS) build their schemas from these.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from ..errors import RobotConfigError
from ..files.tables import Fail, describe, read_number, read_numbers, suggest_key, unit_of_key
from ..files.units import DEG, MM, Unit

__all__ = [
    "LEG_KEYS_BY_KIND",
    "POSE_CODECS",
    "ROBOT_CODECS",
    "ROBOT_KINDS",
    "TOP_KEYS",
    "Codec",
    "Kind",
    "LegKey",
    "Numbers",
    "Text",
    "Where",
    "expect_table",
    "file_refusal",
    "missing_key",
    "pose_table",
    "read_leg_values",
    "read_pose",
    "read_table",
    "reject_unknown",
    "require",
]


# --- where a value sits in the file, for error messages ------------------------------------------


@dataclass(frozen=True)
class Where:
    """The position of a value in a robot file: its source, dotted path and (0-based) leg."""

    source: str
    path: str = ""
    leg: int | None = None

    def key(self, name: str) -> Where:
        """Return the position of key ``name`` inside this table."""
        return Where(self.source, f"{self.path}.{name}" if self.path else name, self.leg)

    def leg_item(self, index: int) -> Where:
        """Return the position of the ``index``-th (0-based) table of this array (``legs``)."""
        return Where(self.source, f"{self.path}[{index}]", index)

    def label(self) -> str:
        """Return the path as shown in messages, with the 1-based leg number for people counting 1..6."""
        text = self.path or "robot file"
        return text if self.leg is None else f"{text} (leg {self.leg + 1})"

    def error(self, code: str, problem: str, *, field: str | None = None) -> RobotConfigError:
        """Build a :class:`RobotConfigError` about this position (or about ``field`` inside it)."""
        return RobotConfigError(
            f"{self.label()}: {problem}", field=field or self.path or None, source=self.source, code=code
        )

    def fail(self) -> Fail:
        """:meth:`error` as ``fail(code, problem)``, for the number readers of :mod:`parapose.files`."""
        return lambda code, problem: self.error(code, problem)


# --- values: reading from the file (to SI) and writing back ---------------------------------------


class Codec(Protocol):
    """How one key's value is checked and converted to SI, and written back to file units."""

    def read(self, value: object, where: Where) -> Any:
        """Check ``value`` as found in the file and convert it to SI."""

    def write(self, value: Any) -> Any:
        """Convert an SI value back to the TOML value of the file."""


@dataclass(frozen=True)
class Numbers:
    """A number (``length=None``) or an array of ``length`` numbers in one unit."""

    unit: Unit
    length: int | None = None

    def read(self, value: object, where: Where) -> float | tuple[float, ...]:
        """Check a finite number (or array of them) and convert it to SI."""
        if self.length is None:
            return read_number(value, self.unit, where.fail())
        return read_numbers(value, self.length, self.unit, where.fail())

    def write(self, value: float | tuple[float, ...]) -> float | list[float]:
        """Convert an SI number (or tuple) back to file units."""
        if isinstance(value, tuple):
            return [self.unit.from_si(float(item)) for item in value]
        return self.unit.from_si(float(value))


@dataclass(frozen=True)
class Text:
    """A string."""

    def read(self, value: object, where: Where) -> str:
        """Check that ``value`` is a string."""
        if not isinstance(value, str):
            raise where.error(
                "wrong_type", f'expected a string, got {describe(value)}; write it in quotes, e.g. "text"'
            )
        return value

    def write(self, value: str) -> str:
        """Return the string as it is."""
        return value


POSE_CODECS: dict[str, Codec] = {"position_mm": Numbers(MM, 3), "orientation_deg": Numbers(DEG, 3)}
"""The keys of a ``[home]`` or ``[tool]`` table."""


ROBOT_KINDS = ("rss", "ups")
"""The robot kinds of ``[robot] kind``: ``"rss"`` (cranks, the default) and ``"ups"`` (struts)."""

LEG_KEYS_BY_KIND: dict[str, tuple[str, ...]] = {
    "rss": (
        "base_joint_mm",
        "platform_joint_mm",
        "theta0_deg",
        "crank_axis",
        "crank_reference",
        "l_z_mm",
        "l_bt_mm",
        "l_at_mm",
        "joint_limits_deg",
        "ik_branch",
    ),
    "ups": (
        "base_joint_mm",
        "platform_joint_mm",
        "strut_offset_mm",
        "stroke_mm",
        "base_cone_limit_deg",
        "platform_cone_limit_deg",
        "base_neutral_axis",
        "platform_neutral_axis",
    ),
}
"""The per-leg keys of each kind (each kind's schema is these, in this order; a test checks)."""


@dataclass(frozen=True)
class Kind:
    """``[robot] kind``: one of :data:`ROBOT_KINDS`."""

    def read(self, value: object, where: Where) -> str:
        """Check the kind name."""
        if value not in ROBOT_KINDS:
            choices = ", ".join(f'"{name}"' for name in ROBOT_KINDS)
            raise where.error(
                "bad_kind", f'unknown robot kind {value!r}; use one of {choices} (default "rss")'
            )
        return str(value)

    def write(self, value: str) -> str:
        """Return the kind name."""
        return value


ROBOT_CODECS: dict[str, Codec] = {"name": Text(), "kind": Kind(), "description": Text()}
"""The keys of the ``[robot]`` table, every kind."""

TOP_KEYS = ("robot", "home", "tool", "defaults", "legs")
"""The top-level tables of a robot file, every kind."""


# --- tables ----------------------------------------------------------------------------------------


def expect_table(value: object, where: Where) -> dict[str, Any]:
    """Return ``value`` if it is a TOML table, else raise ``wrong_type``."""
    if not isinstance(value, dict):
        header = "[[legs]]" if where.leg is not None else f"[{where.path}]"
        raise where.error(
            "wrong_type", f"expected a table, got {describe(value)}; write it as a {header} table"
        )
    return value


def reject_unknown(
    table: Mapping[str, object], where: Where, allowed: Collection[str], other_kind: str | None = None
) -> None:
    """Raise ``unknown_key`` for the first key of ``table`` that is not in ``allowed``, or
    ``other_kind_key`` when it is a per-leg key of the robot kind ``other_kind`` (a file mixing kinds)."""
    for key in table:
        if key not in allowed:
            if other_kind is not None and key in LEG_KEYS_BY_KIND[other_kind]:
                raise where.error(
                    "other_kind_key",
                    f"'{key}' is a key of kind = \"{other_kind}\" robots, not of this file's kind; "
                    f"a leg of this kind has: {', '.join(allowed)}",
                    field=where.key(key).path,
                )
            hint = suggest_key(key, allowed) or f"; remove it, or use one of: {', '.join(allowed)}"
            raise where.error("unknown_key", f"unknown key '{key}'{hint}", field=where.key(key).path)


def read_table(
    value: object, where: Where, codecs: Mapping[str, Codec], other_kind: str | None = None
) -> dict[str, Any]:
    """Check a table against ``codecs`` and return its keys' SI values (only the keys present);
    ``other_kind``: the robot kind whose per-leg keys are refused as such (see :func:`reject_unknown`)."""
    table = expect_table(value, where)
    reject_unknown(table, where, codecs, other_kind)
    return {key: codecs[key].read(item, where.key(key)) for key, item in table.items()}


def missing_key(where: Where, key: str, fix: str) -> RobotConfigError:
    """Build the ``missing_key`` error for ``key`` in the table at ``where``, saying how to ``fix`` it."""
    return where.error("missing_key", f"missing key '{key}'; {fix}", field=where.key(key).path)


def require(table: Mapping[str, Any], where: Where, key: str, fix: str) -> Any:
    """Return ``table[key]``, or raise ``missing_key`` saying how to ``fix`` it."""
    if key not in table:
        raise missing_key(where, key, fix)
    return table[key]


def read_pose(value: object, where: Where) -> tuple[float, ...]:
    """Read a ``[home]`` or ``[tool]`` table as ``(x, y, z, alpha, beta, gamma)``, m and rad."""
    pose = read_table(value, where, POSE_CODECS)
    position = require(pose, where, "position_mm", f"add position_mm = [x, y, z] to [{where.path}]")
    orientation = require(
        pose, where, "orientation_deg", f"add orientation_deg = [alpha, beta, gamma] to [{where.path}]"
    )
    return (*position, *orientation)


def file_refusal(source: str) -> Fail:
    """The refusal of the whole robot file ``source`` (it cannot be read, its TOML does not parse)."""
    return lambda code, message: RobotConfigError(message, source=source, code=code)


def pose_table(pose: tuple[float, ...]) -> dict[str, Any]:
    """Build a ``[home]``/``[tool]`` table in file units from an SI pose."""
    return {
        "position_mm": POSE_CODECS["position_mm"].write(pose[:3]),
        "orientation_deg": POSE_CODECS["orientation_deg"].write(pose[3:]),
    }


@dataclass(frozen=True)
class LegKey:
    """A per-leg key: the spec attribute it fills, its codec and its built-in fallback."""

    attr: str
    codec: Codec
    fallback: Any = None
    """SI value used when neither the leg nor ``[defaults]`` sets the key; ``None``: required."""
    optional: bool = False
    """True: an absent key is ``None`` (not an error)."""


def read_leg_values(
    value: object, where: Where, keys: Mapping[str, LegKey], defaults: Mapping[str, Any], other_kind: str
) -> dict[str, Any]:
    """Read one ``[[legs]]`` table against ``keys``: its values by spec attribute, unset keys from
    ``defaults`` and then the built-in fallbacks; a required key set nowhere is ``missing_key``."""
    own = read_table(value, where, {key: leg_key.codec for key, leg_key in keys.items()}, other_kind)
    resolved = {}
    for key, leg_key in keys.items():
        resolved[leg_key.attr] = own.get(key, defaults.get(key, leg_key.fallback))
        if resolved[leg_key.attr] is None and not leg_key.optional:
            unit = unit_of_key(key).phrase
            raise missing_key(
                where, key, f"set it in this [[legs]] table, or once for all legs in [defaults] ({unit})"
            )
    return resolved
