"""The NatNet emulator proven against code Parapose did not write: OptiTrack's own NatNetClient
(``natnetsdk``) and python-natnet (``natnet``), over loopback unicast, in every version served."""

from __future__ import annotations

import contextlib
import io
import os
import socket
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from natnet import NatNetClient as PythonNatNetClient
from natnet.data_descriptions import DataDescriptions
from natnet.packet_buffer import PacketBuffer
from natnet.version import Version
from natnetsdk.NatNetClient import NatNetClient as OptiTrackClient
from scipy.spatial.transform import Rotation

from natnet_serving import serving
from parapose.emulate.natnet import (
    NATNET_VERSIONS,
    NatNetServer,
    frame_of_data,
    model_definitions,
    server_info,
)
from parapose.errors import InvalidInputError

FRAME_POSE = np.array([0.4, -0.2, 1.1, 0.1, -0.2, 0.7])
POSE = np.array([0.01, -0.02, 0.55, 0.02, -0.01, 0.3])


def _matrix(pose: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("ZYX", pose[5:2:-1]).as_matrix()
    out[:3, 3] = pose[:3]
    return out


def _z_up(position: tuple[float, ...], quaternion_xyzw: tuple[float, ...]) -> np.ndarray:
    """A y-up wire body back to a z-up 4×4 (Motive's y up: z-up (x, y, z) is (x, z, −y))."""
    to_z_up = Rotation.from_rotvec([np.pi / 2, 0, 0])
    out = np.eye(4)
    out[:3, :3] = (to_z_up * Rotation.from_quat(quaternion_xyzw) * to_z_up.inv()).as_matrix()
    x, y, z = position
    out[:3, 3] = (x, -z, y)
    return out


def _serving(version: tuple[int, int]) -> contextlib.AbstractContextManager[NatNetServer]:
    return serving(POSE, FRAME_POSE, version, untracked_every=4)


@pytest.mark.parametrize("version", NATNET_VERSIONS)
def test_python_natnet_reads_the_emulated_stream(version: tuple[int, int]) -> None:
    frames: list = []
    descriptions: list = []
    with _serving(version) as server:
        client = PythonNatNetClient(command_port=server.address[1], use_multicast=False)
        client.on_data_frame_received_event.handlers.append(frames.append)
        client.on_data_description_received_event.handlers.append(descriptions.append)
        client.connect(timeout=2.0)
        client.run_async()
        client.request_modeldef()
        time.sleep(0.5)
        assert client.server_info is not None
        negotiated = client.server_info.nat_net_protocol_version
        client.shutdown()
    assert negotiated.truncate(2) == Version(*version)
    assert len(frames) > 20
    assert [(rb.name, rb.id_num) for rb in descriptions[0].rigid_bodies] == [("Platform", 1), ("Base", 2)]
    numbers = [f.prefix.frame_number for f in frames]
    assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)
    tracked = [f.rigid_bodies[0].tracking_valid for f in frames]
    assert 0 < tracked.count(False) < tracked.count(True), "a quarter of the frames untracked"
    assert all(f.rigid_bodies[1].tracking_valid for f in frames)
    # Platform = T·pose and Base = T, so Base⁻¹·Platform is the robot's pose.
    last = frames[-1]
    platform, base = (_z_up(rb.pos, rb.rot) for rb in last.rigid_bodies)
    np.testing.assert_allclose(base, _matrix(FRAME_POSE), atol=1e-6)
    np.testing.assert_allclose(np.linalg.inv(base) @ platform, _matrix(POSE), atol=2e-6)
    suffix = last.suffix
    assert suffix.stamp_transmit >= suffix.stamp_camera_mid_exposure > 0


def _sdk_client(port: int) -> OptiTrackClient:
    client = OptiTrackClient()
    client.set_use_multicast(False)
    client.command_port = port
    client.multicast_address = "255.255.255.255"  # the SDK joins this group otherwise, even in unicast
    client.print_level = 0
    return client


def _shutdown(client: OptiTrackClient) -> None:
    """The SDK's unicast data thread blocks in ``recvfrom`` without a timeout (Motive sends the frames
    to the command socket): one datagram to its data socket lets it see the stop flag."""
    client.stop_threads = True
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as wake:
        wake.sendto(struct.pack("<HH", 10, 0), ("127.0.0.1", client.data_socket.getsockname()[1]))
    client.shutdown()


