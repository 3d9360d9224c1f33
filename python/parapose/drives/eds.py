"""A drive's EDS as the CiA 402 driver needs it: the object dictionary, checked for the objects the
driver configures and maps (``docs/canopen.md``, "The EDS").

:data:`EMULATED_EDS` is the EDS of Parapose's emulated drive (``parapose.emulate.canopen``), a
minimal CiA 402 servo drive with cyclic synchronous position; a real drive comes with its vendor's.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import DriveError

if TYPE_CHECKING:
    from canopen.objectdictionary import ObjectDictionary

__all__ = [
    "ABORT_CONNECTION",
    "CONSUMER_HEARTBEAT",
    "CONTROLWORD",
    "EMULATED_EDS",
    "OPTIONAL_OBJECTS",
    "POSITION_ACTUAL",
    "REQUIRED_OBJECTS",
    "STATUSWORD",
    "TARGET_POSITION",
    "load_object_dictionary",
]

EMULATED_EDS = Path(__file__).with_name("parapose-cia402.eds")
"""The emulated drive's EDS (package data)."""

CONTROLWORD = 0x6040
STATUSWORD = 0x6041
TARGET_POSITION = 0x607A
POSITION_ACTUAL = 0x6064

REQUIRED_OBJECTS: dict[int, str] = {
    0x1000: "device type",
    0x1017: "producer heartbeat time",
    0x1400: "RPDO1 communication parameter",
    0x1600: "RPDO1 mapping parameter",
    0x1800: "TPDO1 communication parameter",
    0x1A00: "TPDO1 mapping parameter",
    CONTROLWORD: "controlword",
    STATUSWORD: "statusword",
    0x6060: "modes of operation",
    0x6061: "modes of operation display",
    POSITION_ACTUAL: "position actual value",
    TARGET_POSITION: "target position",
}
"""The objects the driver writes, maps or reads: an EDS without one is refused, naming it."""

CONSUMER_HEARTBEAT = 0x1016
"""Consumer heartbeat time: the drive watches the master's heartbeat (``DriveSettings.watch_master``)."""
ABORT_CONNECTION = 0x6007
"""Abort connection option code: the drive's reaction to a lost master heartbeat (3: quick stop)."""

OPTIONAL_OBJECTS: dict[int, str] = {
    0x1006: "communication cycle period",
    0x603F: "error code",
    0x60C2: "interpolation time period",
    0x6502: "supported drive modes",
    ABORT_CONNECTION: "abort connection option code",
}
"""The objects the driver uses when the EDS has them (written or read, else skipped)."""


def load_object_dictionary(
    eds: str | os.PathLike[str], node_id: int, *, watch_master: bool = True
) -> ObjectDictionary:
    """The object dictionary of the drive at ``node_id`` (``$NODEID`` resolved) from the EDS file; with
    ``watch_master`` it must have the consumer heartbeat time 0x1016 too.

    Raises
    ------
    DriveError
        ``eds_unreadable`` (no such file, not an EDS), ``eds_object_missing`` (naming the object).
    """
    import canopen  # here: a run file that names no CANopen drive does not load python-can

    path = Path(eds)
    if not path.is_file():
        raise DriveError(f"EDS {path}: no such file; give the drive's EDS file", code="eds_unreadable")
    try:
        dictionary = canopen.import_od(os.fspath(path), node_id)
    except Exception as error:  # the EDS parser's failures (configparser, ValueError, KeyError) vary
        raise DriveError(
            f"EDS {path} does not read as an EDS ({type(error).__name__}: {error})", code="eds_unreadable"
        ) from None
    for index, name in REQUIRED_OBJECTS.items():
        if index not in dictionary:
            raise DriveError(
                f"EDS {path} has no object 0x{index:04X} ({name}); the CiA 402 driver needs it "
                '(docs/canopen.md, "The EDS"): use the drive\'s own EDS, or add the object',
                code="eds_object_missing",
            )
    if watch_master and CONSUMER_HEARTBEAT not in dictionary:
        raise DriveError(
            f"EDS {path} has no object 0x1016 (consumer heartbeat time): the drive cannot watch the "
            "master's heartbeat, so a master that dies would leave it enabled; use the drive's own EDS, "
            "or set drives_watch_master = false in [actuators] and guard the drives otherwise (an enable "
            "input wired to a watchdog)",
            code="eds_object_missing",
        )
    return dictionary
