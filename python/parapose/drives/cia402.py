"""The CiA 402 actuator driver: six CANopen servo drives in cyclic synchronous position (CSP).

A Python actuator driver (``docs/actuator-driver.md``) on the ``canopen`` and ``python-can`` libraries;
``[actuators] kind = "canopen"`` in a run file builds it (``docs/canopen.md``). On construction it opens
the bus, builds one ``RemoteNode`` per joint from the EDS, configures each drive by SDO in NMT
pre-operational (CSP, the cycle period, the producer heartbeat, RPDO1 = controlword + target position,
TPDO1 = statusword + position actual, both synchronous), starts them (NMT operational) and walks the
CiA 402 state machine to OPERATION ENABLED (fault reset first where faulted) — every refusal a
:class:`~parapose.drives.errors.DriveError` naming the drive and its state, the drives left disabled.

Each :meth:`Cia402Driver.exchange` writes the six target positions (counts) into the RPDOs, sends them
and one SYNC, and waits for the six TPDOs of that SYNC: the joint angles (rad) and the flags (any
drive's statusword fault bit → ``fault``, internal limit → ``at_limit``, a drive not in OPERATION
ENABLED → ``stopped``); a TPDO missing in time is ``None`` (a missed reply). A heartbeat lost (or a
drive leaving NMT operational) raises — a device fault, the run's controlled stop — and from then on
every exchange sends the quick stop to all six. :meth:`~Cia402Driver.close` (also when the driver is
dropped, or the interpreter exits) quick-stops, disables and sets the drives NMT pre-operational.

The master produces a heartbeat of its own (node ``master_node_id``, from python-can's periodic sender)
and each drive watches it (consumer heartbeat time 0x1016, quick stop on its loss by 0x6007 = 3): a
Parapose killed by ``kill -9``, hung, or cut off the bus leaves no drive enabled for longer than the
heartbeat timeout. A clean close sets 0x1016 back to 0 before the heartbeat stops.
"""

from __future__ import annotations

import os
import time
import weakref
from collections.abc import Sequence
from pathlib import Path

from .canbus import DriveSet, DriveSettings
from .eds import EMULATED_EDS
from .errors import DriveError
from .scaling import JointScaling

__all__ = ["Cia402Driver"]

Reply = tuple[tuple[float, ...], None, int] | None
"""``(angles_rad (6,), None, flags)``, or None: a TPDO missing in time."""

FAULT_FLAG, AT_LIMIT_FLAG, STOPPED_FLAG = 0x01, 0x02, 0x04
"""The actuator state's flags (``docs/actuator-driver.md``)."""
FAULT_BIT, INTERNAL_LIMIT_BIT = 0x0008, 0x0800
"""Statusword bits: fault (3), internal limit active (11)."""
ENABLED_MASK, ENABLED = 0x006F, 0x0027
"""Statusword mask and value of OPERATION ENABLED."""


