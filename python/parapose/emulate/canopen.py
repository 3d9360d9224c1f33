"""Six emulated CiA 402 drives on a CAN bus, the robot emulator's plant behind their position loop.

:class:`EmulatedDrives` puts six ``canopen.LocalNode`` drives, each built from the emulated drive's
EDS (``parapose/drives/parapose-cia402.eds``), on a python-can bus (``virtual`` by default: an
in-process bus, so the drives run in the process of the run that talks to them, on the notifier
thread of their own ``canopen.Network``; with SocketCAN ``vcan0`` they could be another process). The
master configures them by SDO (modes of operation, PDO mapping, heartbeat time, cycle period) as it
would a real drive; each drive keeps the CiA 402 state machine (controlword 0x6040 → statusword
0x6041: fault reset, shutdown, switch on, enable operation, disable, quick stop) and, at each SYNC
while NMT operational:

1. reads its RPDO (controlword, target position) and steps its state machine;
2. the six drives send one actuator command to the robot emulator (``parapose.emulate.robot``, the
   actuator UDP protocol of ``docs/wire-formats.md``): the target positions as joint setpoints (rad)
   of the drives in OPERATION ENABLED, the last commanded angle held for the others (as a brake would);
   a state query when no drive was ever enabled;
3. puts the robot's angles, in counts, and its statusword in its TPDO and sends it.

Each drive watches the master's heartbeat once the master sets its consumer heartbeat time (0x1016:1,
CiA 301: master node id << 16 | ms; watching starts at the first heartbeat): when no heartbeat came for
that long, it sends an EMCY (0x8130, heartbeat error) and reacts by its abort connection option code
0x6007 (1 fault, 2 disable voltage, 3 quick stop, 0 none), on a thread of its own, SYNC or not.

Fault injection for the tests (:class:`DriveFaults`): a drive that faults after a number of SYNCs, one
whose heartbeat stops, one that never enables, one in fault at power-on (a fault reset clears it) or
with a fault that no reset clears.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import canopen
import numpy as np
from canopen.sdo import SdoAbortedError

from ..drives.eds import CONTROLWORD, EMULATED_EDS, POSITION_ACTUAL, STATUSWORD, TARGET_POSITION
from ..drives.scaling import JointScaling
from ..errors import ProtocolError
from ..protocol import ACTUATOR_STATE_LEN, ActuatorCommand, ActuatorState

__all__ = ["STATUSWORDS", "DriveFaults", "EmulatedDrives"]

STATUSWORDS: dict[str, int] = {
    "NOT READY TO SWITCH ON": 0x0000,
    "SWITCH ON DISABLED": 0x0040,
    "READY TO SWITCH ON": 0x0031,
    "SWITCHED ON": 0x0033,
    "OPERATION ENABLED": 0x0037,
    "QUICK STOP ACTIVE": 0x0017,
    "FAULT REACTION ACTIVE": 0x001F,
    "FAULT": 0x0008,
}
"""The statusword of each CiA 402 state (bits 0-6; bit 4 voltage enabled), before the remote bit 9; the
state names are canopen's (``canopen.profiles.p402.State402.SW_MASK``)."""

REMOTE = 0x0200
FOLLOWS_COMMAND = 0x1000
"""CSP's statusword bit 12: the drive follows the command value."""
INTERNAL_LIMIT = 0x0800
FAULT_RESET = 0x0080
FAULT_ERROR_CODE = 0x8611
"""The error code (0x603F, EMCY) of an injected fault: following error (CiA 402)."""
CSP = 8
HEARTBEAT_ERROR = 0x8130
"""The EMCY error code of a lost heartbeat (CiA 301: life guard or heartbeat error)."""
WATCH_POLL_S = 0.005
"""How often the drives check the master's heartbeat age, s."""


