"""Robot files edited for the tests: the parsed TOML of a robot with one change applied."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import tomli_w

from parapose import Robot

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib  # type: ignore[import-not-found, unused-ignore]


def edited_toml(robot: Robot, edit: Callable[[dict[str, Any]], None]) -> str:
    """The robot's own TOML with ``edit`` applied to the parsed document."""
    doc = tomllib.loads(robot.to_toml())
    edit(doc)
    return tomli_w.dumps(doc)


def set_leg(leg: int, key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def edit(doc: dict[str, Any]) -> None:
        doc["legs"][leg][key] = value

    return edit


def set_all_legs(key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def edit(doc: dict[str, Any]) -> None:
        for leg in doc["legs"]:
            leg[key] = value

    return edit
