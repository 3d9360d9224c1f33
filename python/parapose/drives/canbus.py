"""The CANopen side of the CiA 402 driver: the bus, one ``canopen.RemoteNode`` per drive, their
configuration by SDO, the synchronous cycle (RPDOs → SYNC → the TPDOs of that SYNC) and the CiA 402
state machine walked by statusword (``docs/canopen.md``).

:class:`DriveSet` holds no reference to the driver that owns it, so the driver's finalizer can shut
the drives down (quick stop, disable, NMT pre-operational) when the driver is dropped.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import canopen
from canopen.nmt import NMT_STATES
from canopen.pdo import PdoMap
from canopen.profiles.p402 import State402
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from .eds import (
    ABORT_CONNECTION,
    CONSUMER_HEARTBEAT,
    CONTROLWORD,
    POSITION_ACTUAL,
    STATUSWORD,
    TARGET_POSITION,
    load_object_dictionary,
)
from .errors import DriveError

__all__ = ["CSP", "DriveSet", "DriveSettings", "state_name"]

CSP = 8
"""Modes of operation 0x6060: cyclic synchronous position."""
SYNCHRONOUS = 1
"""PDO transmission type: synchronous, every SYNC (a TPDO sent, an RPDO applied at the SYNC)."""
QUICK_STOP = State402.CW_QUICK_STOP
ENABLE_OPERATION = State402.CW_OPERATION_ENABLED
DISABLE_VOLTAGE = State402.CW_DISABLE_VOLTAGE
FAULT_RESET = State402.CW_SWITCH_ON_DISABLED
"""Controlword bit 7 (its rising edge resets a fault)."""
OPERATIONAL = 0x05
"""NMT state operational, as a heartbeat carries it."""
FAULT_RESETS = 3
"""Fault resets tried before a drive that stays in FAULT is refused."""
ABORT_QUICK_STOP = 3
"""Abort connection option code 0x6007 = 3: a drive that loses the master's heartbeat quick-stops."""


def state_name(statusword: int) -> str:
    """The CiA 402 state a statusword shows (canopen's ``State402.SW_MASK``), ``"UNKNOWN"`` else."""
    for name, (mask, bits) in State402.SW_MASK.items():
        if statusword & mask == bits:
            return name
    return "UNKNOWN"


@dataclass(frozen=True)
class DriveSettings:
    """How to reach and configure the drives (SI: s, bit/s).

    Attributes
    ----------
    interface, channel : str
        python-can's interface (``"socketcan"``, ``"virtual"``, ``"pcan"``...) and channel (``"can0"``).
    bitrate : int
        bit/s (SocketCAN takes the bitrate from ``ip link``, not from here).
    eds : Path
        The drives' EDS.
    node_ids : tuple of 6 int
        Node ids, actuator 1 first.
    cycle_s : float
        The SYNC period (the loop's), written to 0x1006 and 0x60C2 when the EDS has them.
    heartbeat_period_s, heartbeat_timeout_s : float
        The heartbeat period of the drives (0x1017) and of the master, and how old the last heartbeat
        may be: the master's of each drive, and each drive's of the master's (0x1016).
    master_node_id : int
        The node id whose heartbeat the master produces (1-127, not a drive's).
    watch_master : bool
        Each drive watches the master's heartbeat (consumer heartbeat time 0x1016) and quick-stops
        (0x6007 = 3, where the EDS has it) when it is lost: a master process killed, hung or cut off
        leaves no drive enabled.
    enable_timeout_s : float
        How long the drives may take from NMT operational to OPERATION ENABLED (fault reset included).
    sdo_timeout_s : float
        How long one SDO may take.
    """

    interface: str
    channel: str
    bitrate: int
    eds: Path
    node_ids: tuple[int, ...]
    cycle_s: float
    heartbeat_period_s: float = 0.05
    heartbeat_timeout_s: float = 0.15
    master_node_id: int = 127
    watch_master: bool = True
    enable_timeout_s: float = 2.0
    sdo_timeout_s: float = 0.3