def next_state(state: str, controlword: int, previous: int, *, can_enable: bool, resettable: bool) -> str:
    """The CiA 402 state after ``controlword`` (``previous`` the one before it, for the fault reset's
    rising edge); quick stop option code 6: a quick stop stays in QUICK STOP ACTIVE."""
    if state == "FAULT REACTION ACTIVE":
        return "FAULT"
    if state == "FAULT":
        edge = controlword & FAULT_RESET and not previous & FAULT_RESET
        return "SWITCH ON DISABLED" if edge and resettable else "FAULT"
    if state == "NOT READY TO SWITCH ON":
        return "SWITCH ON DISABLED"
    disable_voltage = not controlword & 0x02
    quick_stop = controlword & 0x06 == 0x02
    shutdown = controlword & 0x07 == 0x06
    switch_on = controlword & 0x0F == 0x07
    enable = controlword & 0x0F == 0x0F
    if disable_voltage or (quick_stop and state != "OPERATION ENABLED"):
        return "SWITCH ON DISABLED"
    if state == "SWITCH ON DISABLED":
        return "READY TO SWITCH ON" if shutdown else state
    if shutdown:
        return "READY TO SWITCH ON"
    if state == "READY TO SWITCH ON":
        return "SWITCHED ON" if switch_on or enable else state
    if state == "SWITCHED ON":
        return "OPERATION ENABLED" if enable and can_enable else state
    if state == "OPERATION ENABLED":
        return "QUICK STOP ACTIVE" if quick_stop else "SWITCHED ON" if switch_on else state
    return "OPERATION ENABLED" if state == "QUICK STOP ACTIVE" and enable else state


@dataclass(frozen=True)
class DriveFaults:
    """Faults to inject, by drive index (0 = actuator 1).

    Attributes
    ----------
    fault_after_syncs : dict of int to int
        The drive goes to FAULT (through FAULT REACTION ACTIVE, an EMCY sent) at that SYNC count.
    heartbeat_stops_after_syncs : dict of int to int
        The drive stops producing its heartbeat at that SYNC count (its PDOs go on).
    never_enables : frozenset of int
        The drive ignores "enable operation" and stays in SWITCHED ON.
    faulted_at_start : frozenset of int
        The drive powers on in FAULT; a fault reset clears it.
    fault_stays : frozenset of int
        The drive powers on in FAULT and no fault reset clears it.
    """

    fault_after_syncs: dict[int, int] = field(default_factory=dict)
    heartbeat_stops_after_syncs: dict[int, int] = field(default_factory=dict)
    never_enables: frozenset[int] = frozenset()
    faulted_at_start: frozenset[int] = frozenset()
    fault_stays: frozenset[int] = frozenset()


class _Drive:
    """One emulated drive: its LocalNode and its CiA 402 state."""

    def __init__(
        self, index: int, node: canopen.LocalNode, faults: DriveFaults, on_watch: Callable[[int], None]
    ) -> None:
        self.index, self.node, self.on_watch = index, node, on_watch
        self.state = (
            "FAULT" if index in faults.faulted_at_start | faults.fault_stays else "SWITCH ON DISABLED"
        )
        self.resettable = index not in faults.fault_stays
        self.can_enable = index not in faults.never_enables
        self.controlword = 0
        self.position_counts = 0
        self.at_limit = False
        self.states: list[str] = [self.state]
        self.error_code = FAULT_ERROR_CODE if self.state == "FAULT" else 0
        self.pdo_ready = False
        self.watch: tuple[int, float] | None = None
        """The master's node id and the consumer heartbeat time, s (0x1016:1), or None."""
        self.master_seen_s: float | None = None
        """When the master's latest heartbeat came (``time.monotonic()``); None: not since watching."""
        self.abort_option = 1
        self.heartbeat_events = 0
        """Master heartbeats found lost."""
        node.add_read_callback(self.on_read)
        node.add_write_callback(self.on_write)

    @property
    def statusword(self) -> int:
        word = STATUSWORDS[self.state] | REMOTE
        if self.state == "OPERATION ENABLED":
            word |= FOLLOWS_COMMAND
        return word | (INTERNAL_LIMIT if self.at_limit else 0)

    def on_read(self, index: int, subindex: int, **_: Any) -> int | None:
        values = {STATUSWORD: self.statusword, POSITION_ACTUAL: self.position_counts, 0x603F: self.error_code}
        if index == 0x6061:
            return int.from_bytes(self.node.get_data(0x6060, 0), "little", signed=True)
        return values.get(index)

    def on_write(self, index: int, subindex: int, data: bytes, **_: Any) -> None:
        if index == 0x6060 and int.from_bytes(data, "little", signed=True) != CSP:
            raise SdoAbortedError(0x06090030)  # value range of parameter exceeded: CSP only
        if index == CONTROLWORD:
            self.command(int.from_bytes(data, "little"))
        if index == 0x1016 and subindex == 1:
            value = int.from_bytes(data, "little")
            master, time_ms = value >> 16 & 0x7F, value & 0xFFFF
            self.watch = (master, time_ms / 1e3) if master and time_ms else None
            self.master_seen_s = None
            if self.watch is not None:
                self.on_watch(master)
        if index == 0x6007:
            self.abort_option = int.from_bytes(data, "little", signed=True)

    def command(self, controlword: int) -> None:
        """Step the state machine with ``controlword``."""
        state = next_state(
            self.state, controlword, self.controlword, can_enable=self.can_enable, resettable=self.resettable
        )
        self.controlword = controlword
        self.enter(state)

    def enter(self, state: str) -> None:
        if state == "SWITCH ON DISABLED" and self.state == "FAULT":
            self.error_code = 0
        if state != self.state:
            self.states.append(state)
        self.state = state

    def check_master(self, now_s: float) -> None:
        """The consumer heartbeat: a master silent for longer than its time is an EMCY and the abort
        connection reaction (once, until the next heartbeat)."""
        if self.watch is None or self.master_seen_s is None or now_s - self.master_seen_s <= self.watch[1]:
            return
        self.master_seen_s = None
        self.heartbeat_events += 1
        self.node.emcy.send(HEARTBEAT_ERROR, 0x11)  # error register: generic + communication
        if self.abort_option == 1:
            self.fault()
        elif self.abort_option == 2:
            self.enter("SWITCH ON DISABLED")
        elif self.abort_option == 3:
            self.command(0x0002)  # quick stop: OPERATION ENABLED → QUICK STOP ACTIVE

    def fault(self) -> None:
        """The injected fault: FAULT REACTION ACTIVE now, FAULT at the next SYNC; an EMCY."""
        self.error_code = FAULT_ERROR_CODE
        self.enter("FAULT REACTION ACTIVE")
        self.node.emcy.send(FAULT_ERROR_CODE, 0x01)


