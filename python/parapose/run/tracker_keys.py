"""The run file's keys of the motion-capture trackers (``[tracker] kind = "natnet"``, ``"vrpn"``, …;
``docs/run-file.md``), read from the ``[tracker]`` table into the driver dict that ``_core``
converts (file units → SI): the rigid bodies every such tracker shares (:func:`body_keys`) and each
protocol's own keys (:data:`MOCAP_READERS`, by kind; :func:`mocap_settings`).
"""

from __future__ import annotations

import ipaddress
from collections.abc import Callable
from typing import Any

from ..files.tables import Table
from ..files.units import MS

__all__ = ["MOCAP_READERS", "QTM_DEFAULT_PORT", "body_keys", "mocap_settings"]

QTM_DEFAULT_PORT = 22223
"""QTM's little-endian real-time port (22222 is the legacy 1.0 port, 22224 big-endian)."""
_QTM_VERSIONS = range(8, 100)
"""The QTM RT protocol minor versions of 1.x that the driver speaks."""

MAX_BODY_ID = 2**31 - 1
"""Body ids are the protocols' 32-bit signed ids (VRPN sensors, NatNet streaming ids, QTM indices)."""


def body_keys(table: Table, *, required: bool = True) -> dict[str, Any]:
    """``body = "NAME"`` or ``body_id = ID`` (the platform's rigid body; ``required``), and optionally
    ``base_body`` / ``base_body_id`` (a body fixed to the robot's base: the pose is then the platform
    relative to it). Checked against the tracker's own names when the run opens it."""
    keys: dict[str, Any] = {}
    for name_key, id_key in (("body", "body_id"), ("base_body", "base_body_id")):
        if table.has(name_key) and table.has(id_key):
            raise table.error(
                id_key, "conflicting_keys", f"give {name_key} (a name) or {id_key} (an id), not both"
            )
        if table.has(name_key):
            keys[name_key] = table.text(name_key)
            if not keys[name_key].strip():
                raise table.error(
                    name_key,
                    "wrong_type",
                    f'empty; give the rigid body\'s name, e.g. {name_key} = "Platform"',
                )
        elif table.has(id_key):
            keys[id_key] = table.integer(id_key, 0)
            if keys[id_key] > MAX_BODY_ID:
                raise table.error(
                    id_key, "out_of_range", f"{keys[id_key]} is not a rigid-body id (0-{MAX_BODY_ID})"
                )
    if required and "body" not in keys and "body_id" not in keys:
        raise table.error(
            "body",
            "missing_key",
            'missing; name the platform\'s rigid body: body = "Platform" (or body_id = 1); '
            "'parapose tracker probe URL' lists the bodies the tracker streams",
        )
    if "body" not in keys and "body_id" not in keys and keys:
        raise table.error(
            "base_body", "missing_key", "a base reference needs the platform body (body or body_id)"
        )
    return keys


def _server_address(table: Table, key: str, default_port: int) -> str:
    """``HOST:PORT`` (or ``HOST``: the protocol's port), port 1-65535."""
    text = table.text(key, fix=f'give the server, e.g. {key} = "192.168.1.10:{default_port}"')
    host, colon, port = text.rpartition(":")
    if not colon:
        host, port = text, str(default_port)
    if not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise table.error(
            key, "bad_address", f'{text!r} is not HOST:PORT; write e.g. "127.0.0.1:{default_port}"'
        )
    return f"{host}:{port}"


def _natnet(table: Table) -> dict[str, Any]:
    """OptiTrack Motive's NatNet (``docs/trackers-natnet.md``)."""
    renamed = (("server", 'address = "HOST" or "HOST:1510"'), ("connect_timeout_s", "connect_timeout_ms"))
    for old, new in renamed:
        if table.has(old):
            raise table.error(old, "unknown_key", f"renamed, as for vrpn and qtm: write {new}")
    settings: dict[str, Any] = {"address": _server_address(table, "address", 1510), **body_keys(table)}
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
    settings["connect_timeout_s"] = table.number("connect_timeout_ms", MS, 1.0, minimum=10, maximum=60e3)
    settings["reconnect"] = table.boolean("reconnect", True)
    return settings


def _vrpn(table: Table) -> dict[str, Any]:
    """A VRPN server's tracker (``docs/trackers-vrpn.md``)."""
    settings: dict[str, Any] = {"address": _server_address(table, "address", 3883)}
    if table.has("tracker"):
        device = table.text("tracker")
        if not device or "@" in device:
            raise table.error(
                "tracker", "wrong_type", f'{device!r}: give the VRPN device\'s name, e.g. "Tracker0"'
            )
        settings["tracker"] = device
    settings.update(body_keys(table))
    settings["stale_s"] = table.number("stale_ms", MS, 100e-3, positive=True, maximum=600e3)
    settings["connect_timeout_s"] = table.number(
        "connect_timeout_ms", MS, 2000e-3, positive=True, maximum=600e3
    )
    settings["reconnect"] = table.boolean("reconnect", True)
    return settings


def _qtm(table: Table) -> dict[str, Any]:
    """Qualisys Track Manager's RT server (``docs/trackers-qtm.md``)."""
    address = table.text(
        "address", fix=f'give QTM\'s real-time server, e.g. address = "192.168.1.10:{QTM_DEFAULT_PORT}"'
    )
    host, colon, port = address.rpartition(":")
    if not colon or not host.strip() or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise table.error(
            "address",
            "bad_address",
            f'{address!r} is not HOST:PORT; write e.g. "127.0.0.1:{QTM_DEFAULT_PORT}"',
        )
    version = table.text("protocol_version", "1.22")
    major, _, minor = version.partition(".")
    if major != "1" or not minor.isdigit() or int(minor) not in _QTM_VERSIONS:
        raise table.error(
            "protocol_version", "out_of_range", f'{version!r}: give "1.N" with N >= 8 (e.g. "1.22")'
        )
    settings: dict[str, Any] = {"address": address, "protocol_version": version}
    if table.has("frequency_hz"):
        frequency = table.integer("frequency_hz", 0)
        if frequency < 1:
            raise table.error(
                "frequency_hz", "out_of_range", "give the frames per second to ask QTM for, >= 1"
            )
        settings["frequency_hz"] = frequency
    settings.update(body_keys(table))
    settings["reconnect"] = table.boolean("reconnect", True)
    return settings


MOCAP_READERS: dict[str, Callable[[Table], dict[str, Any]]] = {"natnet": _natnet, "vrpn": _vrpn, "qtm": _qtm}
"""Kind → the reader of its keys (after ``kind``, ``latency_ms`` and ``rate_hz``)."""


def mocap_settings(table: Table, kind: str) -> dict[str, Any]:
    """The driver dict's keys of a motion-capture ``kind`` (``{}`` for the other kinds)."""
    reader = MOCAP_READERS.get(kind)
    return {} if reader is None else reader(table)
