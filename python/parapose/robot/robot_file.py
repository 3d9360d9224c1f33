"""Robot description files (TOML): parsing, structural validation, presets and writing back.

A robot file gives lengths in mm and angles in degrees, with the unit in every key (``l_at_mm``,
``theta0_deg``); this module converts them once to SI (m, rad) and returns an immutable
:class:`RobotSpec`. The format is documented in ``docs/robot-file.md``.

Only the *structure* is checked here: TOML syntax, unknown and missing keys, types, vector lengths,
finite numbers, the number of legs and the IK branch names. Geometric checks (unit axes, orthogonal
reference directions, positive lengths, limit order, reachability of home) are done by the Rust core
when a :class:`RobotSpec` is turned into a model.

Every error is a :class:`~parapose.errors.RobotConfigError` with a stable ``code`` (``toml_syntax``,
``unknown_key``, ``missing_key``, ``wrong_type``, ``wrong_length``, ``non_finite``, ``leg_count``,
``bad_branch``, ``unknown_preset``, ``file_not_found``, ``unreadable``), the offending ``field`` as
written in the file (``"legs[2].l_at_mm"``, legs counted from 0) and a message that says what to change.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from importlib import resources
from typing import TYPE_CHECKING, Any, Protocol

import tomli_w

from ..errors import RobotConfigError
from ..files.tables import (
    Fail,
    describe,
    did_you_mean,
    parse_toml,
    read_number,
    read_numbers,
    read_text,
    suggest_key,
    unit_of_key,
)
from ..files.units import DEG, MM, ONE, Unit, stem

if TYPE_CHECKING:
    if sys.version_info >= (3, 11):
        from importlib.resources.abc import Traversable
    else:
        from importlib.abc import Traversable

__all__ = [
    "LEG_COUNT",
    "LegSpec",
    "RobotSpec",
    "load_preset",
    "load_robot_file",
    "parse_robot_toml",
    "preset_names",
    "spec_to_toml",
    "toml_key",
]

LEG_COUNT = 6
"""Number of ``[[legs]]`` tables a robot file must have."""


@dataclass(frozen=True)
class LegSpec:
    """One leg of a 6-RSS robot, SI units, structurally valid (geometry not yet checked).

    Attributes
    ----------
    base_joint_m : tuple of 3 float
        Centre ``B_i`` of the base revolute joint in the base frame, m.
    crank_axis : tuple of 3 float
        Crank rotation axis ``u_i`` in the base frame, dimensionless (unit length expected).
    crank_reference : tuple of 3 float
        Reference direction ``e1_i`` (perpendicular to ``u_i``) from which crank angles are measured.
    theta0_rad : float
        Crank direction at zero actuator angle, rad from ``e1_i`` about ``u_i``.
    l_z_m : float
        Offset of the crank plane along ``u_i``, m.
    l_bt_m : float
        Crank length ``|B_i T_i|``, m.
    l_at_m : float
        Coupler length ``|T_i A_i|``, m.
    platform_joint_m : tuple of 3 float
        Platform joint ``a_i`` in the platform frame, m.
    joint_limits_rad : tuple of 2 float
        Actuator angle limits ``(min, max)``, rad.
    ik_branch : int
        IK branch: ``+1`` plus, ``-1`` minus, ``0`` auto (the one closest to zero at home).
    """

    base_joint_m: tuple[float, float, float]
    crank_axis: tuple[float, float, float]
    crank_reference: tuple[float, float, float]
    theta0_rad: float
    l_z_m: float
    l_bt_m: float
    l_at_m: float
    platform_joint_m: tuple[float, float, float]
    joint_limits_rad: tuple[float, float]
    ik_branch: int


@dataclass(frozen=True)
class RobotSpec:
    """A robot description as read from a file or preset, SI units.

    Attributes
    ----------
    name : str
        Short name of the robot.
    description : str
        Free text (provenance of the numbers); ``""`` when the file gives none.
    legs : tuple of 6 LegSpec
        The legs, in order 1..6.
    home : tuple of 6 float
        Home pose ``(x, y, z, alpha, beta, gamma)``: m and rad, ``R = Rz(gamma) Ry(beta) Rx(alpha)``.
    tool : tuple of 6 float or None
        Tool frame relative to the platform frame, same units as ``home``; ``None`` when not given.
    source : str
        Where the description came from: a file path, ``"preset 'thesis'"`` or ``"<string>"``.
    """

    name: str
    description: str
    legs: tuple[LegSpec, ...]
    home: tuple[float, ...]
    tool: tuple[float, ...] | None
    source: str


# --- where a value sits in the file, for error messages ------------------------------------------


@dataclass(frozen=True)
class _Where:
    """The position of a value in a robot file: its source, dotted path and (0-based) leg."""

    source: str
    path: str = ""
    leg: int | None = None

    def key(self, name: str) -> _Where:
        """Return the position of key ``name`` inside this table."""
        return _Where(self.source, f"{self.path}.{name}" if self.path else name, self.leg)

    def leg_item(self, index: int) -> _Where:
        """Return the position of the ``index``-th (0-based) table of this array (``legs``)."""
        return _Where(self.source, f"{self.path}[{index}]", index)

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


class _Codec(Protocol):
    """How one key's value is checked and converted to SI, and written back to file units."""

    def read(self, value: object, where: _Where) -> Any:
        """Check ``value`` as found in the file and convert it to SI."""

    def write(self, value: Any) -> Any:
        """Convert an SI value back to the TOML value of the file."""


