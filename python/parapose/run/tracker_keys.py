"""The run file's keys of the motion-capture trackers (``[tracker] kind = "natnet"``, …), read into
the driver's settings dict (``docs/run-file.md``): the rigid bodies every such tracker shares
(:func:`bodies`) and each protocol's own keys (:data:`MOCAP_READERS`, by kind)."""

from __future__ import annotations

import ipaddress
from collections.abc import Callable
from typing import Any

from ..files.tables import Table
from ..files.units import S

__all__ = ["MOCAP_READERS", "bodies"]


def bodies(table: Table) -> dict[str, Any]:
    """``body = "NAME"`` or ``body_id = ID`` (the platform's rigid body), and optionally
    ``base_body`` / ``base_body_id`` (a body fixed to the robot's base: the pose is then the platform
    relative to it). Checked against the tracker's own names when the run opens it."""
    out: dict[str, Any] = {}
    for name_key, id_key in (("body", "body_id"), ("base_body", "base_body_id")):
        if table.has(name_key) and table.has(id_key):
            raise table.error(id_key, "conflict", f"give {name_key} (a name) or {id_key} (an id), not both")
        if table.has(name_key):
            out[name_key] = table.text(name_key)
            if not out[name_key].strip():
                raise table.error(
                    name_key,
                    "wrong_type",
                    f'empty; give the rigid body\'s name, e.g. {name_key} = "Platform"',
                )
        elif table.has(id_key):
            out[id_key] = table.integer(id_key, 0)
            if out[id_key] >= 2**31:
                raise table.error(id_key, "out_of_range", f"{out[id_key]} is not a rigid-body id (< 2**31)")
    if not ("body" in out or "body_id" in out):
        raise table.error(
            "body",
            "missing",
            'name the platform\'s rigid body: body = "Platform" (or body_id = 1); '
            "'parapose tracker probe URL' lists the bodies the tracker streams",
        )
    return out


def _natnet(table: Table) -> dict[str, Any]:
    """OptiTrack Motive's NatNet (``docs/trackers-natnet.md``)."""
    server = table.text("server", fix='give Motive\'s address, e.g. server = "192.168.1.10" (or "HOST:1510")')
    if not server.strip():
        raise table.error(
            "server", "wrong_type", 'empty; give Motive\'s address, e.g. server = "192.168.1.10"'
        )
    settings: dict[str, Any] = {"server": server, **bodies(table)}
    settings["multicast"] = table.boolean("multicast", False)
    group = table.text("multicast_group", "239.255.42.99")
    try:
        if not ipaddress.IPv4Address(group).is_multicast:
            raise ValueError
    except ValueError:
        raise table.error(
            "multicast_group", "bad_address", f"{group!r} is not an IPv4 multicast group (224.0.0.0/4)"
        ) from None
    settings["multicast_group"] = group
    settings["data_port"] = table.integer("data_port", 1511)
    if not 1 <= settings["data_port"] <= 65535:
        raise table.error("data_port", "out_of_range", f"{settings['data_port']} is not a port (1-65535)")
    settings["local"] = table.text("local", "0.0.0.0:0")
    settings["up_axis"] = table.text("up_axis", "y", choices=["y", "z"])
    settings["connect_timeout_s"] = table.number("connect_timeout_s", S, 1.0, minimum=0.01, maximum=60.0)
    settings["reconnect"] = table.boolean("reconnect", True)
    return settings


MOCAP_READERS: dict[str, Callable[[Table], dict[str, Any]]] = {"natnet": _natnet}
"""Kind → the reader of its keys (after ``kind``, ``latency_ms`` and ``rate_hz``)."""
