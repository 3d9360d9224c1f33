"""A VRPN server (mainline protocol 07.35) for the tracker emulator: ``parapose emulate tracker
--protocol vrpn`` serves the emulated robot's pose as a motion-capture system's VRPN server would.

It listens on TCP ``host:port`` (a client that connects directly, as Parapose and mainline's
``tcp://`` names do) and on UDP ``host:port`` for mainline's connection requests (a datagram
``"HOST PORT"``: the server connects back to the client's TCP port, on the requester's address).
On each connection it sends its cookie (``"vrpn: ver. 07.35  0"``, 24 bytes), reads the client's,
describes its senders and the ``"vrpn_Tracker Pos_Quat"`` type, then sends one Pos_Quat message
per body and sample over TCP (a client's UDP description is read and not used: every message goes
over TCP, which mainline clients read as well). Byte layouts: ``docs/trackers-vrpn.md``.

The bodies, in a tracker frame that differs from the robot's base by the fixed transform ``T``
(``frame_transform``, a pose ``(x, y, z, α, β, γ)``): ``Platform = T·pose`` and ``Base = T``,
each served twice, as Vicon Tracker and OptiTrack Motive do (one tracker device per body, sensor
0: senders ``"Platform"`` and ``"Base"``) and as ``vrpn_server`` does (one device,
``tracker_name``, with the bodies as sensors 1 and 2). Units at the edge: metres, quaternion
``(x, y, z, w)``; timestamps: the capture time on the wall clock (``CLOCK_REALTIME``), as mainline
servers stamp their messages.
"""

from __future__ import annotations

import socket
import struct
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from ..errors import InvalidInputError

__all__ = ["COOKIE", "VrpnServer", "VrpnServerStats", "encode_message", "pose_quaternion_xyzw"]

COOKIE = b"vrpn: ver. 07.35  0".ljust(24, b"\0")
"""This server's cookie: the magic, two spaces, remote logging off, padded to 24 bytes."""
_HEADER = struct.Struct(">IIIiiI")  # length, sec, usec, sender, type, sequence
_POS_QUAT = struct.Struct(">ii7d")  # sensor, padding, x y z (m), qx qy qz qw
_SENDER_DESCRIPTION, _TYPE_DESCRIPTION, _DISCONNECT = -1, -2, -5
_POS_QUAT_TYPE_ID = 0
_BODY_SENDERS = ("Platform", "Base")
_MAX_OUTGOING = 1 << 20
"""Bytes queued for a client that does not read before it is dropped."""