@dataclass(frozen=True)
class _Numbers:
    """A number (``length=None``) or an array of ``length`` numbers in one unit."""

    unit: Unit
    length: int | None = None

    def read(self, value: object, where: _Where) -> float | tuple[float, ...]:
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
class _Text:
    """A string."""

    def read(self, value: object, where: _Where) -> str:
        """Check that ``value`` is a string."""
        if not isinstance(value, str):
            raise where.error(
                "wrong_type", f'expected a string, got {describe(value)}; write it in quotes, e.g. "text"'
            )
        return value

    def write(self, value: str) -> str:
        """Return the string as it is."""
        return value


_BRANCHES = {"auto": 0, "plus": 1, "minus": -1}


@dataclass(frozen=True)
class _Branch:
    """The IK branch: ``"auto"``, ``"plus"`` or ``"minus"`` in the file; ``0``, ``+1``, ``-1`` in SI."""

    def read(self, value: object, where: _Where) -> int:
        """Map the branch name to ``0``, ``+1`` or ``-1``."""
        choices = ", ".join(f'"{name}"' for name in _BRANCHES)
        if not isinstance(value, str):
            raise where.error(
                "wrong_type", f"expected a string, got {describe(value)}; write one of {choices}"
            )
        if value not in _BRANCHES:
            raise where.error(
                "bad_branch",
                f"unknown IK branch {value!r}; use one of {choices}" + did_you_mean(value, _BRANCHES),
            )
        return _BRANCHES[value]

    def write(self, value: int) -> str:
        """Map ``0``, ``+1`` or ``-1`` back to the branch name."""
        return next(name for name, sign in _BRANCHES.items() if sign == value)


# --- the schema ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _LegKey:
    """A per-leg key: the :class:`LegSpec` attribute it fills, its codec and its built-in fallback."""

    attr: str
    codec: _Codec
    fallback: Any = None
    """SI value used when neither the leg nor ``[defaults]`` sets the key; ``None``: required."""


