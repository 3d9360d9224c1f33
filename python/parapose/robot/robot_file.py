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
from dataclasses import dataclass

from ..files.tables import describe, did_you_mean
from ..files.units import DEG, MM, ONE
from .file_schema import (
    LEG_COUNT,
    KindSchema,
    LegKey,
    Numbers,
    Where,
    kind_preset_names,
    load_kind_preset,
    parse_robot_text,
    read_robot_file,
    schema_toml_key,
    write_robot_toml,
)

__all__ = [
    "LEG_COUNT",
    "RSS_SCHEMA",
    "LegSpec",
    "RobotSpec",
    "load_preset",
    "load_robot_file",
    "parse_robot_toml",
    "preset_names",
    "spec_to_toml",
    "toml_key",
]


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


RSS_LEG_KEYS: dict[str, LegKey] = {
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
"""The per-leg keys of a 6-RSS file (``LEG_KEYS_BY_KIND["rss"]``, in order)."""

RSS_SCHEMA = KindSchema("rss", "6-RSS robot", RSS_LEG_KEYS, LegSpec, RobotSpec, preset_folder="")
"""The 6-RSS kind of the one robot-file reader (:mod:`.file_schema`)."""
_KINDS = {"rss": RSS_SCHEMA}


# --- public API ------------------------------------------------------------------------------------


def parse_robot_toml(text: str, source: str = "<string>") -> RobotSpec:
    """Parse and structurally validate a 6-RSS robot description.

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
        ``wrong_length``, ``non_finite``, ``leg_count``, ``bad_branch``, ``bad_kind``, ``wrong_kind`` (a
        ``kind = "ups"`` file), ``other_kind_key`` (a strut key).
    """
    spec: RobotSpec = parse_robot_text(text, source, _KINDS)
    return spec


def load_robot_file(path: str | os.PathLike[str]) -> RobotSpec:
    """Read and validate a 6-RSS robot description file (UTF-8 TOML): ``file_not_found``,
    ``unreadable`` (a directory, no permission, not UTF-8), or any code of :func:`parse_robot_toml`."""
    spec: RobotSpec = read_robot_file(path, _KINDS)
    return spec


def preset_names() -> list[str]:
    """Return the names of the built-in 6-RSS robots, sorted (e.g. ``["thesis"]``)."""
    return kind_preset_names(RSS_SCHEMA)


def load_preset(name: str) -> RobotSpec:
    """Load a built-in 6-RSS robot (``source`` ``"preset '<name>'"``); ``unknown_preset`` lists the names."""
    spec: RobotSpec = load_kind_preset(RSS_SCHEMA, name)
    return spec


def spec_to_toml(spec: RobotSpec) -> str:
    """Write a robot description as TOML, every per-leg value expanded (no ``[defaults]``), such that
    ``parse_robot_toml(spec_to_toml(spec))`` equals ``spec`` (except ``source``) to about 1 ulp."""
    return write_robot_toml(RSS_SCHEMA, spec)


def toml_key(core_field: str) -> str:
    """Return the robot-file key of a Rust core field name (``"l_at"`` -> ``"l_at_mm"``): ``base_joint``,
    ``crank_axis``, ``crank_reference``, ``theta0``, ``l_z``, ``l_bt``, ``l_at``, ``platform_joint``,
    ``joint_limits``, ``ik_branch``, ``home``, ``tool``; ``ValueError`` for any other name."""
    return schema_toml_key(RSS_SCHEMA, core_field)
