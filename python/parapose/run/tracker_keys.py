"""The run file's keys of the motion-capture trackers (``[tracker] kind = "vrpn"``; ``docs/run-file.md``):
read from the ``[tracker]`` table into the driver dict that ``_core`` converts (file units → SI).

:func:`body_keys` reads the keys every motion-capture kind shares: the platform body by name
(``body``) or id (``body_id``), and optionally the base reference (``base_body`` / ``base_body_id``;
the pose is then the platform's relative to it).
"""

from __future__ import annotations

from typing import Any

from ..files.tables import Table
from ..files.units import MS

__all__ = ["body_keys", "mocap_settings"]

MAX_BODY_ID = 2**31 - 1
"""Body ids are the protocols' 32-bit signed ids (VRPN sensors, NatNet streaming ids, QTM indices)."""


def body_keys(table: Table, *, required: bool = True) -> dict[str, Any]:
    """``body`` or ``body_id`` (the platform; ``required``), ``base_body`` or ``base_body_id``."""
    keys: dict[str, Any] = {}
    for name_key, id_key in (("body", "body_id"), ("base_body", "base_body_id")):
        if table.has(name_key) and table.has(id_key):
            raise table.error(id_key, "wrong_type", f"give {name_key} (a name) or {id_key} (an id), not both")
        if table.has(name_key):
            keys[name_key] = table.text(name_key)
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
            'missing; name the platform\'s rigid body: body = "Platform" (or body_id = 1)',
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


def mocap_settings(table: Table, kind: str) -> dict[str, Any]:
    """The driver dict's keys of a motion-capture ``kind`` (``{}`` for the other kinds)."""
    if kind != "vrpn":
        return {}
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