_LEG_KEYS: dict[str, _LegKey] = {
    "base_joint_mm": _LegKey("base_joint_m", _Numbers(MM, 3)),
    "platform_joint_mm": _LegKey("platform_joint_m", _Numbers(MM, 3)),
    "theta0_deg": _LegKey("theta0_rad", _Numbers(DEG)),
    "crank_axis": _LegKey("crank_axis", _Numbers(ONE, 3), (0.0, 0.0, 1.0)),
    "crank_reference": _LegKey("crank_reference", _Numbers(ONE, 3), (1.0, 0.0, 0.0)),
    "l_z_mm": _LegKey("l_z_m", _Numbers(MM)),
    "l_bt_mm": _LegKey("l_bt_m", _Numbers(MM)),
    "l_at_mm": _LegKey("l_at_m", _Numbers(MM)),
    "joint_limits_deg": _LegKey("joint_limits_rad", _Numbers(DEG, 2), (DEG.to_si(-90.0), DEG.to_si(90.0))),
    "ik_branch": _LegKey("ik_branch", _Branch(), 0),
}
_LEG_CODECS: dict[str, _Codec] = {key: leg_key.codec for key, leg_key in _LEG_KEYS.items()}
_POSE_CODECS: dict[str, _Codec] = {"position_mm": _Numbers(MM, 3), "orientation_deg": _Numbers(DEG, 3)}
_ROBOT_CODECS: dict[str, _Codec] = {"name": _Text(), "description": _Text()}
_TOP_KEYS = ("robot", "home", "tool", "defaults", "legs")


# --- tables ----------------------------------------------------------------------------------------


def _expect_table(value: object, where: _Where) -> dict[str, Any]:
    """Return ``value`` if it is a TOML table, else raise ``wrong_type``."""
    if not isinstance(value, dict):
        header = "[[legs]]" if where.leg is not None else f"[{where.path}]"
        raise where.error(
            "wrong_type", f"expected a table, got {describe(value)}; write it as a {header} table"
        )
    return value


def _reject_unknown(table: Mapping[str, object], where: _Where, allowed: Collection[str]) -> None:
    """Raise ``unknown_key`` for the first key of ``table`` that is not in ``allowed``."""
    for key in table:
        if key not in allowed:
            hint = suggest_key(key, allowed) or f"; remove it, or use one of: {', '.join(allowed)}"
            raise where.error("unknown_key", f"unknown key '{key}'{hint}", field=where.key(key).path)


def _read_table(value: object, where: _Where, codecs: Mapping[str, _Codec]) -> dict[str, Any]:
    """Check a table against ``codecs`` and return its keys' SI values (only the keys present)."""
    table = _expect_table(value, where)
    _reject_unknown(table, where, codecs)
    return {key: codecs[key].read(item, where.key(key)) for key, item in table.items()}


def _missing(where: _Where, key: str, fix: str) -> RobotConfigError:
    """Build the ``missing_key`` error for ``key`` in the table at ``where``, saying how to ``fix`` it."""
    return where.error("missing_key", f"missing key '{key}'; {fix}", field=where.key(key).path)


def _require(table: Mapping[str, Any], where: _Where, key: str, fix: str) -> Any:
    """Return ``table[key]``, or raise ``missing_key`` saying how to ``fix`` it."""
    if key not in table:
        raise _missing(where, key, fix)
    return table[key]


def _read_pose(value: object, where: _Where) -> tuple[float, ...]:
    """Read a ``[home]`` or ``[tool]`` table as ``(x, y, z, alpha, beta, gamma)``, m and rad."""
    pose = _read_table(value, where, _POSE_CODECS)
    position = _require(pose, where, "position_mm", f"add position_mm = [x, y, z] to [{where.path}]")
    orientation = _require(
        pose, where, "orientation_deg", f"add orientation_deg = [alpha, beta, gamma] to [{where.path}]"
    )
    return (*position, *orientation)


