"""Robot description files of kind ``"ups"`` (6-UPS Stewart platforms): parsing, presets, writing.

The same tables as a 6-RSS file (``[robot]``, ``[home]``, ``[tool]``, ``[defaults]``, six
``[[legs]]``, see ``docs/robot-file.md``), with ``[robot] kind = "ups"`` and the strut keys per leg:
``base_joint_mm``, ``platform_joint_mm`` (required), ``stroke_mm`` (required), ``strut_offset_mm``
(default 0), ``base_cone_limit_deg``, ``platform_cone_limit_deg`` (default 30), and optionally the
passive joints' neutral axes ``base_neutral_axis`` (base frame) and ``platform_neutral_axis``
(platform frame), unit vectors, by default the strut direction at home. A crank key
(``l_at_mm``, ``theta0_deg``...) is refused as ``other_kind_key``, a file without ``kind = "ups"``
as ``wrong_kind``. Geometric checks (stroke order, home within the strokes and cones, repeated
legs, a singular home) are the Rust core's, when the spec becomes a model.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import resources
from typing import Any

import tomli_w

from ..errors import RobotConfigError
from ..files.tables import did_you_mean, parse_toml, read_text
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

__all__ = [
    "UPS_LEG_KEYS",
    "UpsLegSpec",
    "UpsRobotSpec",
    "load_ups_preset",
    "load_ups_robot_file",
    "parse_ups_robot_toml",
    "ups_preset_names",
    "ups_spec_to_toml",
    "ups_toml_key",
]

LEG_COUNT = 6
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
_LEG_CODECS: dict[str, Codec] = {key: leg_key.codec for key, leg_key in UPS_LEG_KEYS.items()}


def _read_leg(value: object, where: Where, defaults: dict[str, Any]) -> UpsLegSpec:
    return UpsLegSpec(**read_leg_values(value, where, UPS_LEG_KEYS, defaults, "rss"))


def parse_ups_robot_toml(text: str, source: str = "<string>") -> UpsRobotSpec:
    """Parse and structurally validate a 6-UPS robot description (``kind = "ups"``).

    Raises
    ------
    RobotConfigError
        The codes of :func:`~parapose.robot.robot_file.parse_robot_toml`, and ``wrong_kind`` (no
        ``kind = "ups"``), ``other_kind_key`` (a crank key in a strut file), ``bad_kind``.
    """
    doc = parse_toml(text, file_refusal(source))
    root = Where(source)
    reject_unknown(doc, root, TOP_KEYS)
    robot_at = root.key("robot")
    robot = read_table(
        require(doc, root, "robot", 'add a [robot] table with name = "..."'), robot_at, ROBOT_CODECS
    )
    if robot.get("kind", "rss") != "ups":
        raise robot_at.key("kind").error(
            "wrong_kind",
            'a 6-UPS robot file needs kind = "ups" in [robot] (without it the file is a 6-RSS robot: '
            "load it with parapose.Robot)",
        )
    home_fix = "add a [home] table with position_mm = [x, y, z] and orientation_deg = [alpha, beta, gamma]"
    legs_at = root.key("legs")
    legs = require(
        doc, root, "legs", f"add {LEG_COUNT} [[legs]] tables, one per strut, in order 1..{LEG_COUNT}"
    )
    if not isinstance(legs, list) or len(legs) != LEG_COUNT:
        count = len(legs) if isinstance(legs, list) else "no array of"
        raise legs_at.error(
            "leg_count",
            f"found {count} [[legs]] tables, need exactly {LEG_COUNT} (struts 1..{LEG_COUNT} in order)",
        )
    defaults = read_table(doc.get("defaults", {}), root.key("defaults"), _LEG_CODECS, "rss")
    return UpsRobotSpec(
        name=require(robot, robot_at, "name", 'add name = "..." to [robot]'),
        description=robot.get("description", ""),
        home=read_pose(require(doc, root, "home", home_fix), root.key("home")),
        tool=read_pose(doc["tool"], root.key("tool")) if "tool" in doc else None,
        legs=tuple(_read_leg(item, legs_at.leg_item(index), defaults) for index, item in enumerate(legs)),
        source=source,
    )


def load_ups_robot_file(path: str | os.PathLike[str]) -> UpsRobotSpec:
    """Read and validate a 6-UPS robot description file (``file_not_found``, ``unreadable``, or any
    code of :func:`parse_ups_robot_toml`)."""
    source = str(path)
    hint = f", or use a built-in 6-UPS preset ({', '.join(ups_preset_names())})"
    return parse_ups_robot_toml(read_text(path, "robot", file_refusal(source), hint=hint), source)


def _presets() -> dict[str, Any]:
    folder = resources.files("parapose.robots") / "ups"
    return {
        entry.name.removesuffix(".toml"): entry
        for entry in folder.iterdir()
        if entry.name.endswith(".toml") and entry.is_file()
    }


def ups_preset_names() -> list[str]:
    """The names of the built-in 6-UPS robots, sorted (``linuxcnc-hexapod``, ...)."""
    return sorted(_presets())


def load_ups_preset(name: str) -> UpsRobotSpec:
    """Load a built-in 6-UPS robot (``unknown_preset`` listing the available names)."""
    presets = _presets()
    if name not in presets:
        raise RobotConfigError(
            f"unknown 6-UPS robot preset {name!r}; available: {', '.join(sorted(presets))}"
            f"{did_you_mean(str(name), presets)}",
            code="unknown_preset",
        )
    return parse_ups_robot_toml(presets[name].read_text(encoding="utf-8"), source=f"preset '{name}'")


def ups_spec_to_toml(spec: UpsRobotSpec) -> str:
    """Write a 6-UPS robot description as TOML (mm, deg), every per-leg value expanded, such that
    :func:`parse_ups_robot_toml` gives ``spec`` back (except ``source``) to about 1 ulp."""
    doc: dict[str, Any] = {
        "robot": {"name": spec.name, "kind": "ups", "description": spec.description},
        "home": pose_table(spec.home),
    }
    if spec.tool is not None:
        doc["tool"] = pose_table(spec.tool)
    doc["legs"] = [
        {
            key: leg_key.codec.write(getattr(leg, leg_key.attr))
            for key, leg_key in UPS_LEG_KEYS.items()
            if getattr(leg, leg_key.attr) is not None
        }
        for leg in spec.legs
    ]
    return "# 6-UPS robot description for parapose: lengths in mm, angles in degrees.\n\n" + tomli_w.dumps(
        doc
    )


_CORE_FIELD_KEYS = {stem(key): key for key in UPS_LEG_KEYS} | {"home": "home", "tool": "tool"}


def ups_toml_key(core_field: str) -> str:
    """The robot-file key of a core ``ModelField`` name of a 6-UPS leg (``"stroke"`` -> ``"stroke_mm"``).

    Raises
    ------
    ValueError
        If ``core_field`` is not a field of a 6-UPS robot.
    """
    if core_field not in _CORE_FIELD_KEYS:
        raise ValueError(
            f"unknown 6-UPS core field {core_field!r}; expected one of {', '.join(_CORE_FIELD_KEYS)}"
        )
    return _CORE_FIELD_KEYS[core_field]
