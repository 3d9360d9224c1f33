"""The Dynamixel side checked by ROBOTIS's own ``dynamixel-sdk`` (PyPI 4.1.0), the independent client:
the vectors Parapose's codec is tested against (``crates/parapose-core/tests/dynamixel_sdk_vectors.rs``)
are what the SDK sends today, and the Dynamixel emulator answers the SDK's PortHandler on its pty as
XM430-W350 servos do: Ping, Read of the model number, Write of torque enable, GroupSyncWrite of goal
positions, GroupSyncRead of present positions (the plant moving to the goal), a status needing byte
stuffing, and the servo's error statuses."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import pytest

from dynamixel_sdk_vectors import VECTORS_PATH, sdk_vector_lines, unstuffed_on_the_wire
from parapose.emulate.dynamixel import DynamixelEmulator

dynamixel_sdk = pytest.importorskip("dynamixel_sdk")

COMM_SUCCESS = dynamixel_sdk.COMM_SUCCESS
IDS = [1, 2, 3, 4, 5, 6]
TORQUE_ENABLE, HARDWARE_ERROR, GOAL_POSITION, PRESENT_POSITION = 64, 70, 116, 132


def test_the_vectors_file_is_what_the_sdk_sends() -> None:
    lines = [line for line in VECTORS_PATH.read_text().splitlines() if not line.startswith("#")]
    assert lines == sdk_vector_lines()


def test_the_sdk_sends_a_header_in_a_body_unstuffed_which_its_own_stuffing_would_not() -> None:
    # dynamixel-sdk 4.1.0's txPacket drops addStuffing's result when the packet grows: the vectors use
    # the stuffed packet (the protocol's rule, and what addStuffing returns). Parapose never sends
    # FF FF FD unstuffed; its decoder refuses such a body (bad_stuffing).
    wire, stuffed = unstuffed_on_the_wire()
    assert bytes([0xFF, 0xFF, 0xFD, 0x00]) in wire
    assert bytes([0xFF, 0xFF, 0xFD, 0xFD, 0x00]) in stuffed and len(stuffed) == len(wire) + 1


@pytest.fixture
def emulator() -> Iterator[DynamixelEmulator]:
    with DynamixelEmulator() as running:
        yield running


@pytest.fixture
def sdk(emulator: DynamixelEmulator) -> Iterator[tuple[object, object]]:
    port = dynamixel_sdk.PortHandler(emulator.device)
    assert port.openPort()
    assert port.setBaudRate(1_000_000)
    try:
        yield port, dynamixel_sdk.PacketHandler(2.0)
    finally:
        port.closePort()


def test_the_sdk_pings_reads_writes_and_syncs_the_emulated_servos(emulator, sdk) -> None:
    port, handler = sdk
    for dxl_id in IDS:
        model, result, error = handler.ping(port, dxl_id)
        assert (model, result, error) == (1020, COMM_SUCCESS, 0), handler.getTxRxResult(result)
        assert handler.read2ByteTxRx(port, dxl_id, 0) == (1020, COMM_SUCCESS, 0)
        assert handler.read1ByteTxRx(port, dxl_id, 11) == (3, COMM_SUCCESS, 0)  # position mode
    _, result, _ = handler.ping(port, 7)
    assert result == dynamixel_sdk.COMM_RX_TIMEOUT  # no servo 7 on the bus
    reader = dynamixel_sdk.GroupSyncRead(port, handler, PRESENT_POSITION, 4)
    for dxl_id in IDS:
        assert reader.addParam(dxl_id)
    assert reader.txRxPacket() == COMM_SUCCESS
    start = [reader.getData(dxl_id, PRESENT_POSITION, 4) for dxl_id in IDS]
    assert all(abs(p - 2048) < 1024 for p in start), start  # the home pose, near mid-range
    for dxl_id in IDS:
        assert handler.write1ByteTxRx(port, dxl_id, TORQUE_ENABLE, 1) == (COMM_SUCCESS, 0)
    goals = [p + 100 for p in start]  # 8.8 deg on every joint
    writer = dynamixel_sdk.GroupSyncWrite(port, handler, GOAL_POSITION, 4)
    for dxl_id, goal in zip(IDS, goals, strict=True):
        assert writer.addParam(dxl_id, list(goal.to_bytes(4, "little")))
    assert writer.txPacket() == COMM_SUCCESS
    deadline = time.monotonic() + 5.0
    while True:
        assert reader.txRxPacket() == COMM_SUCCESS
        now = [reader.getData(dxl_id, PRESENT_POSITION, 4) for dxl_id in IDS]
        if all(abs(n - g) <= 3 for n, g in zip(now, goals, strict=True)) or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    assert all(abs(n - g) <= 3 for n, g in zip(now, goals, strict=True)), (start, now, goals)
    for dxl_id in IDS:
        assert handler.write1ByteTxRx(port, dxl_id, TORQUE_ENABLE, 0) == (COMM_SUCCESS, 0)
    emulator.stop()
    emulator.join()
    assert [emulator.register(j, TORQUE_ENABLE, 1) for j in range(1, 7)] == [0] * 6
    # The plant followed: the true joint angles are the goals' (one tick = 2π/4096 rad).
    for angle, goal in zip(emulator.true_angles(), goals, strict=True):
        assert abs((goal - 2048) * 2 * math.pi / 4096 - angle) < 4 * 2 * math.pi / 4096
    assert emulator.stats["bad_packets"] == 0


def test_a_status_whose_data_holds_a_header_is_stuffed_and_the_sdk_unstuffs_it(sdk) -> None:
    port, handler = sdk
    # Goal velocity -1 (FF FF FF FF) then profile acceleration 253 (FD 00 00 00): 8 bytes with FF FF FD.
    assert handler.write4ByteTxRx(port, 2, 104, 0xFFFFFFFF) == (COMM_SUCCESS, 0)
    assert handler.write4ByteTxRx(port, 2, 108, 0xFD) == (COMM_SUCCESS, 0)
    data, result, error = handler.readTxRx(port, 2, 104, 8)
    assert (result, error) == (COMM_SUCCESS, 0)
    assert data == [0xFF, 0xFF, 0xFF, 0xFF, 0xFD, 0x00, 0x00, 0x00]


def test_the_servos_refuse_what_an_xm430_refuses(emulator, sdk) -> None:
    port, handler = sdk
    assert handler.write4ByteTxRx(port, 1, PRESENT_POSITION, 0) == (COMM_SUCCESS, 7)  # read-only: access
    assert handler.write1ByteTxRx(port, 1, 11, 2) == (COMM_SUCCESS, 4)  # no operating mode 2: data range
    assert handler.write4ByteTxRx(port, 1, GOAL_POSITION, 5000) == (COMM_SUCCESS, 6)  # past 4095: data limit
    assert handler.write1ByteTxRx(port, 1, TORQUE_ENABLE, 1) == (COMM_SUCCESS, 0)
    assert handler.write1ByteTxRx(port, 1, 11, 3) == (COMM_SUCCESS, 7)  # EEPROM while torque is on
    assert "not available to target address" in handler.getRxPacketError(7)  # the SDK's access error
    emulator.inject(3, status_error=1)
    assert handler.read1ByteTxRx(port, 3, 11)[1:] == (COMM_SUCCESS, 1)  # result fail (no data with an error)
    emulator.inject(3, status_error=0)
    emulator.inject(4, hardware_error=0x04)  # overheating
    time.sleep(0.05)
    value, result, error = handler.read1ByteTxRx(port, 4, HARDWARE_ERROR)
    assert (value, result, error) == (0x04, COMM_SUCCESS, 0x80)  # the alert bit
    assert handler.read1ByteTxRx(port, 4, TORQUE_ENABLE)[0] == 0  # the servo turned its torque off
    emulator.inject(corrupt_every=1)
    _, result, _ = handler.ping(port, 1)
    assert result == dynamixel_sdk.COMM_RX_CORRUPT
    emulator.inject(corrupt_every=0)
    assert handler.ping(port, 1)[1] == COMM_SUCCESS