def _read_leg(value: object, where: _Where, defaults: Mapping[str, Any]) -> LegSpec:
    """Read one ``[[legs]]`` table, filling unset keys from ``defaults`` and then built-in fallbacks."""
    own = _read_table(value, where, _LEG_CODECS)
    resolved = {}
    for key, leg_key in _LEG_KEYS.items():
        resolved[leg_key.attr] = own.get(key, defaults.get(key, leg_key.fallback))
        if resolved[leg_key.attr] is None:
            unit = unit_of_key(key).phrase
            raise _missing(
                where, key, f"set it in this [[legs]] table, or once for all legs in [defaults] ({unit})"
            )
    return LegSpec(**resolved)


def _read_legs(value: object, where: _Where, defaults: Mapping[str, Any]) -> tuple[LegSpec, ...]:
    """Read the array of exactly :data:`LEG_COUNT` ``[[legs]]`` tables."""
    if not isinstance(value, list):
        raise where.error(
            "wrong_type",
            f"expected an array of tables, got {describe(value)}; write each leg as a [[legs]] table "
            "(double brackets)",
        )
    if len(value) != LEG_COUNT:
        raise where.error(
            "leg_count",
            f"found {len(value)} [[legs]] tables, need exactly {LEG_COUNT} (legs 1..{LEG_COUNT} in order); "
            f"{'add' if len(value) < LEG_COUNT else 'remove'} {abs(LEG_COUNT - len(value))}",
        )
    return tuple(_read_leg(item, where.leg_item(index), defaults) for index, item in enumerate(value))


def _refusal(source: str) -> Fail:
    """The refusal of the whole robot file ``source`` (it cannot be read, its TOML does not parse)."""
    return lambda code, message: RobotConfigError(message, source=source, code=code)


# --- public API ------------------------------------------------------------------------------------


def parse_robot_toml(text: str, source: str = "<string>") -> RobotSpec:
    """Parse and structurally validate a robot description.

    Parameters
    ----------
    text : str
        The TOML text (lengths in mm, angles in degrees, see ``docs/robot-file.md``).
    source : str, optional
        Where the text came from; put in error messages and in :attr:`RobotSpec.source`.

    Returns
    -------
    RobotSpec
        The description in SI units (m, rad), every per-leg value resolved.

    Raises
    ------
    RobotConfigError
        With ``code`` one of ``toml_syntax``, ``unknown_key``, ``missing_key``, ``wrong_type``,
        ``wrong_length``, ``non_finite``, ``leg_count``, ``bad_branch``.
    """
    doc = parse_toml(text, _refusal(source))
    root = _Where(source)
    _reject_unknown(doc, root, _TOP_KEYS)
    robot_at = root.key("robot")
    robot = _read_table(
        _require(doc, root, "robot", 'add a [robot] table with name = "..."'), robot_at, _ROBOT_CODECS
    )
    home_fix = "add a [home] table with position_mm = [x, y, z] and orientation_deg = [alpha, beta, gamma]"
    legs_fix = f"add {LEG_COUNT} [[legs]] tables, one per leg, in order 1..{LEG_COUNT}"
    return RobotSpec(
        name=_require(robot, robot_at, "name", 'add name = "..." to [robot]'),
        description=robot.get("description", ""),
        home=_read_pose(_require(doc, root, "home", home_fix), root.key("home")),
        tool=_read_pose(doc["tool"], root.key("tool")) if "tool" in doc else None,
        legs=_read_legs(
            _require(doc, root, "legs", legs_fix),
            root.key("legs"),
            _read_table(doc.get("defaults", {}), root.key("defaults"), _LEG_CODECS),
        ),
        source=source,
    )


def load_robot_file(path: str | os.PathLike[str]) -> RobotSpec:
    """Read and validate a robot description file.

    Parameters
    ----------
    path : str or os.PathLike
        A UTF-8 TOML file.

    Returns
    -------
    RobotSpec
        As :func:`parse_robot_toml`, with ``source`` the path.

    Raises
    ------
    RobotConfigError
        ``file_not_found``, ``unreadable`` (a directory, no permission, not UTF-8), or any code of
        :func:`parse_robot_toml`.
    """
    source = str(path)
    hint = f", or use a built-in preset ({', '.join(preset_names())})"
    text = read_text(path, "robot", _refusal(source), hint=hint)
    return parse_robot_toml(text, source)