class _Node:
    """One drive: its RemoteNode and the PDO variables of the cycle."""

    def __init__(self, joint: int, node: canopen.RemoteNode) -> None:
        self.joint, self.node = joint, node
        self.label = f"drive {joint + 1} (node {node.id})"
        self.rpdo: PdoMap = node.rpdo[1]
        self.tpdo: PdoMap = node.tpdo[1]
        self.controlword: Any = None
        self.target: Any = None
        self.status_variable: Any = None
        self.position_variable: Any = None
        self.statusword = 0
        self.position_counts = 0
        self.heartbeat_state: int | None = None
        """The NMT state of the drive's latest heartbeat (not the master's assumption after a command)."""


def _interpolation_period(cycle_s: float) -> tuple[int, int]:
    """0x60C2's (value, index): ``cycle_s = value · 10^index`` s, value ≤ 255 — the coarsest exact
    index from ms down (1 ms = (1, -3)), else the finest that fits (3.33 ms = (33, -4))."""
    fitting = [(round(cycle_s / 10.0**index), index) for index in (-3, -4, -5, -6, -2, -1, 0)]
    fitting = [(value, index) for value, index in fitting if 1 <= value <= 255]
    for value, index in fitting:
        if math.isclose(value * 10.0**index, cycle_s, rel_tol=1e-6):
            return value, index
    return max(fitting, key=lambda pair: pair[0]) if fitting else (255, 0)


