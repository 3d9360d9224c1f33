"""An emulated Qualisys Track Manager real-time server (QTM RT 1.x, little-endian, over TCP).

What a client of QTM sees on its RT port (22223): the welcome ``QTM RT Interface connected``, the
answers to ``Version 1.N`` (8 <= N <= 26), ``QTMVersion``, ``ByteOrder``, ``GetState``,
``GetParameters 6D`` (the 6DOF bodies' XML, names in order: the data's body index + 1 is their
1-based id), ``GetCurrentFrame 6D`` and ``StreamFrames AllFrames|Frequency:N 6D|6DRes`` /
``StreamFrames Stop``; an error packet for anything else. Data packets carry the timestamp (µs,
the capture time on this machine's ``CLOCK_MONOTONIC``), the frame number and the 6D component:
per body x, y, z in mm and the rotation matrix in column order, all NaN for a body not tracked.
:meth:`QtmServer.restart` closes every client (after the ``QTM shutting down`` event), as QTM
does when it closes, and listens again.

:class:`QtmServer` never blocks: :meth:`~QtmServer.poll` accepts clients and answers commands,
:meth:`~QtmServer.send_frame` streams a frame to the clients that asked for it. The tracker
emulator (:mod:`~parapose.emulate.tracker`, ``output = "qtm"``) drives it with the robot's true
pose. Proven against Qualisys's own Python SDK (``qtm-rt``) in ``tests/test_emulate_qtm.py``.
"""

from __future__ import annotations

import collections
import math
import re
import socket
import struct
from dataclasses import dataclass, field
from xml.sax.saxutils import escape

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from ..errors import InvalidInputError

__all__ = ["EMULATED_BODIES", "QtmBody", "QtmServer", "body_of_pose", "emulated_bodies"]

# Packet types and the events used.
_ERROR, _COMMAND, _XML, _DATA, _NO_MORE_DATA, _EVENT = 0, 1, 2, 3, 4, 6
_EVENT_CONNECTED, _EVENT_SHUTTING_DOWN = 1, 12
_COMPONENT_6D, _COMPONENT_6D_RESIDUAL = 5, 11
_WELCOME = "QTM RT Interface connected"
_QTM_VERSION = "QTM Version is 2.17 (build 9000), Parapose emulator"
_VERSIONS = range(8, 27)
# The largest command a client may send before it is dropped (bytes).
_MAX_COMMAND = 1 << 16


@dataclass(frozen=True)
class QtmBody:
    """One rigid body of a frame: position (mm) and rotation matrix (3, 3), or untracked."""

    position_mm: NDArray[np.float64] | None
    rotation: NDArray[np.float64] | None = None

    @property
    def tracked(self) -> bool:
        return self.position_mm is not None and self.rotation is not None

    def values(self) -> list[float]:
        """The 12 float32 values on the wire: x, y, z, then the matrix column by column."""
        if self.position_mm is None or self.rotation is None:
            return [math.nan] * 12
        return [*self.position_mm.tolist(), *np.asarray(self.rotation).T.reshape(9).tolist()]


def body_of_pose(pose: ArrayLike) -> QtmBody:
    """The body of a pose ``(x, y, z, alpha, beta, gamma)`` (m, rad; ``R = Rz Ry Rx``)."""
    p = np.asarray(pose, dtype=np.float64)
    rotation = Rotation.from_euler("xyz", p[3:]).as_matrix()  # extrinsic x, y, z: Rz Ry Rx
    return QtmBody(p[:3] * 1e3, rotation)


def _packet(packet_type: int, payload: bytes) -> bytes:
    return struct.pack("<II", len(payload) + 8, packet_type) + payload


def _text(packet_type: int, text: str) -> bytes:
    return _packet(packet_type, text.encode() + b"\0")


def data_packet(timestamp_us: int, frame_number: int, bodies: list[QtmBody], residual: bool = False) -> bytes:
    """A data packet with one 6D component (type 11, a residual of 0 per body, if ``residual``)."""
    body_format = "<13f" if residual else "<12f"
    rows = b"".join(struct.pack(body_format, *b.values(), *([0.0] if residual else [])) for b in bodies)
    six_d = struct.pack("<IHH", len(bodies), 0, 0) + rows
    component = struct.pack("<II", len(six_d) + 8, _COMPONENT_6D_RESIDUAL if residual else _COMPONENT_6D)
    return _packet(_DATA, struct.pack("<QII", timestamp_us, frame_number & 0xFFFFFFFF, 1) + component + six_d)