def _presets() -> dict[str, Traversable]:
    """Return the built-in robot files (``parapose/robots/*.toml``) by preset name."""
    return {
        entry.name.removesuffix(".toml"): entry
        for entry in resources.files("parapose.robots").iterdir()
        if entry.name.endswith(".toml") and entry.is_file()
    }


def preset_names() -> list[str]:
    """Return the names of the built-in robots, sorted (e.g. ``["thesis"]``)."""
    return sorted(_presets())


def load_preset(name: str) -> RobotSpec:
    """Load a built-in robot description.

    Parameters
    ----------
    name : str
        One of :func:`preset_names`.

    Returns
    -------
    RobotSpec
        With ``source`` ``"preset '<name>'"``.

    Raises
    ------
    RobotConfigError
        ``unknown_preset``, listing the available names.
    """
    presets = _presets()
    if name not in presets:
        raise RobotConfigError(
            f"unknown robot preset {name!r}; available presets: {', '.join(sorted(presets))} "
            f"(or load your own file with load_robot_file){did_you_mean(str(name), presets)}",
            code="unknown_preset",
        )
    return parse_robot_toml(presets[name].read_text(encoding="utf-8"), source=f"preset '{name}'")


def _pose_table(pose: tuple[float, ...]) -> dict[str, Any]:
    """Build a ``[home]``/``[tool]`` table in file units from an SI pose."""
    return {
        "position_mm": _POSE_CODECS["position_mm"].write(pose[:3]),
        "orientation_deg": _POSE_CODECS["orientation_deg"].write(pose[3:]),
    }


def spec_to_toml(spec: RobotSpec) -> str:
    """Write a robot description as TOML, every per-leg value expanded (no ``[defaults]``).

    Parameters
    ----------
    spec : RobotSpec
        The description, SI units.

    Returns
    -------
    str
        TOML in mm and degrees with shortest round-trip float digits, such that
        ``parse_robot_toml(spec_to_toml(spec))`` equals ``spec`` (except ``source``) to within the
        rounding of the unit conversion (about 1 ulp).
    """
    doc: dict[str, Any] = {
        "robot": {"name": spec.name, "description": spec.description},
        "home": _pose_table(spec.home),
    }
    if spec.tool is not None:
        doc["tool"] = _pose_table(spec.tool)
    doc["legs"] = [
        {key: leg_key.codec.write(getattr(leg, leg_key.attr)) for key, leg_key in _LEG_KEYS.items()}
        for leg in spec.legs
    ]
    return "# Robot description for parapose: lengths in mm, angles in degrees.\n\n" + tomli_w.dumps(doc)


_CORE_FIELD_KEYS = {stem(key): key for key in _LEG_KEYS} | {"home": "home", "tool": "tool"}


def toml_key(core_field: str) -> str:
    """Return the robot-file key of a Rust core field name (``"l_at"`` -> ``"l_at_mm"``).

    Parameters
    ----------
    core_field : str
        A ``ModelField`` name of the core: ``base_joint``, ``crank_axis``, ``crank_reference``,
        ``theta0``, ``l_z``, ``l_bt``, ``l_at``, ``platform_joint``, ``joint_limits``, ``home``, ``tool``
        (and ``ik_branch``).

    Returns
    -------
    str
        The key as written in the robot file.

    Raises
    ------
    ValueError
        If ``core_field`` is not one of these names.
    """
    if core_field not in _CORE_FIELD_KEYS:
        raise ValueError(f"unknown core field {core_field!r}; expected one of {', '.join(_CORE_FIELD_KEYS)}")
    return _CORE_FIELD_KEYS[core_field]