class DriveSet:
    """The six drives on one bus, from NMT pre-operational to OPERATION ENABLED and back.

    Raises
    ------
    DriveError
        On construction: ``bus_unavailable``, ``eds_unreadable``, ``eds_object_missing``, ``no_answer``,
        ``not_cia402``, ``mode_refused``, ``heartbeat_lost``, ``enable_timeout``, ``drive_fault`` — the
        drives already configured are disabled and the bus is closed first.
    """

    def __init__(self, settings: DriveSettings) -> None:
        self.settings = settings
        self.closed = False
        self.final_states: list[str] = []
        self.shutdown_error: str | None = None
        self._arrived = 0
        self._seen = [False] * len(settings.node_ids)
        self._condition = threading.Condition()
        if settings.master_node_id in settings.node_ids or not 1 <= settings.master_node_id <= 127:
            raise DriveError(
                f"master_node_id = {settings.master_node_id}: give a node id in 1-127 that no drive has "
                f"(the drives are {list(settings.node_ids)})",
                code="invalid_node_ids",
            )
        dictionaries = [
            load_object_dictionary(settings.eds, node_id, watch_master=settings.watch_master)
            for node_id in settings.node_ids
        ]
        self.network = canopen.Network()
        try:
            self.network.connect(
                interface=settings.interface, channel=settings.channel, bitrate=settings.bitrate
            )
        except Exception as error:  # python-can's failures to open differ per interface
            raise DriveError(
                f"CAN bus {settings.interface}:{settings.channel} does not open ({type(error).__name__}: "
                f"{error}); check the interface and channel (for SocketCAN: ip link set can0 up type can "
                "bitrate 1000000)",
                code="bus_unavailable",
            ) from None
        self.nodes: list[_Node] = []
        # The master's heartbeat (NMT operational), from python-can's own periodic sender: it goes on
        # while this process lives and stops with it, whatever the loop does.
        self.master_heartbeat = self.network.send_periodic(
            0x700 + settings.master_node_id, bytes([OPERATIONAL]), settings.heartbeat_period_s
        )
        try:
            for joint, (node_id, dictionary) in enumerate(zip(settings.node_ids, dictionaries, strict=True)):
                node = canopen.RemoteNode(node_id, dictionary)
                node.sdo.RESPONSE_TIMEOUT = settings.sdo_timeout_s
                self.network.add_node(node)
                self.nodes.append(_Node(joint, node))
                node.nmt.add_heartbeat_callback(functools.partial(self._on_heartbeat, joint))
            for drive in self.nodes:
                self._configure(drive)
            for drive in self.nodes:
                drive.node.nmt.state = "OPERATIONAL"
            self._enable()
        except BaseException:
            self.shutdown()
            raise

    # -- configuration ---------------------------------------------------------------------

    def _sdo(
        self,
        drive: _Node,
        index: int,
        subindex: int | None = None,
        value: int | None = None,
        refused: str = "sdo_refused",
    ) -> int:
        """Read (``value`` None) or write one object by SDO; a refusal (code ``refused``) or no answer
        (``no_answer``) names the drive and the object."""
        where = f"0x{index:04X}" + ("" if subindex is None else f":{subindex}")
        variable = drive.node.sdo[index] if subindex is None else drive.node.sdo[index][subindex]
        try:
            if value is None:
                return int(variable.raw)
            variable.raw = value
            return value
        except SdoAbortedError as error:
            raise DriveError(f"{drive.label} refused {where} = {value}: {error}", code=refused) from None
        except SdoCommunicationError as error:
            raise DriveError(
                f"{drive.label} does not answer SDO {where} ({error}); check its node id, the bitrate, the "
                "wiring and the termination, and that it is powered",
                code="no_answer",
            ) from None

    def _configure(self, drive: _Node) -> None:
        """NMT pre-operational; device type, CSP, cycle period, heartbeat, the PDO mapping — by SDO."""
        settings, dictionary = self.settings, drive.node.object_dictionary
        drive.node.nmt.state = "PRE-OPERATIONAL"
        device_type = self._sdo(drive, 0x1000)
        if device_type & 0xFFFF != 402:
            raise DriveError(
                f"{drive.label}: device type 0x1000 = 0x{device_type:08X} is not a CiA 402 drive "
                "(profile 402 in its low 16 bits); check the node id",
                code="not_cia402",
            )
        if 0x6502 in dictionary and not self._sdo(drive, 0x6502) & (1 << (CSP - 1)):
            raise DriveError(
                f"{drive.label}: supported drive modes 0x6502 has no cyclic synchronous position (bit 7); "
                "the driver runs CSP only",
                code="mode_refused",
            )
        self._sdo(drive, 0x6060, value=CSP, refused="mode_refused")
        if 0x1006 in dictionary:
            self._sdo(drive, 0x1006, value=round(settings.cycle_s * 1e6))
        if 0x60C2 in dictionary:
            value, index = _interpolation_period(settings.cycle_s)
            self._sdo(drive, 0x60C2, 1, value)
            self._sdo(drive, 0x60C2, 2, index)
        self._sdo(drive, 0x1017, value=max(1, round(settings.heartbeat_period_s * 1e3)))
        if settings.watch_master:
            watch = settings.master_node_id << 16 | max(1, round(settings.heartbeat_timeout_s * 1e3))
            self._sdo(drive, CONSUMER_HEARTBEAT, 1, watch)
            if ABORT_CONNECTION in dictionary:
                self._sdo(drive, ABORT_CONNECTION, value=ABORT_QUICK_STOP)
        try:
            self._map(drive)
        except SdoCommunicationError as error:
            raise DriveError(f"{drive.label} does not answer SDO ({error})", code="no_answer") from None
        except SdoAbortedError as error:
            raise DriveError(
                f"{drive.label} refused the PDO mapping (RPDO1: 0x6040 + 0x607A, TPDO1: 0x6041 + 0x6064): "
                f"{error}",
                code="sdo_refused",
            ) from None
        mode = self._sdo(drive, 0x6061)
        if mode != CSP:
            raise DriveError(
                f"{drive.label}: modes of operation display 0x6061 = {mode} after 0x6060 = {CSP}; the drive "
                "did not take cyclic synchronous position",
                code="mode_refused",
            )

    def _map(self, drive: _Node) -> None:
        """RPDO1 = controlword + target position, TPDO1 = statusword + position actual, both
        synchronous; every other PDO of the EDS disabled (no traffic the cycle does not read)."""
        for maps in (drive.node.rpdo, drive.node.tpdo):
            for number, pdo in maps.items():
                pdo.read(from_od=True)
                if number != 1 and pdo.enabled:
                    pdo.enabled = False
                    pdo.save()
        for pdo, objects in (
            (drive.rpdo, (CONTROLWORD, TARGET_POSITION)),
            (drive.tpdo, (STATUSWORD, POSITION_ACTUAL)),
        ):
            pdo.clear()
            for index in objects:
                pdo.add_variable(index)
            pdo.trans_type = SYNCHRONOUS
            pdo.enabled = True
            pdo.save()
        drive.controlword, drive.target = drive.rpdo[CONTROLWORD], drive.rpdo[TARGET_POSITION]
        drive.controlword.raw, drive.target.raw = DISABLE_VOLTAGE, 0
        drive.status_variable, drive.position_variable = drive.tpdo[STATUSWORD], drive.tpdo[POSITION_ACTUAL]
        drive.tpdo.add_callback(functools.partial(self._on_tpdo, drive.joint))

    # -- the cycle ---------------------------------------------------------------------------

    def _on_heartbeat(self, joint: int, state: int) -> None:
        self.nodes[joint].heartbeat_state = state

    def _on_tpdo(self, joint: int, _pdo: PdoMap) -> None:
        """A drive's TPDO (the notifier thread): keep its statusword and position, the first of this SYNC."""
        drive = self.nodes[joint]
        with self._condition:
            if self._seen[joint]:
                return
            drive.statusword = int(drive.status_variable.raw)
            drive.position_counts = int(drive.position_variable.raw)
            self._seen[joint] = True
            self._arrived += 1
            if self._arrived == len(self.nodes):
                self._condition.notify()

    def cycle(self, timeout_s: float, transmit: bool = True) -> bool:
        """Send the RPDOs (``transmit``), one SYNC, and wait up to ``timeout_s`` for every drive's TPDO of
        it; whether all came. Past the deadline it still looks once: the GIL may have been away."""
        with self._condition:
            self._arrived = 0
            self._seen = [False] * len(self.nodes)
        if transmit:
            for drive in self.mapped():
                drive.rpdo.transmit()
        self.network.sync.transmit()
        deadline_s = time.monotonic() + timeout_s
        with self._condition:
            while self._arrived < len(self.nodes):
                remaining_s = deadline_s - time.monotonic()
                if remaining_s <= 0.0:
                    break
                self._condition.wait(remaining_s)
            return self._arrived == len(self.nodes)

    def mapped(self) -> list[_Node]:
        """The drives whose PDOs are mapped (all of them once the construction got that far)."""
        return [drive for drive in self.nodes if drive.controlword is not None]

    def states(self) -> list[str]:
        """Each drive's CiA 402 state by its latest statusword."""
        return [state_name(drive.statusword) for drive in self.nodes]

    def heartbeat_fault(self, now_s: float) -> str | None:
        """What is wrong with the heartbeats at ``now_s`` (``time.time()``), or None."""
        for drive in self.nodes:
            nmt = drive.node.nmt
            if nmt.timestamp is None or now_s - nmt.timestamp > self.settings.heartbeat_timeout_s:
                age = (
                    "none received"
                    if nmt.timestamp is None
                    else f"the last {now_s - nmt.timestamp:.3f} s ago"
                )
                return (
                    f"{drive.label}: heartbeat lost ({age}, timeout "
                    f"{self.settings.heartbeat_timeout_s:g} s); "
                    "check its power and the bus"
                )
            if drive.heartbeat_state != OPERATIONAL:
                code = drive.heartbeat_state or 0
                state = NMT_STATES.get(code, f"0x{code:02X}")
                return f"{drive.label}: its heartbeat says NMT {state}, not OPERATIONAL"
        return None

    def _walk(self, done: Any, command: Any, timeout_s: float) -> bool:
        """Cycle at the SYNC period, each drive's controlword ``command(drive, state)``, until
        ``done(states)`` or ``timeout_s``; whether it got there."""
        period_s = self.settings.cycle_s
        deadline_s = time.monotonic() + timeout_s
        while True:
            start_s = time.monotonic()
            complete = self.cycle(max(period_s, 0.02), transmit=False)
            states = self.states()
            if complete and done(states):
                return True
            if time.monotonic() > deadline_s:
                return False
            for drive, state in zip(self.nodes, states, strict=True):
                if drive.controlword is None:  # not mapped (its configuration failed)
                    continue
                drive.controlword.raw = command(drive, state)
                if state != "OPERATION ENABLED":  # enable where it stands: no jump
                    drive.target.raw = drive.position_counts
                drive.rpdo.transmit()
            time.sleep(max(0.0, period_s - (time.monotonic() - start_s)))

    def _enable(self) -> None:
        """Fault reset where faulted, then shutdown → switch on → enable operation, checked by statusword."""
        settings = self.settings
        heartbeat_by_s = time.monotonic() + settings.enable_timeout_s  # an OPERATIONAL heartbeat from each
        while (fault := self.heartbeat_fault(time.time())) is not None and time.monotonic() < heartbeat_by_s:
            time.sleep(settings.heartbeat_period_s / 4)
        if fault is not None:
            raise DriveError(fault, code="heartbeat_lost")
        resets = [0] * len(self.nodes)

        def command(drive: _Node, state: str) -> int:
            if state == "FAULT":  # the reset acts on bit 7's rising edge: alternate 0 and bit 7
                resets[drive.joint] += drive.controlword.raw != FAULT_RESET
                return DISABLE_VOLTAGE if drive.controlword.raw == FAULT_RESET else FAULT_RESET
            following = State402.next_state_indirect(state)
            return State402.TRANSITIONTABLE.get((state, following), ENABLE_OPERATION)

        def enabled(states: list[str]) -> bool:
            return all(state == "OPERATION ENABLED" for state in states)

        def given_up(states: list[str]) -> bool:  # a fault that FAULT_RESETS resets did not clear
            return any(
                state == "FAULT" and count > FAULT_RESETS for state, count in zip(states, resets, strict=True)
            )

        self._walk(lambda states: enabled(states) or given_up(states), command, settings.enable_timeout_s)
        states = self.states()
        if enabled(states):
            return
        lines = []
        for drive, state in zip(self.nodes, states, strict=True):
            if state == "OPERATION ENABLED":
                continue
            detail = f"{drive.label} is in {state} (statusword 0x{drive.statusword:04X})"
            if state == "FAULT" and 0x603F in drive.node.object_dictionary:
                detail += f", error code 0x603F = 0x{self._sdo(drive, 0x603F):04X}"
            lines.append(detail)
        if any(s == "FAULT" for s in states):
            raise DriveError(
                f"{'; '.join(lines)}: {FAULT_RESETS} fault resets did not clear it; clear the cause "
                "on the drive (its software or front panel) and start again",
                code="drive_fault",
            )
        raise DriveError(
            f"{'; '.join(lines)}: not OPERATION ENABLED within {settings.enable_timeout_s:g} s; check its "
            "enable input (STO), its DC link voltage and its error log",
            code="enable_timeout",
        )

    # -- the end ---------------------------------------------------------------------------

    def quick_stop(self) -> None:
        """Controlword quick stop to every drive (the RPDO only: the next SYNC applies it)."""
        for drive in self.mapped():
            drive.controlword.raw = QUICK_STOP

    def shutdown(self) -> None:
        """Quick stop, then disable voltage, then NMT pre-operational, then close the bus — each step
        attempted whatever the previous one did (the first failure in ``shutdown_error``). Idempotent."""
        if self.closed:
            return
        self.closed = True
        stopped = ("QUICK STOP ACTIVE", "SWITCH ON DISABLED", "FAULT", "NOT READY TO SWITCH ON")
        steps: list[Callable[[], object]] = []
        if self.mapped() and self.network.bus is not None:
            steps = [
                lambda: self._walk(
                    lambda states: all(s in stopped for s in states), lambda d, s: QUICK_STOP, 1.0
                ),
                lambda: self._walk(
                    lambda states: all(s not in ("QUICK STOP ACTIVE", "OPERATION ENABLED") for s in states),
                    lambda d, s: DISABLE_VOLTAGE,
                    1.0,
                ),
            ]
        if self.settings.watch_master and self.mapped() and self.network.bus is not None:
            steps.append(self._unwatch_master)  # the master's heartbeat stops next, on purpose
        for step in [*steps, self._pre_operational]:
            try:
                step()
            except Exception as error:  # the bus may be gone: note it, and try the next step all the same
                self.shutdown_error = self.shutdown_error or f"{type(error).__name__}: {error}"
        self.final_states = self.states()
        self.master_heartbeat.stop()
        self.network.disconnect()

    def _unwatch_master(self) -> None:
        """Consumer heartbeat time 0 on every drive: the master's heartbeat ends with the run."""
        for drive in self.mapped():
            self._sdo(drive, CONSUMER_HEARTBEAT, 1, 0)

    def _pre_operational(self) -> None:
        for drive in self.nodes:
            drive.node.nmt.state = "PRE-OPERATIONAL"
