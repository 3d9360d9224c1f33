"""What the CANopen tests share: the drives' scaling and node ids, a fresh virtual bus per test, the
robot emulator's own angles (asked over UDP, beside the CAN path), the run-file section."""

from __future__ import annotations

import itertools
import socket

import numpy as np

from parapose.drives import EMULATED_EDS, Cia402Driver, JointScaling
from parapose.protocol import ACTUATOR_STATE_LEN, ActuatorCommand, ActuatorState

NODE_IDS = (11, 12, 13, 14, 15, 16)
SCALING = JointScaling(
    counts_per_rev=(4096, 4096, 4096, 2000, 2000, 2000),
    direction=(1, -1, 1, -1, 1, -1),
    zero_offset_counts=(100, -200, 300, 0, 7, -5),
    ratio=(10.0, 10.0, 10.0, 25.0, 25.0, 25.0),
)
"""Encoders, directions, offsets and gearboxes that differ per joint, so a mix-up shows."""
COUNT_RAD = max(1.0 / abs(c) for c in SCALING.counts_per_rad)
"""One count's angle at the coarsest joint, rad."""

_channels = itertools.count()


def channel() -> str:
    """A virtual bus of its own (python-can's virtual channels are per process, by name)."""
    return f"parapose-test-{next(_channels)}"


def open_driver(bus: str, cycle_s: float = 0.005, **options: float) -> Cia402Driver:
    """The CiA 402 driver on the virtual bus ``bus`` with the test scaling (and ``options``); SDOs may take
    1 s (the emulated drives answer from a thread of this process: at load 14 one took over 0.1 s)."""
    options = {"sdo_timeout_s": 1.0, **options}
    return Cia402Driver(
        NODE_IDS,
        SCALING.counts_per_rev,
        cycle_s,
        interface="virtual",
        channel=bus,
        direction=SCALING.direction,
        zero_offset_counts=SCALING.zero_offset_counts,
        ratio=SCALING.ratio,
        **options,
    )


def robot_angles(address: str) -> np.ndarray:
    """The robot emulator's joint angles (rad), asked with a state query over its UDP socket."""
    host, _, port = address.rpartition(":")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as robot:
        robot.settimeout(1.0)
        robot.connect((host, int(port)))
        robot.send(ActuatorCommand(0, np.zeros(6), "voltage").encode())
        return ActuatorState.decode(robot.recv(2 * ACTUATOR_STATE_LEN)).joint_angles


def actuators_section(bus: str, **extra: object) -> str:
    """``[actuators] kind = "canopen"`` on the virtual bus ``bus``, the test scaling, and ``extra``."""
    keys = {
        "interface": "virtual",
        "channel": bus,
        "eds": str(EMULATED_EDS),
        "node_ids": list(NODE_IDS),
        "counts_per_rev": list(SCALING.counts_per_rev),
        "direction": list(SCALING.direction),
        "zero_offset_counts": list(SCALING.zero_offset_counts),
        "ratio": list(SCALING.ratio),
        **extra,
    }
    toml = {key: str(v).lower() if isinstance(v, bool) else repr(v) for key, v in keys.items()}
    lines = [f"{key} = {value}".replace("'", '"') for key, value in toml.items()]
    return '[actuators]\nkind = "canopen"\n' + "\n".join(lines) + "\n"
