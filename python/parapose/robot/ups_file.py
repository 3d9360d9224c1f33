"""Robot description files of kind ``"ups"`` (6-UPS Stewart platforms): parsing, presets, writing.

The same tables as a 6-RSS file (``[robot]``, ``[home]``, ``[tool]``, ``[defaults]``, six
``[[legs]]``, see ``docs/robot-file.md``), with ``[robot] kind = "ups"`` and the strut keys per leg:
``base_joint_mm``, ``platform_joint_mm`` (required), ``stroke_mm`` (required), ``strut_offset_mm``
(default 0), ``base_cone_limit_deg``, ``platform_cone_limit_deg`` (default 30), and optionally the
passive joints' neutral axes ``base_neutral_axis`` (base frame) and ``platform_neutral_axis``
(platform frame), unit vectors, by default the strut direction at home. A crank key
(``l_at_mm``, ``theta0_deg``...) is refused as ``other_kind_key``, a file without ``kind = "ups"``
as ``wrong_kind``; the reader is the one of every kind (:func:`~.file_schema.parse_robot_text`), this
module its key table. Geometric checks (stroke order, home within the strokes and cones, repeated
legs, a singular home) are the Rust core's, when the spec becomes a model.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..files.units import DEG, MM, ONE
from .file_schema import (
    KindSchema,
    LegKey,
    Numbers,
    kind_preset_names,
    load_kind_preset,
    parse_robot_text,
    read_robot_file,
    schema_toml_key,
    write_robot_toml,
)

__all__ = [
    "UPS_LEG_KEYS",
    "UPS_SCHEMA",
    "UpsLegSpec",
    "UpsRobotSpec",
    "load_ups_preset",
    "load_ups_robot_file",
    "parse_ups_robot_toml",
    "ups_preset_names",
    "ups_spec_to_toml",
    "ups_toml_key",
]

DEFAULT_CONE_LIMIT_DEG = 30.0
"""Cone limit of a passive joint when the file gives none, deg."""


@dataclass(frozen=True)
class UpsLegSpec:
    """One strut leg, SI units, structurally valid (geometry not yet checked).

    Attributes
    ----------
    base_joint_m : tuple of 3 float
        Centre ``B_i`` of the base universal joint in the base frame, m.
    platform_joint_m : tuple of 3 float
        Centre ``a_i`` of the platform spherical joint in the platform frame, m.
    strut_offset_m : float
        The strut reads ``|A_i - B_i|`` plus this, m.
    stroke_m : tuple of 2 float
        Joint range ``(q_min, q_max)`` of the strut reading, m.
    base_cone_limit_rad, platform_cone_limit_rad : float
        Largest angle between the strut and the joint's neutral axis, rad.
    base_neutral_axis, platform_neutral_axis : tuple of 3 float or None
        Unit neutral axes (base frame; platform frame); ``None``: the strut direction at home.
    """

    base_joint_m: tuple[float, float, float]
    platform_joint_m: tuple[float, float, float]
    strut_offset_m: float
    stroke_m: tuple[float, float]
    base_cone_limit_rad: float
    platform_cone_limit_rad: float
    base_neutral_axis: tuple[float, float, float] | None
    platform_neutral_axis: tuple[float, float, float] | None


@dataclass(frozen=True)
class UpsRobotSpec:
    """A 6-UPS robot description as read from a file or preset, SI units (fields as
    :class:`~parapose.robot.robot_file.RobotSpec`, the legs :class:`UpsLegSpec`)."""

    name: str
    description: str
    legs: tuple[UpsLegSpec, ...]
    home: tuple[float, ...]
    tool: tuple[float, ...] | None
    source: str


UPS_LEG_KEYS: dict[str, LegKey] = {
    "base_joint_mm": LegKey("base_joint_m", Numbers(MM, 3)),
    "platform_joint_mm": LegKey("platform_joint_m", Numbers(MM, 3)),
    "strut_offset_mm": LegKey("strut_offset_m", Numbers(MM), 0.0),
    "stroke_mm": LegKey("stroke_m", Numbers(MM, 2)),
    "base_cone_limit_deg": LegKey("base_cone_limit_rad", Numbers(DEG), DEG.to_si(DEFAULT_CONE_LIMIT_DEG)),
    "platform_cone_limit_deg": LegKey(
        "platform_cone_limit_rad", Numbers(DEG), DEG.to_si(DEFAULT_CONE_LIMIT_DEG)
    ),
    "base_neutral_axis": LegKey("base_neutral_axis", Numbers(ONE, 3), optional=True),
    "platform_neutral_axis": LegKey("platform_neutral_axis", Numbers(ONE, 3), optional=True),
}
"""The per-leg keys of a ``kind = "ups"`` file (``LEG_KEYS_BY_KIND["ups"]``, in order)."""

UPS_SCHEMA = KindSchema("ups", "6-UPS robot", UPS_LEG_KEYS, UpsLegSpec, UpsRobotSpec, preset_folder="ups")
"""The 6-UPS kind of the one robot-file reader (:mod:`.file_schema`)."""
_KINDS = {"ups": UPS_SCHEMA}


def parse_ups_robot_toml(text: str, source: str = "<string>") -> UpsRobotSpec:
    """Parse and structurally validate a 6-UPS robot description (``kind = "ups"``).

    Raises
    ------
    RobotConfigError
        The codes of :func:`~parapose.robot.robot_file.parse_robot_toml`, and ``wrong_kind`` (no
        ``kind = "ups"``), ``other_kind_key`` (a crank key in a strut file), ``bad_kind``.
    """
    spec: UpsRobotSpec = parse_robot_text(text, source, _KINDS)
    return spec


def load_ups_robot_file(path: str | os.PathLike[str]) -> UpsRobotSpec:
    """Read and validate a 6-UPS robot description file (``file_not_found``, ``unreadable``, or any
    code of :func:`parse_ups_robot_toml`)."""
    spec: UpsRobotSpec = read_robot_file(path, _KINDS)
    return spec


def ups_preset_names() -> list[str]:
    """The names of the built-in 6-UPS robots, sorted (``linuxcnc-hexapod``, ...)."""
    return kind_preset_names(UPS_SCHEMA)


def load_ups_preset(name: str) -> UpsRobotSpec:
    """Load a built-in 6-UPS robot (``unknown_preset`` listing the available names)."""
    spec: UpsRobotSpec = load_kind_preset(UPS_SCHEMA, name)
    return spec


def ups_spec_to_toml(spec: UpsRobotSpec) -> str:
    """Write a 6-UPS robot description as TOML (mm, deg), every per-leg value expanded, such that
    :func:`parse_ups_robot_toml` gives ``spec`` back (except ``source``) to about 1 ulp."""
    return write_robot_toml(UPS_SCHEMA, spec)


def ups_toml_key(core_field: str) -> str:
    """The robot-file key of a core ``ModelField`` name of a 6-UPS leg (``"stroke"`` -> ``"stroke_mm"``);
    ``ValueError`` for a name that is not a field of a 6-UPS robot."""
    return schema_toml_key(UPS_SCHEMA, core_field)
