"""The run file's driver sections: ``[tracker]`` and ``[actuators]`` (``docs/run-file.md``), read into
:class:`DriverSpec` — the runtime's keys in SI."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._core import ACTUATOR_DRIVER_KINDS, TRACKER_DRIVER_KINDS
from ..drives.settings import canopen_driver_settings
from ..files.tables import Table
from ..files.units import HZ, MS
from ..ranges import LATENCY_S, TRACKER_RATE_HZ
from .drives import dynamixel_settings
from .tracker_keys import mocap_settings

__all__ = ["BAUD_RATES", "DriverSpec", "read_actuators", "read_address", "read_tracker", "split_address"]


@dataclass(frozen=True)
class DriverSpec:
    """A driver as the runtime takes it.

    Attributes
    ----------
    kind : str
        Tracker: ``"serial"``, ``"udp"``, ``"qtm"`` or ``"none"``; actuators: ``"udp"`` or ``"python"``.
    settings : dict
        The core's keys (SI; ``device``, ``baud``, ``angle_unit``, ``bind``, ``robot``), or for a
        Python actuator driver ``{"driver": "path.py:Class" or "module:Class", "options": {...}}``.
    """

    kind: str
    settings: dict[str, Any]


def read_tracker(table: Table) -> tuple[DriverSpec, float, float]:
    """``[tracker]``: the driver, its latency (s) and rate (Hz)."""
    kinds = [*TRACKER_DRIVER_KINDS, "none"]
    listed = ", ".join(f'"{k}"' for k in kinds[:-1]) + f' or "{kinds[-1]}"'
    kind = table.text("kind", fix=f"give {listed}", choices=kinds)
    latency = table.number("latency_ms", MS, 35.0e-3, within=LATENCY_S)
    rate = table.number("rate_hz", HZ, 29.0, within=TRACKER_RATE_HZ)
    settings: dict[str, Any] = mocap_settings(table, kind)
    if kind == "serial":
        settings["device"] = table.text("device", fix='give the port, e.g. device = "/dev/ttyUSB0"')
        if not settings["device"].strip():
            raise table.error("device", "wrong_type", 'empty; give the port, e.g. device = "/dev/ttyUSB0"')
        settings["baud"] = table.integer("baud", 115200)
        if settings["baud"] not in BAUD_RATES:
            rates = ", ".join(map(str, BAUD_RATES))
            raise table.error(
                "baud", "out_of_range", f"{settings['baud']} is not a baud rate; use one of {rates}"
            )
        settings["angle_unit"] = table.text("angle_unit", "rad", choices=["rad", "deg"])
    elif kind == "udp":
        settings["bind"] = read_address(table, "bind", "0.0.0.0:47100", any_port=True)
    table.finish(None if kind != "none" else 'a tracker of kind "none" has no other key')
    return DriverSpec(kind, {"kind": kind, **settings} if kind != "none" else {}), latency, rate


_MEGABAUD_RATES = (1000000, 1500000, 2000000, 3000000)
BAUD_RATES = (38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, *_MEGABAUD_RATES)
"""The serial tracker's baud rates (the standard ones from 38400 on: the 77-byte frames need that)."""


def split_address(text: str) -> tuple[str, int] | None:
    """``"host:port"`` or ``"[v6 address]:port"`` as ``(host, port)``; None when it is not one."""
    host, colon, port = text.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif ":" in host:  # an IPv6 address needs its brackets
        return None
    if not colon or not host.strip() or not port.isdigit():
        return None
    return host, int(port)


def read_address(table: Table, key: str, default: str, *, any_port: bool) -> str:
    """A ``host:port`` address; port 1-65535 (0 too, where it means any free port: a ``bind``)."""
    text = table.text(key, default)
    parsed = split_address(text)
    if parsed is None:
        raise table.error(key, "bad_address", f'{text!r} is not HOST:PORT; write e.g. "{default}"')
    low = 0 if any_port else 1
    if not low <= parsed[1] <= 65535:
        raise table.error(key, "bad_address", f"port {parsed[1]} of {text!r} is not in {low}-65535")
    return text


def read_actuators(table: Table, base_dir: Path, step_s: float) -> DriverSpec:
    """``[actuators]``: the actuator I/O (udp, dynamixel, canopen, a Python driver)."""
    kind = table.text("kind", "udp", choices=[*ACTUATOR_DRIVER_KINDS, "python", "canopen"])
    if kind == "canopen":  # a Python driver, parapose.drives's (docs/canopen.md)
        return DriverSpec("python", canopen_driver_settings(table, base_dir, step_s))
    if kind == "udp":
        settings = {
            "kind": "udp",
            "robot": read_address(table, "robot", "127.0.0.1:9100", any_port=False),
            "bind": read_address(table, "bind", "0.0.0.0:0", any_port=True),
        }
        return table.finished(DriverSpec("udp", settings))
    if kind == "dynamixel":
        return table.finished(DriverSpec(kind, dynamixel_settings(table)))
    driver = table.text("driver", fix='give "path/to/driver.py:ClassName" or "package.module:ClassName"')
    where, _, cls = driver.rpartition(":")
    if not cls.isidentifier() or not where:
        raise table.error("driver", "wrong_type", f"{driver!r}: write it as FILE.py:Class or module:Class")
    if where.endswith(".py"):
        where = os.fspath(base_dir / where)
    options = table.table("options").raw()
    return table.finished(DriverSpec("python", {"driver": f"{where}:{cls}", "options": options}))