def parameters_xml(names: list[str], version: str) -> str:
    """The 6D parameters as QTM writes them (the elements a client reads: the names, in order)."""
    bodies = "".join(
        f'<Body><Name>{escape(name)}</Name><Enabled>true</Enabled><Color R="255" G="0" B="0"/>'
        "<MaximumResidual>10</MaximumResidual><MinimumMarkersInBody>3</MinimumMarkersInBody>"
        "<Points></Points></Body>"
        for name in names
    )
    tag = f"QTM_Parameters_Ver_{version}"
    return f"<{tag}><The_6D><Bodies>{len(names)}</Bodies>{bodies}</The_6D></{tag}>"


@dataclass
class _Client:
    sock: socket.socket
    inbox: bytearray = field(default_factory=bytearray)
    version: str = "1.0"
    streaming: bool = False
    residual: bool = False
    divisor: int = 1


_STREAM = re.compile(r"^streamframes\s+(allframes|frequency:(\d+))\s+(.+)$")


class QtmServer:
    """A QTM RT server on ``host:port`` (port 0: any free one, see :attr:`address`) with ``names``.

    ``rate_hz`` is the rate :meth:`send_frame` is called at (for ``Frequency:N`` streaming).
    """

    def __init__(
        self, names: list[str], host: str = "127.0.0.1", port: int = 0, rate_hz: float = 100.0
    ) -> None:
        self.names = list(names)
        self.rate_hz = rate_hz
        self.stats: collections.Counter[str] = collections.Counter()
        """Counts since it started: ``connections``, ``commands`` (``refused_commands`` of them with
        an error), ``frames`` (given to :meth:`send_frame`), ``sent`` (data packets, one per
        streaming client and frame), ``restarts``."""
        self._clients: list[_Client] = []
        self._latest: bytes | None = None
        self._host, self._port = host, port
        self._listener = self._listen(port)
        self._port = self._listener.getsockname()[1]

    def _listen(self, port: int) -> socket.socket:
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            listener.bind((self._host, port))
        except OSError as error:
            listener.close()
            raise InvalidInputError(
                f"QTM emulator: cannot listen on {self._host}:{port} ({error.strerror}); "
                "choose another --qtm-port"
            ) from None
        listener.listen(8)
        listener.setblocking(False)
        return listener

    @property
    def address(self) -> tuple[str, int]:
        """Where clients connect (host, port)."""
        return self._host, self._port

    @property
    def streaming_clients(self) -> int:
        return sum(c.streaming for c in self._clients)

    def close(self) -> None:
        for client in self._clients:
            client.sock.close()
        self._clients.clear()
        self._listener.close()

    def restart(self) -> None:
        """Close every client as QTM does when it closes (the event first), then listen again."""
        for client in self._clients:
            self._send(client, _packet(_EVENT, bytes([_EVENT_SHUTTING_DOWN])))
            client.sock.close()
        self._clients.clear()
        self._listener.close()
        self._listener = self._listen(self._port)
        self.stats["restarts"] += 1

    def poll(self) -> None:
        """Accept new clients and answer the commands that arrived (never blocks)."""
        while True:
            try:
                sock, _ = self._listener.accept()
            except (BlockingIOError, OSError):
                break
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            client = _Client(sock)
            self._clients.append(client)
            self.stats["connections"] += 1
            self._send(client, _text(_COMMAND, _WELCOME))
        for client in list(self._clients):
            self._read(client)

    def _read(self, client: _Client) -> None:
        while True:
            try:
                data = client.sock.recv(4096)
            except BlockingIOError:
                break
            except OSError:
                data = b""
            if not data or len(client.inbox) > _MAX_COMMAND:
                self._drop(client)
                return
            client.inbox += data
        while len(client.inbox) >= 8:
            size, packet_type = struct.unpack_from("<II", client.inbox)
            if size < 8:
                self._drop(client)
                return
            if len(client.inbox) < size:
                break
            payload = bytes(client.inbox[8:size])
            del client.inbox[:size]
            if packet_type == _COMMAND:
                self._command(client, payload.rstrip(b"\0").decode(errors="replace").strip())

    def _drop(self, client: _Client) -> None:
        client.sock.close()
        if client in self._clients:
            self._clients.remove(client)

    def _send(self, client: _Client, packet: bytes) -> bool:
        try:
            client.sock.sendall(packet)
        except OSError:  # a full buffer (a client that does not read) or a closed one
            self._drop(client)
            return False
        return True

    def _command(self, client: _Client, command: str) -> None:
        self.stats["commands"] += 1
        reply = self._answer(client, command.lower())
        if reply is not None:
            if reply[0] == _ERROR:
                self.stats["refused_commands"] += 1
            self._send(client, reply)

    def _answer(self, client: _Client, command: str) -> bytes | None:
        words = command.split()
        if not words:
            return _text(_ERROR, "Parse error")
        if words[0] == "version" and len(words) == 2:
            major, _, minor = words[1].partition(".")
            if major == "1" and minor.isdigit() and int(minor) in _VERSIONS:
                client.version = words[1]
                return _text(_COMMAND, f"Version set to {words[1]}")
            return _text(_ERROR, "Version NOT supported")
        if command == "qtmversion":
            return _text(_COMMAND, _QTM_VERSION)
        if command == "byteorder":
            return _text(_COMMAND, "Byte order is little endian")
        if command == "getstate":
            return _packet(_EVENT, bytes([_EVENT_CONNECTED]))
        if words[0] == "getparameters" and set(words[1:]) <= {"6d", "all"} and len(words) > 1:
            return _text(_XML, parameters_xml(self.names, client.version))
        if command == "getcurrentframe 6d":
            return self._latest if self._latest is not None else _packet(_NO_MORE_DATA, b"")
        if command == "streamframes stop":
            client.streaming = False
            return None
        match = _STREAM.match(command)
        if match is None:
            return _text(_ERROR, "Parse error")
        components = match.group(3).split()
        if components not in (["6d"], ["6dres"]):
            return _text(_ERROR, f"This emulator streams 6D or 6DRes only, not {' '.join(components)}")
        frequency = match.group(2)
        client.divisor = 1 if frequency is None else max(1, round(self.rate_hz / max(1, int(frequency))))
        client.streaming, client.residual = True, components == ["6dres"]
        return None

    def send_frame(self, timestamp_us: int, frame_number: int, bodies: list[QtmBody]) -> None:
        """Stream one frame (bodies in the order of :attr:`names`) to every streaming client."""
        self.stats["frames"] += 1
        packets = {False: data_packet(timestamp_us, frame_number, bodies)}
        self._latest = packets[False]
        for client in list(self._clients):
            if client.streaming and frame_number % client.divisor == 0:
                if client.residual not in packets:
                    packets[client.residual] = data_packet(timestamp_us, frame_number, bodies, residual=True)
                if self._send(client, packets[client.residual]):
                    self.stats["sent"] += 1


EMULATED_BODIES = ["Platform", "Base"]
"""The bodies the tracker emulator serves: the platform (id 1) and a reference on the robot's base (id 2)."""


def emulated_bodies(platform_pose: ArrayLike | None, frame_transform: ArrayLike) -> list[QtmBody]:
    """The frame of :data:`EMULATED_BODIES`: the platform at ``T · platform_pose`` (``None``: not
    tracked) and the base reference at ``T``, ``T = frame_transform`` the pose of the robot's base
    frame in QTM's (m, rad)."""
    t = np.asarray(frame_transform, dtype=np.float64)
    base = body_of_pose(t)
    if platform_pose is None or base.rotation is None or base.position_mm is None:
        return [QtmBody(None), base]
    p = body_of_pose(platform_pose)
    assert p.rotation is not None and p.position_mm is not None
    platform = QtmBody(base.rotation @ p.position_mm + base.position_mm, base.rotation @ p.rotation)
    return [platform, base]
