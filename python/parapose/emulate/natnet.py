"""An emulated OptiTrack Motive NatNet server (unicast), fed by the tracker emulator.

It answers the command channel (UDP, Motive's port 1510) as Motive does: ``NAT_CONNECT`` →
``NAT_SERVERINFO`` (application name and version, the NatNet version it streams, the high-resolution
clock's frequency, the data port and unicast/multicast), ``NAT_REQUEST_MODELDEF`` → ``NAT_MODELDEF``
(a marker set and a rigid-body description per body), ``NAT_REQUEST`` → ``NAT_RESPONSE`` (0),
``NAT_KEEPALIVE`` → nothing; in unicast it sends each ``NAT_FRAMEOFDATA`` to every client that
connected, at the address it connected from (as Motive does: the SDK's clients read frames on their
command socket).

It serves two rigid bodies: ``Platform`` (id 1) at ``T · pose`` and ``Base`` (id 2) at ``T``, where
``pose`` is the emulated platform's (true + noise) pose in the robot's base frame and ``T`` the
fixed pose of that frame in the tracker's (``frame_transform``, ``(x, y, z, α, β, γ)``, m and rad,
``R = Rz(γ)·Ry(β)·Rx(α)``), so that the platform relative to ``Base`` is the robot's pose. On the
wire as Motive streams by default: metres, y up (the tracker's z-up frame rotated by −90° about x),
quaternions ``(qx, qy, qz, qw)``. An untracked frame (the tracker emulator's dropout) carries the
platform's last pose with the tracking-valid bit (params ``0x01``) off.

Layouts (NatNet 3.0, 3.1, 4.0, 4.1) as OptiTrack's NatNet SDK reads them (``natnetsdk`` on PyPI,
``NatNetClient.py``): from 4.1 each section's count is followed by its size in bytes and each data
description by its size; from 4.0 the frame suffix carries the precision timestamp; the mid-exposure,
data-received and transmit timestamps are ticks of a clock of :data:`CLOCK_FREQUENCY_HZ`, here
``CLOCK_MONOTONIC`` (so the capture time is the robot emulator's own time base, in ticks).
"""

from __future__ import annotations

import math
import socket
import struct
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ..errors import InvalidInputError

__all__ = [
    "CLOCK_FREQUENCY_HZ",
    "NATNET_VERSIONS",
    "NatNetBody",
    "NatNetServer",
    "NatNetServerStats",
    "frame_of_data",
    "model_definitions",
    "server_info",
    "y_up_wire",
]

NAT_CONNECT = 0
NAT_SERVERINFO = 1
NAT_REQUEST = 2
NAT_RESPONSE = 3
NAT_REQUEST_MODELDEF = 4
NAT_MODELDEF = 5
NAT_REQUEST_FRAMEOFDATA = 6
NAT_FRAMEOFDATA = 7
NAT_KEEPALIVE = 10
NAT_UNRECOGNIZED_REQUEST = 100

NATNET_VERSIONS = ((3, 0), (3, 1), (4, 0), (4, 1))
"""The NatNet versions the emulator can stream (``major, minor``)."""

CLOCK_FREQUENCY_HZ = 10_000_000
"""Ticks per second of the frame timestamps (Windows' QueryPerformanceCounter runs at 10 MHz)."""

APPLICATION = b"Parapose NatNet emulator"
APPLICATION_VERSION = (3, 1, 0, 0)
MULTICAST_GROUP = (239, 255, 42, 99)
MARKER_OFFSETS_M = ((0.05, 0.0, 0.0), (0.0, 0.05, 0.0), (-0.05, 0.0, 0.0), (0.0, 0.0, 0.05))
"""The markers of each rigid body, m in its own frame (y up)."""


@dataclass(frozen=True)
class NatNetBody:
    """One rigid body of a frame, on the wire's conventions (metres, y up)."""

    id: int
    name: str
    position_m: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]
    tracked: bool
    mean_error_m: float = 0.0002


