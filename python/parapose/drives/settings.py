"""``[actuators] kind = "canopen"`` of a run file: its keys, read with units and ranges
(``docs/run-file.md``, ``docs/canopen.md``), as the Python driver spec of
:class:`~parapose.drives.cia402.Cia402Driver`.

The EDS is read here, so a missing file or a missing object is refused with the run file, before
anything opens or moves.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..files.tables import REQUIRED, Table
from ..files.units import MS, ONE
from .eds import load_object_dictionary
from .errors import DriveError

__all__ = ["BITRATES", "DRIVER", "canopen_driver_settings"]

DRIVER = "parapose.drives.cia402:Cia402Driver"
"""The class a ``canopen`` run file builds."""

BITRATES = (10_000, 20_000, 50_000, 125_000, 250_000, 500_000, 800_000, 1_000_000)
"""CiA 301's bit rates, bit/s."""


def _integers(table: Table, key: str, default: Any, *, low: int, high: int) -> tuple[int, ...]:
    """Six integers in ``[low, high]`` (an array of 6)."""
    values = table.numbers(key, 6, ONE, default)
    for value in values:
        if value != int(value) or not low <= value <= high:
            raise table.error(
                key,
                "out_of_range",
                f"{value:g} is not an integer in {low}-{high}; give 6 of them, actuator 1 first",
            )
    return tuple(int(value) for value in values)


def canopen_driver_settings(table: Table, base_dir: Path, cycle_s: float) -> dict[str, Any]:
    """The Python driver spec (``{"driver": ..., "options": {...}}``, SI) of an ``[actuators]`` table of
    kind ``canopen`` (its ``kind`` already read); ``cycle_s`` is the loop's period, the SYNC period.

    Raises
    ------
    ScenarioError
        (the table's error class) ``missing_key``, ``wrong_type``, ``out_of_range``, ``unknown_choice``,
        ``eds_unreadable`` or ``eds_object_missing`` (``actuators.eds``), ``unknown_key``.
    """
    options: dict[str, Any] = {
        "interface": table.text("interface", "socketcan", fix='e.g. "socketcan" (production) or "virtual"'),
        "channel": table.text("channel", "can0"),
    }
    bitrate = table.integer("bitrate", 1_000_000)
    if bitrate not in BITRATES:
        listed = ", ".join(map(str, BITRATES))
        raise table.error(
            "bitrate", "out_of_range", f"{bitrate} bit/s is not a CANopen bit rate; use one of {listed}"
        )
    options["bitrate"] = bitrate
    eds = table.text(
        "eds", fix='give the drives\' EDS file, e.g. eds = "epos4.eds" (relative to the run file)'
    )
    node_ids = _integers(table, "node_ids", REQUIRED, low=1, high=127)
    if len(set(node_ids)) != 6:
        raise table.error("node_ids", "out_of_range", f"{list(node_ids)}: the 6 node ids must differ")
    path = Path(eds) if os.path.isabs(eds) else base_dir / eds
    try:
        load_object_dictionary(path, node_ids[0], watch_master=table.boolean("watch_master", True))
    except DriveError as error:
        raise table.error("eds", error.code, str(error)) from None
    options.update(eds=os.fspath(path), node_ids=node_ids, cycle_s=cycle_s)
    options["counts_per_rev"] = _integers(table, "counts_per_rev", REQUIRED, low=1, high=2**31 - 1)
    options["direction"] = _integers(table, "direction", (1,) * 6, low=-1, high=1)
    if 0 in options["direction"]:
        raise table.error("direction", "out_of_range", "each direction is 1 or -1")
    options["zero_offset_counts"] = _integers(
        table, "zero_offset_counts", (0,) * 6, low=-(2**31), high=2**31 - 1
    )
    ratio = table.numbers("ratio", 6, ONE, (1.0,) * 6)
    if not all(value > 0 for value in ratio):
        raise table.error(
            "ratio", "out_of_range", f"{list(ratio)}: each ratio (motor turns per joint turn) is > 0"
        )
    options["ratio"] = ratio
    period_s = table.number("heartbeat_period_ms", MS, 0.05, minimum=1.0, maximum=65535.0)
    options["heartbeat_period_s"] = period_s
    timeout_s = table.number("heartbeat_timeout_ms", MS, 3.0 * period_s, positive=True)
    if timeout_s <= period_s:
        raise table.error(
            "heartbeat_timeout_ms",
            "out_of_range",
            f"{timeout_s * 1e3:g} ms is not longer than heartbeat_period_ms ({period_s * 1e3:g} ms); "
            "give 2-3 periods",
        )
    options["heartbeat_timeout_s"] = timeout_s
    master = table.integer("master_node_id", 127)
    if not 1 <= master <= 127 or master in node_ids:
        raise table.error(
            "master_node_id",
            "out_of_range",
            f"{master}: give the master's heartbeat a node id in 1-127 that no drive has ({list(node_ids)})",
        )
    options["master_node_id"] = master
    options["watch_master"] = table.boolean("watch_master", True)
    options["enable_timeout_s"] = table.number("enable_timeout_ms", MS, 2.0, positive=True, maximum=60_000.0)
    options["sdo_timeout_s"] = table.number("sdo_timeout_ms", MS, 0.3, positive=True, maximum=10_000.0)
    table.finish()
    return {"driver": DRIVER, "options": options}
