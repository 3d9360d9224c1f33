"""The CiA 402 driver's refusals and faults: one class, a stable ``code`` each."""

from __future__ import annotations

from ..errors import ParaposeError

__all__ = ["DriveError"]


class DriveError(ParaposeError, RuntimeError):
    """The CANopen drives refused, faulted or went silent; the message names the drive (its joint and
    node id), its state and what to change.

    ``code``: ``bus_unavailable`` (the CAN interface does not open), ``eds_object_missing``,
    ``eds_unreadable``, ``invalid_node_ids``, ``no_answer`` (a drive does not answer SDO), ``sdo_refused``
    (an SDO write aborted, the PDO mapping refused), ``not_cia402``, ``mode_refused``
    (CSP not supported or not accepted, or voltage mode asked for), ``enable_timeout`` (a drive does not
    reach OPERATION ENABLED), ``drive_fault`` (a fault that a fault reset does not clear),
    ``heartbeat_lost``, ``driver_closed``.
    """

    code = "drive_error"
