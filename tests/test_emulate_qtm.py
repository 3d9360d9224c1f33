"""The QTM RT emulator (parapose.emulate.qtm) against Qualisys's own Python SDK, ``qtm-rt``: the
welcome, the version negotiation, the 6D parameters, streamed 6D frames (mm, the rotation matrix,
NaN for an untracked body), an error for what it does not serve, and a restart seen by the SDK."""

from __future__ import annotations

import asyncio
import math
import threading
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterator

import numpy as np
import pytest

from parapose.emulate.qtm import QtmBody, QtmServer, body_of_pose

qtm_rt = pytest.importorskip("qtm_rt")

PLATFORM = np.array([0.1, -0.05, 0.42, 0.03, -0.02, 0.4])
BASE = np.array([1.2, 0.8, 0.05, 0.0, 0.0, -2.5])


class Streaming:
    """The server polled and fed on a thread: frame k has the platform untracked when k % 5 == 4."""

    def __init__(self, names: list[str]) -> None:
        self.server = QtmServer(names, rate_hz=200.0)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        frame = 0
        while not self.stop.is_set():
            self.server.poll()
            platform = QtmBody(None) if frame % 5 == 4 else body_of_pose(PLATFORM)
            self.server.send_frame(time.monotonic_ns() // 1000, frame, [platform, body_of_pose(BASE)])
            frame += 1
            time.sleep(0.005)

    def close(self) -> None:
        self.stop.set()
        self.thread.join()
        self.server.close()


@pytest.fixture
def streaming() -> Iterator[Streaming]:
    s = Streaming(["Platform", "Base & stand"])
    yield s
    s.close()


def _matrix(rotation: object) -> np.ndarray:
    # qtm-rt gives the 9 floats as sent: column order (QTM's documentation, and its C++ SDK's users).
    return np.array(rotation.matrix).reshape(3, 3).T  # type: ignore[attr-defined]


def test_the_sdk_negotiates_reads_the_bodies_and_decodes_the_6d_frames(streaming: Streaming) -> None:
    async def session() -> tuple[bytes, str, list[tuple[object, list[object]]]]:
        connection = await qtm_rt.connect("127.0.0.1", port=streaming.server.address[1], version="1.22")
        assert connection is not None, "qtm-rt could not connect"
        version = await connection.qtm_version()
        xml = (await connection.get_parameters(parameters=["6d"])).decode()
        packets: list[tuple[object, list[object]]] = []

        def on_packet(packet: object) -> None:
            packets.append((packet.framenumber, packet.get_6d()))  # type: ignore[attr-defined]

        await connection.stream_frames(components=["6d"], on_packet=on_packet)
        await asyncio.sleep(0.3)
        await connection.stream_frames_stop()
        connection.disconnect()
        return version, xml, packets

    version, xml, packets = asyncio.run(session())
    assert version.startswith(b"QTM Version is")
    root = ET.fromstring(xml)
    assert root.tag == "QTM_Parameters_Ver_1.22"
    assert [b.findtext("Name") for b in root.iter("Body")] == ["Platform", "Base & stand"]
    assert len(packets) > 20
    untracked = 0
    for frame_number, (header, bodies) in packets:
        assert header.body_count == 2
        (position, rotation), (base_position, base_rotation) = bodies
        assert np.allclose([base_position.x, base_position.y, base_position.z], BASE[:3] * 1e3, atol=1e-3)
        assert np.allclose(_matrix(base_rotation), body_of_pose(BASE).rotation, atol=1e-6)
        if frame_number % 5 == 4:
            assert all(math.isnan(v) for v in (position.x, *rotation.matrix))
            untracked += 1
            continue
        assert np.allclose([position.x, position.y, position.z], PLATFORM[:3] * 1e3, atol=1e-3)
        matrix = _matrix(rotation)
        assert np.allclose(matrix @ matrix.T, np.eye(3), atol=1e-6)
        from scipy.spatial.transform import Rotation

        angles = Rotation.from_matrix(matrix).as_euler("xyz")
        assert np.allclose(angles, PLATFORM[3:], atol=1e-6)
    assert untracked > 0


def test_the_sdk_sees_a_refused_version_and_component_and_a_restart(streaming: Streaming) -> None:
    port = streaming.server.address[1]

    async def session() -> tuple[object, str, bool]:
        refused = await qtm_rt.connect("127.0.0.1", port=port, version="1.2")
        lost = asyncio.Event()
        connection = await qtm_rt.connect(
            "127.0.0.1", port=port, version="1.25", on_disconnect=lambda _: lost.set()
        )
        assert connection is not None
        try:
            await connection.stream_frames(components=["3d"], on_packet=lambda _: None)
            error = ""
        except qtm_rt.QRTCommandException as exception:
            error = str(exception)
        streaming.server.restart()
        await asyncio.wait_for(lost.wait(), 2.0)
        again = await qtm_rt.connect("127.0.0.1", port=port, version="1.25")
        ok = again is not None and (await again.qtm_version()).startswith(b"QTM Version")
        if again is not None:
            again.disconnect()
        return refused, error, ok

    refused, error, reconnected = asyncio.run(session())
    assert refused is None, "version 1.2 must be refused"
    assert "6D" in error
    assert reconnected
    assert streaming.server.stats["restarts"] == 1
