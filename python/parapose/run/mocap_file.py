"""The run file's ``[tracker]`` keys of the motion-capture trackers (``docs/run-file.md``): which
rigid body is the platform and which, if any, the base reference (:func:`read_bodies`, shared by
every motion-capture kind), and each kind's own keys (:func:`mocap_settings`), as the core's
tracker dict takes them.
"""

from __future__ import annotations

from typing import Any
from urllib.parse import SplitResult

from ..files.tables import Table

__all__ = ["QTM_DEFAULT_PORT", "mocap_settings", "qtm_from_url", "read_bodies"]

QTM_DEFAULT_PORT = 22223
"""QTM's little-endian real-time port (22222 is the legacy 1.0 port, 22224 big-endian)."""

_QTM_VERSIONS = range(8, 100)


def _body(table: Table, name_key: str, id_key: str) -> dict[str, Any]:
    if table.has(name_key) and table.has(id_key):
        raise table.error(
            id_key, "conflicting_keys", f"give {name_key} (a name) or {id_key} (an id), not both"
        )
    if table.has(name_key):
        name = table.text(name_key)
        if not name.strip():
            raise table.error(
                name_key, "wrong_type", "empty; give the rigid body's name as the tracker shows it"
            )
        return {name_key: name}
    if table.has(id_key):
        return {id_key: table.integer(id_key, 0)}
    return {}


def read_bodies(table: Table) -> dict[str, Any]:
    """The platform body (``body = "NAME"`` or ``body_id = N``, required) and the optional base
    reference (``base_body`` / ``base_body_id``): the pose is then the platform's relative to it."""
    platform = _body(table, "body", "body_id")
    if not platform:
        raise table.error(
            "body",
            "missing_key",
            'missing; name the platform\'s rigid body: body = "Platform" (or body_id = 1)',
        )
    return {**platform, **_body(table, "base_body", "base_body_id")}


def _qtm(table: Table) -> dict[str, Any]:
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
    settings["reconnect"] = table.boolean("reconnect", True)
    return settings


def mocap_settings(table: Table, kind: str) -> dict[str, Any]:
    """The core's tracker dict of a motion-capture ``kind`` (``"qtm"``): its keys and the bodies."""
    readers = {"qtm": _qtm}
    return {"kind": kind, **readers[kind](table), **read_bodies(table)}


def qtm_from_url(parts: SplitResult) -> dict[str, Any]:
    """The tracker dict of ``qtm://HOST[:PORT]`` (``parapose tracker probe``; the port defaults to
    :data:`QTM_DEFAULT_PORT`). Raises ``ValueError`` for a port that is not a number."""
    if parts.path.strip("/") or parts.query or parts.username:
        raise ValueError("write QTM as qtm://HOST[:PORT], nothing after the port")
    host = parts.hostname or ""
    host = f"[{host}]" if ":" in host else host
    return {"kind": "qtm", "address": f"{host}:{parts.port or QTM_DEFAULT_PORT}"}