@pytest.mark.parametrize("version", NATNET_VERSIONS)
def test_optitracks_natnet_sdk_negotiates_and_reads_the_emulated_stream(version: tuple[int, int]) -> None:
    bodies: list[tuple[int, tuple[float, ...], tuple[float, ...]]] = []
    with _serving(version) as server, contextlib.redirect_stdout(io.StringIO()):
        client = _sdk_client(server.address[1])
        client.rigid_body_listener = lambda body_id, pos, rot: bodies.append((body_id, pos, rot))
        assert client.run()
        time.sleep(0.5)
        negotiated = client.get_nat_net_version_server()
        application = client.get_application_name()
        _shutdown(client)
    assert negotiated[:2] == list(version)
    assert application == "Parapose NatNet emulator"
    assert len(bodies) > 40 and {b[0] for b in bodies} == {1, 2}
    platform = next(b for b in reversed(bodies) if b[0] == 1)
    base = next(b for b in reversed(bodies) if b[0] == 2)
    relative = np.linalg.inv(_z_up(base[1], base[2])) @ _z_up(platform[1], platform[2])
    np.testing.assert_allclose(relative, _matrix(POSE), atol=2e-6)


@pytest.mark.parametrize("version", NATNET_VERSIONS)
def test_the_sdk_unpacks_every_field_of_a_frame_and_the_model_definitions(version: tuple[int, int]) -> None:
    """The SDK's own unpacking of the whole packet (every section, the suffix), to its last byte."""
    client = _sdk_client(0)
    major, minor = version
    server = NatNetServer(command_port=0, version=version, frame_transform=FRAME_POSE)
    try:
        server.send(10_000_000_000, POSE, tracked=True)  # the first frame: platform tracked
        bodies = server.bodies(POSE, tracked=False)
    finally:
        server.close()
    packet = frame_of_data(version, 77, bodies, 1.5, 12_345_678, 12_346_000)
    with contextlib.redirect_stdout(io.StringIO()):
        used, frame = client._NatNetClient__unpack_mocap_data(packet[4:], len(packet) - 4, major, minor)
        definitions = model_definitions(version, [(1, "Platform"), (2, "Base")])
        used_defs, descs = client._NatNetClient__unpack_data_descriptions(
            definitions[4:], len(definitions) - 4, major, minor
        )
    assert used == len(packet) - 4 and used_defs == len(definitions) - 4
    assert frame.prefix_data.frame_number == 77
    rigid = frame.rigid_body_data.rigid_body_list
    assert [(rb.id_num, rb.tracking_valid) for rb in rigid] == [(1, False), (2, True)]
    assert frame.labeled_marker_data.get_labeled_marker_count() == 8
    suffix = frame.suffix_data
    assert (suffix.timestamp, suffix.stamp_camera_mid_exposure, suffix.stamp_transmit) == (
        1.5,
        12_345_678,
        12_346_000,
    )
    assert suffix.param == 0
    assert [rb.sz_name for rb in descs.rigid_body_list] == [b"Platform", b"Base"]
    # python-natnet agrees on the model definitions.
    buffer = PacketBuffer(definitions)
    buffer.pointer = 4
    assert [
        rb.id_num for rb in DataDescriptions.read_from_buffer(buffer, Version(*version)).rigid_bodies
    ] == [1, 2]


def test_bad_settings_are_refused_by_name() -> None:
    with pytest.raises(InvalidInputError, match=r"version \(2, 9\): use one of 3.0, 3.1, 4.0, 4.1"):
        NatNetServer(command_port=0, version=(2, 9))
    with pytest.raises(InvalidInputError, match="six finite numbers"):
        NatNetServer(command_port=0, frame_transform=(0.0, float("nan"), 0, 0, 0, 0))


VECTORS = Path(__file__).parents[1] / "crates" / "parapose-core" / "tests" / "data" / "natnet"
"""The Rust decoder's test vectors (``protocol/natnet_tests.rs``, the fuzz target's seeds)."""


def _vectors() -> dict[str, bytes]:
    server = NatNetServer(command_port=0, frame_transform=FRAME_POSE)
    try:
        tracked = server.bodies(POSE, tracked=True)
        untracked = server.bodies(POSE, tracked=False)
    finally:
        server.close()
    out = {}
    for version in NATNET_VERSIONS:
        tag = f"{version[0]}{version[1]}"
        out[f"serverinfo_{tag}.bin"] = server_info(version)
        out[f"modeldef_{tag}.bin"] = model_definitions(version, [(1, "Platform"), (2, "Base")])
        out[f"frame_{tag}.bin"] = frame_of_data(version, 77, tracked, 1.5, 12_345_678, 12_346_000)
        out[f"frame_untracked_{tag}.bin"] = frame_of_data(version, 78, untracked, 1.5, 12_345_678, 12_346_000)
    return out


def test_the_rust_decoders_vectors_are_the_emulators_packets() -> None:
    """The vectors are what the emulator (proven above by both clients) sends; regenerate them with
    PARAPOSE_WRITE_NATNET_VECTORS=1."""
    vectors = _vectors()
    if os.environ.get("PARAPOSE_WRITE_NATNET_VECTORS"):
        VECTORS.mkdir(parents=True, exist_ok=True)
        for name, data in vectors.items():
            (VECTORS / name).write_bytes(data)
    for name, data in vectors.items():
        assert (VECTORS / name).read_bytes() == data, name
