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
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from typing import TYPE_CHECKING, Any

import tomli_w

from ..errors import RobotConfigError
from ..files.tables import describe, did_you_mean, parse_toml, read_text
from ..files.units import DEG, MM, ONE, stem
from .file_schema import (
    ROBOT_CODECS,
    TOP_KEYS,
    Codec,
    LegKey,
    Numbers,
    Where,
    file_refusal,
    pose_table,
    read_leg_values,
    read_pose,
    read_table,
    reject_unknown,
    require,
)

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


_BRANCHES = {"auto": 0, "plus": 1, "minus": -1}


@dataclass(frozen=True)
class _Branch:
    """The IK branch: ``"auto"``, ``"plus"`` or ``"minus"`` in the file; ``0``, ``+1``, ``-1`` in SI."""

    def read(self, value: object, where: Where) -> int:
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


_LEG_KEYS: dict[str, LegKey] = {
    "base_joint_mm": LegKey("base_joint_m", Numbers(MM, 3)),
    "platform_joint_mm": LegKey("platform_joint_m", Numbers(MM, 3)),
    "theta0_deg": LegKey("theta0_rad", Numbers(DEG)),
    "crank_axis": LegKey("crank_axis", Numbers(ONE, 3), (0.0, 0.0, 1.0)),
    "crank_reference": LegKey("crank_reference", Numbers(ONE, 3), (1.0, 0.0, 0.0)),
    "l_z_mm": LegKey("l_z_m", Numbers(MM)),
    "l_bt_mm": LegKey("l_bt_m", Numbers(MM)),
    "l_at_mm": LegKey("l_at_m", Numbers(MM)),
    "joint_limits_deg": LegKey("joint_limits_rad", Numbers(DEG, 2), (DEG.to_si(-90.0), DEG.to_si(90.0))),
    "ik_branch": LegKey("ik_branch", _Branch(), 0),
}
_LEG_CODECS: dict[str, Codec] = {key: leg_key.codec for key, leg_key in _LEG_KEYS.items()}


def _read_leg(value: object, where: Where, defaults: Mapping[str, Any]) -> LegSpec:
    """Read one ``[[legs]]`` table, filling unset keys from ``defaults`` and then built-in fallbacks."""
    return LegSpec(**read_leg_values(value, where, _LEG_KEYS, defaults, "ups"))


def _read_legs(value: object, where: Where, defaults: Mapping[str, Any]) -> tuple[LegSpec, ...]:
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
    doc = parse_toml(text, file_refusal(source))
    root = Where(source)
    reject_unknown(doc, root, TOP_KEYS)
    robot_at = root.key("robot")
    robot = read_table(
        require(doc, root, "robot", 'add a [robot] table with name = "..."'), robot_at, ROBOT_CODECS
    )
    if robot.get("kind", "rss") != "rss":
        raise robot_at.key("kind").error(
            "wrong_kind",
            f'this file describes a 6-UPS robot (kind = "{robot["kind"]}"); load it with '
            "parapose.StewartRobot (parapose.robot.ups_file.load_ups_robot_file), or write "
            'kind = "rss" and the crank keys of docs/robot-file.md',
        )
    home_fix = "add a [home] table with position_mm = [x, y, z] and orientation_deg = [alpha, beta, gamma]"
    legs_fix = f"add {LEG_COUNT} [[legs]] tables, one per leg, in order 1..{LEG_COUNT}"
    return RobotSpec(
        name=require(robot, robot_at, "name", 'add name = "..." to [robot]'),
        description=robot.get("description", ""),
        home=read_pose(require(doc, root, "home", home_fix), root.key("home")),
        tool=read_pose(doc["tool"], root.key("tool")) if "tool" in doc else None,
        legs=_read_legs(
            require(doc, root, "legs", legs_fix),
            root.key("legs"),
            read_table(doc.get("defaults", {}), root.key("defaults"), _LEG_CODECS, "ups"),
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
    text = read_text(path, "robot", file_refusal(source), hint=hint)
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
        "home": pose_table(spec.home),
    }
    if spec.tool is not None:
        doc["tool"] = pose_table(spec.tool)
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