def y_up_wire(
    position_m: Sequence[float] | NDArray[np.float64], rotation: Rotation
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A position (m) and rotation of the tracker's z-up frame as Motive streams them: y up, the
    frame that sees z-up ``(x, y, z)`` as ``(x, z, −y)``; the quaternion ``(qx, qy, qz, qw)``."""
    to_y_up = Rotation.from_rotvec([-math.pi / 2, 0.0, 0.0])
    x, y, z = position_m
    quaternion = (to_y_up * rotation * to_y_up.inv()).as_quat()
    return (float(x), float(z), float(-y)), tuple(float(v) for v in quaternion)


def _has_sizes(version: tuple[int, int]) -> bool:
    return version >= (4, 1)


def _string(text: str) -> bytes:
    return text.encode() + b"\0"


def _message(message_id: int, payload: bytes) -> bytes:
    return struct.pack("<HH", message_id, len(payload)) + payload


def server_info(version: tuple[int, int], data_port: int = 1511, multicast: bool = False) -> bytes:
    """``NAT_SERVERINFO``: application name (256 bytes), its version, the NatNet version, the clock
    frequency (Hz), the data port, multicast or not, the multicast group."""
    payload = APPLICATION.ljust(256, b"\0") + bytes(APPLICATION_VERSION) + bytes((*version, 0, 0))
    payload += struct.pack("<QH?4B", CLOCK_FREQUENCY_HZ, data_port, multicast, *MULTICAST_GROUP)
    return _message(NAT_SERVERINFO, payload)


def _rigid_body_description(version: tuple[int, int], name: str, body_id: int) -> bytes:
    data = _string(name) + struct.pack("<ii3f", body_id, -1, 0.0, 0.0, 0.0)
    data += struct.pack("<i", len(MARKER_OFFSETS_M))
    data += b"".join(struct.pack("<3f", *offset) for offset in MARKER_OFFSETS_M)
    data += b"".join(struct.pack("<i", 0) for _ in MARKER_OFFSETS_M)  # active labels
    if version >= (4, 0):
        data += b"".join(_string(f"Marker{i + 1}") for i in range(len(MARKER_OFFSETS_M)))
    return data


def model_definitions(version: tuple[int, int], bodies: Sequence[tuple[int, str]]) -> bytes:
    """``NAT_MODELDEF``: a marker set (type 0) and a rigid body (type 1) description per body."""
    datasets = []
    for body_id, name in bodies:
        marker_names = b"".join(_string(f"Marker{i + 1}") for i in range(len(MARKER_OFFSETS_M)))
        markerset = _string(name) + struct.pack("<i", len(MARKER_OFFSETS_M)) + marker_names
        datasets.append((0, markerset))
        datasets.append((1, _rigid_body_description(version, name, body_id)))
    payload = struct.pack("<i", len(datasets))
    for kind, data in datasets:
        size = struct.pack("<i", len(data)) if _has_sizes(version) else b""
        payload += struct.pack("<i", kind) + size + data
    return _message(NAT_MODELDEF, payload)


def _section(version: tuple[int, int], count: int, data: bytes) -> bytes:
    size = struct.pack("<i", len(data)) if _has_sizes(version) else b""
    return struct.pack("<i", count) + size + data


def _markers(body: NatNetBody) -> list[tuple[float, float, float]]:
    rotation = Rotation.from_quat(body.quaternion_xyzw)
    return [tuple(float(v) for v in rotation.apply(o) + body.position_m) for o in MARKER_OFFSETS_M]  # type: ignore[misc]


def frame_of_data(
    version: tuple[int, int],
    frame_number: int,
    bodies: Sequence[NatNetBody],
    timestamp_s: float,
    mid_exposure_ticks: int,
    transmit_ticks: int,
) -> bytes:
    """``NAT_FRAMEOFDATA`` of ``version``: marker sets (the bodies' markers), no legacy markers, the
    rigid bodies, no skeletons, no assets (4.1), the labeled markers, no force plates nor devices,
    and the suffix (timecode 0, timestamp s, the camera mid-exposure, data-received and transmit
    ticks, the precision timestamp from 4.0, params 0)."""
    marker_sets = b"".join(
        _string(body.name) + struct.pack("<i", 4) + b"".join(struct.pack("<3f", *m) for m in _markers(body))
        for body in bodies
    )
    rigid = b"".join(
        struct.pack(
            "<i3f4ffh", body.id, *body.position_m, *body.quaternion_xyzw, body.mean_error_m, int(body.tracked)
        )
        for body in bodies
    )
    labeled = b""
    for body in bodies:
        for index, marker in enumerate(_markers(body)):
            labeled += struct.pack("<i3ffhf", (body.id << 16) | (index + 1), *marker, 0.014, 0x04, 0.0001)
    payload = struct.pack("<i", frame_number)
    payload += _section(version, len(bodies), marker_sets)
    payload += _section(version, 0, b"")  # legacy "other" markers
    payload += _section(version, len(bodies), rigid)
    payload += _section(version, 0, b"")  # skeletons
    if _has_sizes(version):
        payload += _section(version, 0, b"")  # assets
    payload += _section(version, 4 * len(bodies), labeled)
    payload += _section(version, 0, b"")  # force plates
    payload += _section(version, 0, b"")  # devices
    payload += struct.pack("<iid", 0, 0, timestamp_s)
    payload += struct.pack("<QQQ", mid_exposure_ticks, mid_exposure_ticks, transmit_ticks)
    if version >= (4, 0):
        seconds, fraction = divmod(mid_exposure_ticks, CLOCK_FREQUENCY_HZ)
        payload += struct.pack("<II", seconds & 0xFFFFFFFF, fraction * (2**32 // CLOCK_FREQUENCY_HZ))
    payload += struct.pack("<h", 0)
    return _message(NAT_FRAMEOFDATA, payload)


@dataclass
class NatNetServerStats:
    """Counts since the server started."""

    connects: int = 0
    """``NAT_CONNECT`` requests answered."""
    model_requests: int = 0
    """``NAT_REQUEST_MODELDEF`` requests answered."""
    keepalives: int = 0
    """``NAT_KEEPALIVE`` messages."""
    bad_requests: int = 0
    """Command-channel datagrams that were not a NatNet request (answered ``NAT_UNRECOGNIZED_REQUEST``
    when they had a header)."""
    frames: int = 0
    """Frames of data made (sent to every client)."""
    untracked_frames: int = 0
    """Of which with the platform not tracked."""
    send_errors: int = 0
    """Sends that failed (a client gone: it is forgotten)."""


def _pose_rotation(pose: NDArray[np.float64]) -> Rotation:
    # R = Rz(γ)·Ry(β)·Rx(α): intrinsic z-y'-x''.
    return Rotation.from_euler("ZYX", [pose[5], pose[4], pose[3]])


class NatNetServer:
    """The command socket and the clients; :meth:`poll` answers requests, :meth:`send` streams.

    Parameters
    ----------
    host, command_port : str, int
        Where the command channel listens (Motive: 1510; 0: any free port, see :attr:`address`).
    version : (int, int)
        The NatNet version streamed, one of :data:`NATNET_VERSIONS`.
    frame_transform : six floats
        ``T``, the robot's base frame in the tracker's (m, rad).
    clock_ns : callable
        The clock of the timestamps, ns.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        command_port: int = 1510,
        version: tuple[int, int] = (4, 1),
        frame_transform: Sequence[float] = (0.0,) * 6,
        clock_ns: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        if tuple(version) not in NATNET_VERSIONS:
            known = ", ".join(f"{a}.{b}" for a, b in NATNET_VERSIONS)
            raise InvalidInputError(f"NatNet emulator: version {version}: use one of {known}")
        frame = np.asarray(frame_transform, dtype=float)
        if frame.shape != (6,) or not np.all(np.isfinite(frame)):
            raise InvalidInputError(
                f"NatNet emulator: frame pose {frame_transform!r}: give six finite numbers"
            )
        self.version = (int(version[0]), int(version[1]))
        self.stats = NatNetServerStats()
        self._clock_ns = clock_ns
        self._start_ns = clock_ns()
        self._frame_rotation = _pose_rotation(frame)
        self._frame_position = frame[:3]
        self._frame_number = 0
        self._platform: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self._clients: set[tuple[str, int]] = set()
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._socket.bind((host, command_port))
        except OSError as error:
            self._socket.close()
            raise InvalidInputError(
                f"NatNet emulator: cannot listen on {host}:{command_port} ({error.strerror}); "
                "choose another --natnet-port"
            ) from None
        self._socket.setblocking(False)

    @property
    def address(self) -> tuple[str, int]:
        """Where the command channel listens (host, port)."""
        host, port = self._socket.getsockname()[:2]
        return host, port

    @property
    def clients(self) -> tuple[tuple[str, int], ...]:
        """The addresses the frames go to (the clients that connected)."""
        return tuple(sorted(self._clients))

    def close(self) -> None:
        """Release the socket."""
        self._socket.close()

    def __enter__(self) -> NatNetServer:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def _reply(self, data: bytes, address: tuple[str, int]) -> None:
        try:
            self._socket.sendto(data, address)
        except OSError:
            self.stats.send_errors += 1

    def poll(self) -> None:
        """Answer the requests that arrived (never blocks)."""
        while True:
            try:
                data, address = self._socket.recvfrom(2048)
            except (BlockingIOError, ConnectionRefusedError):
                return
            if len(data) < 4:
                self.stats.bad_requests += 1
                continue
            # The SDK sends NAT_REQUEST_MODELDEF and NAT_KEEPALIVE with size 0 and a NUL: the header's
            # size is not checked against the datagram.
            (message_id,) = struct.unpack_from("<H", data)
            if message_id == NAT_CONNECT:
                self.stats.connects += 1
                self._clients.add(address)
                self._reply(server_info(self.version), address)
            elif message_id == NAT_REQUEST_MODELDEF:
                self.stats.model_requests += 1
                self._reply(model_definitions(self.version, [(1, "Platform"), (2, "Base")]), address)
            elif message_id == NAT_KEEPALIVE:
                self.stats.keepalives += 1
            elif message_id == NAT_REQUEST:
                self._reply(_message(NAT_RESPONSE, struct.pack("<i", 0)), address)
            else:
                self.stats.bad_requests += 1
                self._reply(_message(NAT_UNRECOGNIZED_REQUEST, b""), address)

    def bodies(self, pose: NDArray[np.float64], tracked: bool) -> list[NatNetBody]:
        """The frame's rigid bodies for the platform at ``pose`` (robot base frame, m and rad): the
        platform at ``T · pose`` (its last tracked pose, flagged untracked, when ``tracked`` is false),
        the base at ``T``."""
        if tracked or self._platform is None:
            rotation = self._frame_rotation * _pose_rotation(pose)
            position = self._frame_rotation.apply(pose[:3]) + self._frame_position
            self._platform = y_up_wire(position, rotation)
        base = y_up_wire(self._frame_position, self._frame_rotation)
        return [
            NatNetBody(1, "Platform", self._platform[0], self._platform[1], tracked),  # type: ignore[arg-type]
            NatNetBody(2, "Base", base[0], base[1], True),  # type: ignore[arg-type]
        ]

    def send(self, capture_ns: int, pose: NDArray[np.float64], tracked: bool = True) -> None:
        """Stream one frame captured at ``capture_ns`` (the clock's ns) with the platform at ``pose``
        to every client."""
        self._frame_number += 1
        self.stats.frames += 1
        if not tracked:
            self.stats.untracked_frames += 1
        transmit_ns = self._clock_ns()
        packet = frame_of_data(
            self.version,
            self._frame_number,
            self.bodies(pose, tracked),
            (capture_ns - self._start_ns) * 1e-9,
            capture_ns * CLOCK_FREQUENCY_HZ // 1_000_000_000,
            transmit_ns * CLOCK_FREQUENCY_HZ // 1_000_000_000,
        )
        for client in list(self._clients):
            try:
                self._socket.sendto(packet, client)
            except OSError:
                self.stats.send_errors += 1
                self._clients.discard(client)