class EmulatedDrives:
    """Six emulated CiA 402 drives in front of a robot emulator (``host:port`` of its actuator socket).

    Parameters
    ----------
    robot : str
        The robot emulator's actuator address, ``"127.0.0.1:9100"``.
    node_ids : sequence of 6 int
        The drives' node ids, actuator 1 first (1-127).
    scaling : JointScaling
        How the drives count (the same numbers the run file gives the driver).
    interface, channel, bitrate
        The python-can bus (``"virtual"``: in-process).
    eds : path
        The drives' EDS (default: the emulated drive's).
    faults : DriveFaults, optional
        Faults to inject.
    reply_timeout_s : float
        How long a SYNC waits for the robot emulator's answer, s; none in time: no TPDO this SYNC.
    """

    def __init__(
        self,
        robot: str,
        node_ids: Sequence[int],
        scaling: JointScaling,
        *,
        interface: str = "virtual",
        channel: str = "parapose-canopen",
        bitrate: int = 1_000_000,
        eds: str | Path = EMULATED_EDS,
        faults: DriveFaults | None = None,
        reply_timeout_s: float = 0.02,
    ) -> None:
        host, _, port = robot.rpartition(":")
        self.scaling, self.faults, self.reply_timeout_s = scaling, faults or DriveFaults(), reply_timeout_s
        self.syncs = self.commands = self.replies = self.missed_replies = 0
        self._sequence = 0
        self._held_rad: list[float] | None = None
        self._lock = threading.Lock()
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.connect((host, int(port)))
        self.network = canopen.Network()
        self.network.connect(interface=interface, channel=channel, bitrate=bitrate)
        self.drives = []
        self._watched: set[int] = set()
        for index, node_id in enumerate(node_ids):
            node = canopen.LocalNode(node_id, canopen.import_od(str(eds), node_id))
            self.network.add_node(node)
            self.drives.append(_Drive(index, node, self.faults, self._watch_master))
        self.network.subscribe(0x80, self._on_sync)
        self.network.subscribe(0, self._on_nmt)
        for drive, node_id in zip(self.drives, node_ids, strict=True):
            drive.node.nmt.state = "PRE-OPERATIONAL"
            self.network.send_message(0x700 + node_id, b"\x00")  # the boot-up message
        self._closing = threading.Event()
        self._watchdog = threading.Thread(target=self._watch_heartbeats, name="drives-watchdog", daemon=True)
        self._watchdog.start()

    @property
    def states(self) -> list[str]:
        """Each drive's CiA 402 state now, actuator 1 first."""
        return [drive.state for drive in self.drives]

    @property
    def nmt_states(self) -> list[str]:
        """Each drive's NMT state now (``"OPERATIONAL"``, ``"PRE-OPERATIONAL"``, ...)."""
        return [drive.node.nmt.state for drive in self.drives]

    def _watch_master(self, master: int) -> None:
        """Listen to ``master``'s heartbeat (once per master id)."""
        if master not in self._watched:
            self._watched.add(master)
            self.network.subscribe(0x700 + master, self._on_master_heartbeat)

    def _on_master_heartbeat(self, can_id: int, data: bytearray, timestamp: float) -> None:
        now_s = time.monotonic()
        with self._lock:
            for drive in self.drives:
                if drive.watch is not None and drive.watch[0] == can_id - 0x700:
                    drive.master_seen_s = now_s

    def _watch_heartbeats(self) -> None:
        while not self._closing.wait(WATCH_POLL_S):
            with self._lock:
                for drive in self.drives:
                    drive.check_master(time.monotonic())

    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:
        """After the node's own NMT handling: entering OPERATIONAL, read the PDO mapping the master
        wrote (the node's own object dictionary) and listen to its RPDO."""
        for drive in self.drives:
            operational = drive.node.nmt.state == "OPERATIONAL"
            if operational and not drive.pdo_ready:
                drive.node.rpdo[1].read()
                drive.node.tpdo[1].read()
            drive.pdo_ready = operational

    def _on_sync(self, can_id: int, data: bytearray, timestamp: float) -> None:
        with self._lock:
            self.syncs += 1
            active = [drive for drive in self.drives if drive.pdo_ready]
            targets = self._step(active)
            angles = self._robot(targets)
            if angles is None:
                return
            for drive in active:
                drive.position_counts = self.scaling.counts(drive.index, angles[drive.index])
                tpdo = drive.node.tpdo[1]
                for variable in tpdo:
                    value = drive.on_read(variable.index, variable.subindex)
                    if value is not None:
                        variable.raw = value
                tpdo.transmit()

    def _step(self, active: list[_Drive]) -> list[float] | None:
        """The state machines at this SYNC; the setpoints (rad) for the robot, or None (a query)."""
        for drive in self.drives:
            if self.faults.fault_after_syncs.get(drive.index) == self.syncs:
                drive.fault()
            elif drive.state == "FAULT REACTION ACTIVE":
                drive.enter("FAULT")
            if self.faults.heartbeat_stops_after_syncs.get(drive.index) == self.syncs:
                drive.node.nmt.stop_heartbeat()
        for drive in active:
            rpdo = drive.node.rpdo[1]
            if rpdo.timestamp is None:  # no RPDO yet
                continue
            values = {variable.index: variable.raw for variable in rpdo}
            if CONTROLWORD in values:
                drive.command(int(values[CONTROLWORD]))
            if TARGET_POSITION in values and drive.state == "OPERATION ENABLED":
                if self._held_rad is None:
                    self._held_rad = [self.scaling.angle_rad(d.index, d.position_counts) for d in self.drives]
                self._held_rad[drive.index] = self.scaling.angle_rad(
                    drive.index, int(values[TARGET_POSITION])
                )
        return None if self._held_rad is None else list(self._held_rad)

    def _robot(self, setpoints_rad: list[float] | None) -> tuple[float, ...] | None:
        """One command (or a state query) to the robot emulator; its angles (rad), or None."""
        if setpoints_rad is None:
            datagram = ActuatorCommand(0, np.zeros(6), "voltage").encode()
            sequence = 0
        else:
            self._sequence += 1
            sequence = self._sequence
            datagram = ActuatorCommand(
                sequence, np.asarray(setpoints_rad, dtype=np.float64), "setpoint"
            ).encode()
            self.commands += 1
        self._socket.settimeout(self.reply_timeout_s)
        try:
            self._socket.send(datagram)
            while True:
                state = ActuatorState.decode(self._socket.recv(2 * ACTUATOR_STATE_LEN))
                if state.sequence == sequence:
                    break
        except (TimeoutError, ConnectionRefusedError, ProtocolError):
            self.missed_replies += 1
            return None
        self.replies += 1
        for drive in self.drives:
            drive.at_limit = bool(state.flags & 0x02)
        return tuple(float(angle) for angle in state.joint_angles)

    def close(self) -> None:
        """Stop watching and the heartbeats, leave the bus, close the robot socket."""
        self._closing.set()
        self._watchdog.join()
        for drive in self.drives:
            drive.node.nmt.stop_heartbeat()
        self.network.disconnect()
        self._socket.close()

    def __enter__(self) -> EmulatedDrives:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()
