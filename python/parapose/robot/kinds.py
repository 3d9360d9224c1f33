"""A robot of either kind from a preset name or a file: the 6-RSS :class:`~.robot.Robot` (cranks,
joint values in rad) or the 6-UPS :class:`~.stewart.StewartRobot` (struts, joint values in m).

The file says its kind (``[robot] kind``, default ``"rss"``); the one reader of
:mod:`.file_schema` reads it against that kind's key table, so a file mixing kinds is refused
naming the key (``other_kind_key``) whichever loader reads it.
"""

from __future__ import annotations

import difflib
import os
from pathlib import Path
from typing import TypeAlias

from ..errors import RobotConfigError
from .file_schema import read_robot_file
from .robot import Robot
from .robot_file import RSS_SCHEMA, RobotSpec, preset_names
from .stewart import StewartRobot
from .ups_file import UPS_SCHEMA, ups_preset_names

__all__ = ["AnyRobot", "all_preset_names", "joint_unit_of", "load_any_robot", "robot_kind_of"]

AnyRobot: TypeAlias = Robot | StewartRobot
"""A robot of either kind."""

_SCHEMAS = {"rss": RSS_SCHEMA, "ups": UPS_SCHEMA}


def all_preset_names() -> list[str]:
    """The built-in robots of every kind: the 6-RSS ones, then the 6-UPS ones (each sorted)."""
    return preset_names() + ups_preset_names()


def robot_kind_of(robot: AnyRobot) -> str:
    """``"rss"`` or ``"ups"``: the ``[robot] kind`` of ``robot``'s file."""
    return "ups" if isinstance(robot, StewartRobot) else "rss"


def joint_unit_of(robot: AnyRobot) -> str:
    """The SI unit of a joint value: ``"rad"`` for a crank, ``"m"`` for a strut."""
    return "m" if isinstance(robot, StewartRobot) else "rad"


def load_any_robot(name_or_path: str | os.PathLike[str]) -> AnyRobot:
    """The robot named by ``name_or_path``: a preset of either kind, else a ``.toml`` robot file of
    either kind (its ``[robot] kind`` decides).

    Raises
    ------
    RobotConfigError
        ``unknown_preset`` (neither a preset, listing them, nor a file), or any refusal of the file
        (``other_kind_key`` for a file mixing kinds) or of its geometry (``home_outside_stroke``,
        ``duplicate_leg``, ``singular_home``... naming the leg and key).
    """
    name = str(name_or_path)
    if name in preset_names():
        return Robot.preset(name)
    if name in ups_preset_names():
        return StewartRobot.preset(name)
    if name.endswith(".toml") or os.sep in name or Path(name).is_file():
        spec = read_robot_file(name, _SCHEMAS)
        return Robot(spec) if isinstance(spec, RobotSpec) else StewartRobot(spec)
    presets = all_preset_names()
    close = difflib.get_close_matches(name, presets, n=1)
    raise RobotConfigError(
        f"unknown robot {name!r}: not a preset ({', '.join(presets)}) and not a .toml robot file"
        + (f"; did you mean {close[0]!r}?" if close else ""),
        code="unknown_preset",
    )