class Cia402Driver:
    """Six CiA 402 drives on one CAN bus as the run's actuators (CSP).

    Parameters
    ----------
    node_ids : sequence of 6 int
        The drives' node ids, actuator 1 first (1-127, distinct).
    counts_per_rev : sequence of 6 int
        Encoder counts per motor revolution.
    cycle_s : float
        The SYNC period, s: the loop's period (``1 / loop.rate_hz``).
    interface, channel : str
        python-can's interface and channel (``"socketcan"``, ``"can0"``; ``"virtual"`` for the emulator).
    bitrate : int
        bit/s.
    eds : path
        The drives' EDS (default: the emulated drive's).
    direction, zero_offset_counts, ratio : sequence of 6
        The scaling (:class:`~parapose.drives.scaling.JointScaling`).
    heartbeat_period_s, heartbeat_timeout_s, enable_timeout_s, sdo_timeout_s : float
        s (:class:`~parapose.drives.canbus.DriveSettings`).
    master_node_id : int
        The node id of the master's heartbeat (127; not a drive's).
    watch_master : bool
        Each drive watches the master's heartbeat and quick-stops when it is lost (0x1016, 0x6007).

    Raises
    ------
    DriveError
        The drives cannot be brought to OPERATION ENABLED (the code says why).
    InvalidInputError
        A scaling value is wrong.
    """

    def __init__(
        self,
        node_ids: Sequence[int],
        counts_per_rev: Sequence[int],
        cycle_s: float,
        *,
        interface: str = "socketcan",
        channel: str = "can0",
        bitrate: int = 1_000_000,
        eds: str | os.PathLike[str] = EMULATED_EDS,
        direction: Sequence[int] = (1,) * 6,
        zero_offset_counts: Sequence[int] = (0,) * 6,
        ratio: Sequence[float] = (1.0,) * 6,
        heartbeat_period_s: float = 0.05,
        heartbeat_timeout_s: float = 0.15,
        master_node_id: int = 127,
        watch_master: bool = True,
        enable_timeout_s: float = 2.0,
        sdo_timeout_s: float = 0.3,
    ) -> None:
        if len(node_ids) != 6 or len(set(node_ids)) != 6 or not all(1 <= n <= 127 for n in node_ids):
            raise DriveError(
                f"node_ids = {list(node_ids)}: give 6 distinct node ids in 1-127, actuator 1 first",
                code="invalid_node_ids",
            )
        self.scaling = JointScaling(
            tuple(int(c) for c in counts_per_rev),
            tuple(int(d) for d in direction),
            tuple(int(z) for z in zero_offset_counts),
            tuple(float(r) for r in ratio),
        )
        self.settings = DriveSettings(
            interface=interface,
            channel=channel,
            bitrate=int(bitrate),
            eds=Path(eds),
            node_ids=tuple(int(n) for n in node_ids),
            cycle_s=float(cycle_s),
            heartbeat_period_s=heartbeat_period_s,
            heartbeat_timeout_s=heartbeat_timeout_s,
            master_node_id=int(master_node_id),
            watch_master=bool(watch_master),
            enable_timeout_s=enable_timeout_s,
            sdo_timeout_s=sdo_timeout_s,
        )
        self.exchanges = self.replies = self.timeouts = 0
        self.halt_reason: str | None = None
        self._drives = DriveSet(self.settings)
        self._finalizer = weakref.finalize(self, self._drives.shutdown)

    @property
    def drives(self) -> DriveSet:
        """The drives on the bus (their states, the bus)."""
        return self._drives

    @property
    def stats(self) -> dict[str, int]:
        """Exchanges (read_state included), complete replies, cycles with a TPDO missing."""
        return {"exchanges": self.exchanges, "replies": self.replies, "timeouts": self.timeouts}

    def read_state(self, timeout_s: float) -> Reply:
        """The drives' state: one SYNC (the RPDOs unchanged: each drive keeps its target)."""
        return self._cycle(timeout_s, transmit=False)

    def exchange(self, sequence: int, mode: str, values: Sequence[float], timeout_s: float) -> Reply:
        """Six joint setpoints (rad) as target positions, one SYNC, the six TPDOs of it.

        Raises
        ------
        DriveError
            ``mode_refused`` (``mode`` is not ``"setpoint"``: the driver runs CSP only),
            ``heartbeat_lost``, ``driver_closed``.
        """
        if mode != "setpoint":
            raise DriveError(
                f'mode "{mode}": the CiA 402 driver runs cyclic synchronous position only; set '
                '[loop] mode = "setpoint"',
                code="mode_refused",
            )
        if self.halt_reason is None:
            counts = [self.scaling.counts(joint, value) for joint, value in enumerate(values)]
            for drive, target in zip(self._drives.nodes, counts, strict=True):
                drive.target.raw = target
        return self._cycle(timeout_s, transmit=True)

    def _cycle(self, timeout_s: float, transmit: bool) -> Reply:
        drives = self._drives
        if drives.closed:
            raise DriveError(
                "the CiA 402 driver is closed; make a new one for the next run", code="driver_closed"
            )
        self.exchanges += 1
        if self.halt_reason is None:
            self.halt_reason = drives.heartbeat_fault(time.time())
            if self.halt_reason is not None:
                drives.quick_stop()
        if self.halt_reason is not None:
            drives.cycle(timeout_s, transmit=True)  # the quick stop, to every drive
            raise DriveError(f"{self.halt_reason}; all drives quick-stopped", code="heartbeat_lost")
        if not drives.cycle(timeout_s, transmit):
            self.timeouts += 1
            return None
        self.replies += 1
        flags = 0
        counts = []
        for drive in drives.nodes:
            statusword = drive.statusword
            counts.append(drive.position_counts)
            flags |= FAULT_FLAG if statusword & FAULT_BIT else 0
            flags |= AT_LIMIT_FLAG if statusword & INTERNAL_LIMIT_BIT else 0
            flags |= STOPPED_FLAG if statusword & ENABLED_MASK != ENABLED else 0
        return self.scaling.all_angles_rad(counts), None, flags

    def close(self) -> None:
        """Quick stop, disable, NMT pre-operational, close the bus (idempotent)."""
        self._finalizer()

    def __enter__(self) -> Cia402Driver:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