def encode_message(sender: int, kind: int, body: bytes, time_ns: int = 0, sequence: int = 0) -> bytes:
    """One VRPN message: the 24-byte header (length = 24 + the body's, the timestamp as seconds and
    microseconds, sender, type, sequence) and the body zero-padded to 8 bytes."""
    sec, nsec = divmod(time_ns, 1_000_000_000)
    padding = b"\0" * (-len(body) % 8)
    header = _HEADER.pack(24 + len(body), sec & 0xFFFFFFFF, nsec // 1000, sender, kind, sequence)
    return header + body + padding


def _description(kind: int, id_: int, name: str) -> bytes:
    raw = name.encode() + b"\0"
    return encode_message(id_, kind, struct.pack(">I", len(raw)) + raw)


def pose_quaternion_xyzw(pose: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Position (3,) m and unit quaternion ``(x, y, z, w)`` (4,) of a pose ``(x, y, z, α, β, γ)``
    (m, rad; ``R = Rz(γ)·Ry(β)·Rx(α)``)."""
    p = np.asarray(pose, dtype=np.float64)
    return p[:3].copy(), Rotation.from_euler("ZYX", p[5:2:-1]).as_quat()


@dataclass
class VrpnServerStats:
    """Counts since the server started."""

    connections: int = 0
    """Clients that completed the cookie exchange."""
    refused_cookies: int = 0
    """Clients whose cookie was not VRPN 07.xx (disconnected)."""
    messages: int = 0
    """Pos_Quat messages queued to clients."""
    dropped_clients: int = 0
    """Clients gone (closed, a send failed, or too far behind)."""


class _Client:
    def __init__(self, sock: socket.socket) -> None:
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock = sock
        self.incoming = b""
        self.outgoing = bytearray(COOKIE)
        self.ready = False


class VrpnServer:
    """The server; :meth:`poll` does the socket work due now and never blocks.

    Parameters
    ----------
    host, port : str, int
        Where to listen (TCP and UDP; port 0: any free port, the same for both, see :attr:`address`).
    tracker_name : str
        The ``vrpn_server``-style device carrying both bodies as sensors 1 (Platform) and 2 (Base).
    frame_transform : array (6,)
        ``T``, the robot's base frame in the tracker's, ``(x, y, z, α, β, γ)`` m and rad.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 3883,
        tracker_name: str = "Tracker0",
        frame_transform: ArrayLike = (0.0,) * 6,
    ) -> None:
        transform = np.asarray(frame_transform, dtype=np.float64)
        if transform.shape != (6,) or not np.all(np.isfinite(transform)):
            raise InvalidInputError(f"VRPN emulator: frame transform {transform!r}: give 6 finite values")
        if not tracker_name or tracker_name in _BODY_SENDERS or "@" in tracker_name:
            raise InvalidInputError(
                f"VRPN emulator: tracker name {tracker_name!r}: give a non-empty name without '@', "
                f"not one of {_BODY_SENDERS}"
            )
        self.stats = VrpnServerStats()
        self._transform = Rotation.from_euler("ZYX", transform[5:2:-1]), transform[:3]
        self._senders = (*_BODY_SENDERS, tracker_name)
        self._clients: list[_Client] = []
        self._sequence = 0
        self._listen = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._requests = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._listen.bind((host, port))
            self._requests.bind((host, self._listen.getsockname()[1]))
        except OSError as error:
            self.close()
            raise InvalidInputError(
                f"VRPN emulator: cannot listen on {host}:{port} ({error.strerror}); choose another port"
            ) from None
        self._listen.listen(8)
        self._listen.setblocking(False)
        self._requests.setblocking(False)
        self._wall_minus_monotonic_ns = time.time_ns() - time.monotonic_ns()

    @property
    def address(self) -> tuple[str, int]:
        """Where it listens (host, port)."""
        host, port = self._listen.getsockname()[:2]
        return host, port

    @property
    def clients(self) -> int:
        """Clients past the cookie exchange now."""
        return sum(c.ready for c in self._clients)

    def close(self) -> None:
        """Close every connection and the listening sockets."""
        for client in self._clients:
            client.sock.close()
        self._clients.clear()
        self._listen.close()
        self._requests.close()

    def _accept(self) -> None:
        while True:
            try:
                sock, _ = self._listen.accept()
            except BlockingIOError:
                break
            self._clients.append(_Client(sock))
        while True:
            try:
                request, (address, _) = self._requests.recvfrom(256)
            except BlockingIOError:
                break
            fields = request.split(b"\0")[0].split()
            if len(fields) != 2 or not fields[1].isdigit():
                continue
            # Connect back to the requester's own address (never another host), at its TCP port.
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.settimeout(1.0)
            try:
                sock.connect((address, int(fields[1])))
            except OSError:
                sock.close()
                continue
            self._clients.append(_Client(sock))

    def _read(self, client: _Client) -> bool:
        try:
            data = client.sock.recv(65536)
        except BlockingIOError:
            return True
        except OSError:
            return False
        if not data:
            return False
        client.incoming += data
        if not client.ready:
            if len(client.incoming) < 24:
                return True
            cookie, client.incoming = client.incoming[:24], client.incoming[24:]
            if not cookie.startswith(b"vrpn: ver. 07."):
                self.stats.refused_cookies += 1
                return False
            client.ready = True
            self.stats.connections += 1
            for id_, name in enumerate(self._senders):
                client.outgoing += _description(_SENDER_DESCRIPTION, id_, name)
            client.outgoing += _description(_TYPE_DESCRIPTION, _POS_QUAT_TYPE_ID, "vrpn_Tracker Pos_Quat")
        # The client's own descriptions and its UDP description: framed, read, not used.
        while len(client.incoming) >= 24:
            length, _, _, _, kind, _ = _HEADER.unpack_from(client.incoming)
            total = 24 + -(-max(length - 24, 0) // 8) * 8
            if length < 24 or kind == _DISCONNECT:
                return False
            if len(client.incoming) < total:
                break
            client.incoming = client.incoming[total:]
        return True

    def _flush(self, client: _Client) -> bool:
        try:
            while client.outgoing:
                sent = client.sock.send(client.outgoing)
                del client.outgoing[:sent]
        except BlockingIOError:
            return len(client.outgoing) < _MAX_OUTGOING
        except OSError:
            return False
        return True

    def poll(self) -> None:
        """Accept connections and requests, read the clients, send what is queued."""
        self._accept()
        alive = []
        for client in self._clients:
            if self._read(client) and self._flush(client):
                alive.append(client)
            else:
                client.sock.close()
                self.stats.dropped_clients += 1
        self._clients = alive

    def bodies(self, pose: ArrayLike) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """``[(position m, quaternion x y z w)]`` of Platform (``T·pose``) and Base (``T``)."""
        rotation, position = self._transform
        p_position, p_quaternion = pose_quaternion_xyzw(pose)
        platform_rotation = rotation * Rotation.from_quat(p_quaternion)
        return [
            (rotation.apply(p_position) + position, platform_rotation.as_quat()),
            (position.copy(), rotation.as_quat()),
        ]

    def send(self, capture_ns: int, pose: ArrayLike) -> None:
        """Queue one sample, captured at ``capture_ns`` (``CLOCK_MONOTONIC``) with the robot's true pose
        ``(x, y, z, α, β, γ)``, to every client, and send it."""
        wall_ns = capture_ns + self._wall_minus_monotonic_ns
        messages = b""
        for index, (position, quaternion) in enumerate(self.bodies(pose)):
            body = _POS_QUAT.pack(0, 0, *position, *quaternion)
            tracker_body = _POS_QUAT.pack(index + 1, 0, *position, *quaternion)
            for sender, payload in ((index, body), (len(self._senders) - 1, tracker_body)):
                messages += encode_message(sender, _POS_QUAT_TYPE_ID, payload, wall_ns, self._sequence)
                self._sequence = (self._sequence + 1) & 0xFFFFFFFF
        for client in self._clients:
            if client.ready:
                client.outgoing += messages
                self.stats.messages += 4
        self.poll()
