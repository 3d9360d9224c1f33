"""The ``[actuators]`` keys of the drive families the runtime speaks itself (``docs/drives.md``): the
Dynamixel servos' (``kind = "dynamixel"``), read from the run file into the dict the runtime's driver
registry takes (``_core.start_run``'s ``actuators``), every value checked before anything is opened."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..files.tables import Table
from ..files.units import MS, ONE
from ..ranges import Range

__all__ = ["DYNAMIXEL_BAUD_RANGE", "dynamixel_settings"]

DYNAMIXEL_BAUD_RANGE = Range(9600.0, 4_500_000.0)
"""The baud rates of the X series, bit/s (9600 … 4.5 Mbit/s; 4 Mbit/s is the top standard one)."""
_JOINTS = 6
_MAX_ID = 252


def _integers(
    table: Table, key: str, default: int | None, check: Callable[[int], str], what: str
) -> list[int]:
    """``key``: one integer per joint (six, in leg order), each passing ``check`` (a problem or "")."""
    if default is None and not table.has(key):
        raise table.error(
            key, "missing_key", f"give the {what}, one per joint in leg order, e.g. [1, 2, 3, 4, 5, 6]"
        )
    numbers = table.numbers(key, _JOINTS, ONE, [float(default or 0)] * _JOINTS)
    for number in numbers:
        problem = "not an integer" if number != int(number) else check(int(number))
        if problem:
            raise table.error(key, "out_of_range", f"{number:g}: {problem}")
    return [int(number) for number in numbers]


def dynamixel_settings(table: Table) -> dict[str, Any]:
    """The ``[actuators]`` table of ``kind = "dynamixel"`` as the runtime's settings (SI).

    Keys: ``device`` (the serial port, required), ``baud`` (bit/s, 1000000), ``model_number`` (every
    servo's, 1020 = XM430-W350), ``ids`` (six, required), ``zero_ticks`` (2048 each), ``directions``
    (+1/-1, 1 each), ``ticks_per_rev`` (4096), ``ratios`` (six, 1 each), ``request_timeout_ms``
    (each set-up request's wait, 100). Refusals name the field (``wrong_length`` for a mapping that
    is not one value per joint, ``out_of_range``, ``wrong_type``, ``missing_key``).
    """
    settings: dict[str, Any] = {"kind": "dynamixel"}
    settings["device"] = table.text("device", fix='give the servos\' serial port, e.g. "/dev/ttyUSB0"')
    settings["baud"] = table.integer("baud", 1_000_000, within=DYNAMIXEL_BAUD_RANGE)
    settings["model_number"] = table.integer("model_number", 1020, within=Range(0.0, 65535.0))
    ids = _integers(
        table,
        "ids",
        None,
        lambda i: "" if 0 <= i <= _MAX_ID else f"not a servo id (0 … {_MAX_ID})",
        "servo ids",
    )
    repeated = sorted({i for i in ids if ids.count(i) > 1})
    if repeated:
        raise table.error(
            "ids", "out_of_range", f"id {repeated[0]} is given twice; each joint has its own servo"
        )
    settings["ids"] = ids
    settings["zero_ticks"] = _integers(table, "zero_ticks", 2048, lambda _: "", "zero positions (ticks)")
    settings["directions"] = _integers(
        table, "directions", 1, lambda d: "" if d in (1, -1) else "give 1 or -1", "directions"
    )
    settings["ticks_per_rev"] = table.integer("ticks_per_rev", 4096, within=Range(1.0, 2.0**31))
    settings["ratios"] = list(table.numbers("ratios", _JOINTS, ONE, [1.0] * _JOINTS))
    if any(ratio <= 0 for ratio in settings["ratios"]):
        raise table.error(
            "ratios", "out_of_range", "give servo revolutions per joint revolution, > 0, per joint"
        )
    settings["request_timeout_s"] = table.number("request_timeout_ms", MS, 0.1, positive=True)
    return settings
