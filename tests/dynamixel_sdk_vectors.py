"""Protocol 2.0 packets as ROBOTIS's ``dynamixel-sdk`` builds them: the vectors Parapose's codec is
checked against (``crates/parapose-core/tests/dynamixel_sdk_vectors.rs`` reads the file this writes;
``tests/test_dynamixel_sdk.py`` checks that the file is what the SDK sends today).

Each line is ``KIND ARGS... = HEX``: the packet the SDK writes to its port for that request, captured
by a port object that records ``writePort``. ``status`` lines are status packets built by the SDK's
own ``txPacket`` (header, CRC) from an error byte and data, for Parapose's decoder.

Byte stuffing: the SDK's ``txPacket`` calls ``addStuffing`` but drops its result when stuffing
lengthens the packet (``addStuffing`` rebinds its local list), so 4.1.0 sends a body containing
``FF FF FD`` unstuffed. The vectors put the packet captured through the SDK's own ``addStuffing``
(whose returned list is stuffed right) and ``updateCRC`` again, which leaves every other packet as
captured; :func:`unstuffed_on_the_wire` shows the SDK's gap.

Run ``python tests/dynamixel_sdk_vectors.py`` to rewrite the file.
"""

from __future__ import annotations

from pathlib import Path

from dynamixel_sdk import GroupSyncRead, GroupSyncWrite  # type: ignore[import-untyped]
from dynamixel_sdk.protocol2_packet_handler import Protocol2PacketHandler  # type: ignore[import-untyped]
from dynamixel_sdk.robotis_def import INST_STATUS  # type: ignore[import-untyped]

VECTORS_PATH = Path(__file__).parent / "data" / "dynamixel-sdk-vectors.txt"

# Values whose little-endian bytes contain the header FF FF FD (stuffing), and ordinary ones.
_STUFFED = 0x00FDFFFF
_POSITIONS = {1: 2048, 2: 0, 3: 4095, 4: _STUFFED, 5: -1, 6: 0x7FFFFFFF}


class CapturePort:
    """The SDK's PortHandler as far as its packet handler uses it: keeps what it writes, reads nothing."""

    def __init__(self) -> None:
        self.is_using = False
        self.written: list[bytes] = []

    def clearPort(self) -> None:  # noqa: N802 - the SDK's name
        pass

    def writePort(self, packet: list[int]) -> int:  # noqa: N802
        self.written.append(bytes(packet))
        return len(packet)

    def readPort(self, length: int) -> list[int]:  # noqa: N802
        return []

    def setPacketTimeout(self, length: int) -> None:  # noqa: N802
        pass

    def setPacketTimeoutMillis(self, ms: float) -> None:  # noqa: N802
        pass

    def isPacketTimeout(self) -> bool:  # noqa: N802
        return True


def _le(value: int, width: int) -> list[int]:
    return list((value & ((1 << (8 * width)) - 1)).to_bytes(width, "little"))


def restuff(handler: Protocol2PacketHandler, packet: bytes) -> bytes:
    """``packet`` through the SDK's ``addStuffing`` and ``updateCRC`` (unchanged when nothing is stuffed)."""
    stuffed = handler.addStuffing(list(packet))
    crc = handler.updateCRC(0, stuffed, len(stuffed) - 2)
    stuffed[-2:] = [crc & 0xFF, crc >> 8]
    return bytes(stuffed)


def unstuffed_on_the_wire() -> tuple[bytes, bytes]:
    """What the SDK writes for a Write of ``FF FF FD 00``, and the same through its ``addStuffing``."""
    handler = Protocol2PacketHandler()
    port = CapturePort()
    handler.writeTxOnly(port, 5, 116, 4, _le(_STUFFED, 4))
    return port.written[0], restuff(handler, port.written[0])


def sdk_vector_lines() -> list[str]:
    """The vectors, one line each, as the installed SDK produces them."""
    handler = Protocol2PacketHandler()
    lines: list[str] = []

    def capture(label: str, send: object) -> None:
        port = CapturePort()
        send(port)  # type: ignore[operator]
        assert len(port.written) == 1, label
        lines.append(f"{label} = {restuff(handler, port.written[0]).hex()}")

    for dxl_id in (1, 6, 253 - 1):
        capture(f"ping {dxl_id}", lambda port, i=dxl_id: handler.ping(port, i))
    for dxl_id, address, length in ((1, 0, 2), (3, 70, 1), (6, 132, 4)):
        capture(
            f"read {dxl_id} {address} {length}", lambda p, a=(dxl_id, address, length): handler.readTx(p, *a)
        )
    for dxl_id, address, value, width in ((1, 64, 1, 1), (2, 11, 3, 1), (5, 116, _STUFFED, 4), (4, 9, 0, 1)):
        data = _le(value, width)
        capture(
            f"write {dxl_id} {address} {bytes(data).hex()}",
            lambda p, a=(dxl_id, address, width, data): handler.writeTxOnly(p, *a),
        )
    for address, width, values in (
        (116, 4, _POSITIONS),
        (102, 2, {i: 100 * i - 300 for i in range(1, 7)}),
        (64, 1, dict.fromkeys(range(1, 7), 0)),
    ):

        def sync_write(
            port: CapturePort, a: int = address, w: int = width, v: dict[int, int] = values
        ) -> None:
            group = GroupSyncWrite(port, handler, a, w)
            for dxl_id, value in v.items():
                assert group.addParam(dxl_id, _le(value, w))
            group.txPacket()

        items = ",".join(f"{i}:{v}" for i, v in values.items())
        capture(f"sync_write {address} {width} {items}", sync_write)
    for address, length, ids in ((132, 4, [1, 2, 3, 4, 5, 6]), (70, 1, [7, 253 - 3])):

        def sync_read(port: CapturePort, a: int = address, n: int = length, i: list[int] = ids) -> None:
            group = GroupSyncRead(port, handler, a, n)
            for dxl_id in i:
                assert group.addParam(dxl_id)
            group.txPacket()

        capture(f"sync_read {address} {length} {','.join(map(str, ids))}", sync_read)
    for dxl_id, error, data in (
        (1, 0, [0xFC, 0x03, 0x30]),
        (2, 0x80, _le(_STUFFED, 4)),
        (3, 0x07, []),
        (4, 0, [0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD]),
        (5, 0x84, _le(2048, 4)),
    ):

        def status(port: CapturePort, i: int = dxl_id, e: int = error, d: list[int] = data) -> None:
            length = len(d) + 4  # instruction, error, data, CRC
            packet = [0] * (length + 7)
            packet[4], packet[5], packet[6], packet[7], packet[8] = (
                i,
                length & 0xFF,
                length >> 8,
                INST_STATUS,
                e,
            )
            packet[9 : 9 + len(d)] = d
            handler.txPacket(port, packet)

        capture(f"status {dxl_id} {error} {bytes(data).hex() or '-'}", status)
    return lines


if __name__ == "__main__":
    VECTORS_PATH.write_text(
        "# Protocol 2.0 packets as dynamixel-sdk 4.1.0 sends them (tests/dynamixel_sdk_vectors.py)\n"
        + "\n".join(sdk_vector_lines())
        + "\n"
    )
