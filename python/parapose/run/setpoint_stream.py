"""Streaming pose setpoints to a running Parapose: the sender's side (docs/cooperation.md).

A planner, or the bridge of an industrial robot's controller, sends one
:class:`~parapose.protocol.SetpointDatagram` per setpoint over UDP to the runtime's receiver
(``crates/parapose-rt/src/drivers/setpoint_stream.rs``), which checks each one and follows the
stream through its jerk-limited filter. :class:`SetpointStream` numbers the datagrams and stamps
each with the sender's monotonic clock (only differences of it matter: the receiver estimates
the offset between the two machines' clocks from the fastest datagrams).

Examples
--------
A bridge in ten lines (``robot.planned_pose()`` is the user's, m and rad)::

    import time
    from parapose.run.setpoint_stream import SetpointStream

    with SetpointStream(("192.168.1.30", 47200)) as stream:
        while robot.running():
            pose, velocity = robot.planned_pose()      # (6,) m, rad; (6,) m/s, rad/s or None
            stream.send(pose, velocity)
            time.sleep(0.004)                          # 250 Hz
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterable
from types import TracebackType

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidInputError
from ..protocol import SetpointDatagram

__all__ = ["DEFAULT_SETPOINT_PORT", "SetpointStream", "parse_address", "play_poses"]

DEFAULT_SETPOINT_PORT = 47200
"""The port of the examples and the CLI when none is given (the receiver binds what its run file says)."""


def parse_address(text: str) -> tuple[str, int]:
    """``"HOST:PORT"`` or ``"HOST"`` (port :data:`DEFAULT_SETPOINT_PORT`) as ``(host, port)``.

    Raises
    ------
    InvalidInputError
        Not ``HOST[:PORT]`` with a port in 1 to 65535.
    """
    host, _, port_text = text.rpartition(":") if ":" in text else (text, "", str(DEFAULT_SETPOINT_PORT))
    if not host or not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise InvalidInputError(f"setpoint address {text!r}: expected HOST[:PORT] with a port in 1-65535")
    return host, int(port_text)


class SetpointStream:
    """A sender of pose setpoints over UDP.

    Parameters
    ----------
    address : (host, port) or str
        The runtime's receiver (``"HOST:PORT"`` accepted).
    clock_ns : callable, optional
        The sender's clock, ns (default :func:`time.monotonic_ns`); each setpoint is stamped with it
        unless :meth:`send` is given its time.
    first_sequence : int
        The first datagram's sequence number (default 1); one more per datagram.
    """

    def __init__(
        self,
        address: tuple[str, int] | str,
        *,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        first_sequence: int = 1,
    ) -> None:
        self._address = parse_address(address) if isinstance(address, str) else address
        self._clock_ns = clock_ns
        self._sequence = int(first_sequence)
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    @property
    def address(self) -> tuple[str, int]:
        """Where the setpoints go."""
        return self._address

    def now_ns(self) -> int:
        """The sender's clock now, ns."""
        return self._clock_ns()

    @property
    def next_sequence(self) -> int:
        """The sequence number of the next datagram."""
        return self._sequence

    def send(self, pose: ArrayLike, velocity: ArrayLike | None = None, time_ns: int | None = None) -> int:
        """Sends one setpoint; returns its sequence number.

        Parameters
        ----------
        pose : array_like, shape (6,)
            x, y, z (m), alpha, beta, gamma (rad).
        velocity : array_like, shape (6,), optional
            The pose's rate, m/s and rad/s (the receiver extrapolates with it to its tick's time;
            without it, it differences successive setpoints).
        time_ns : int, optional
            The time the pose is for on the sender's clock, ns (default: now).

        Raises
        ------
        InvalidInputError
            A wrong shape or a NaN or infinite value (nothing is sent).
        OSError
            The datagram could not be sent.
        """
        stamp = self._clock_ns() if time_ns is None else time_ns
        vector = None if velocity is None else np.asarray(velocity, dtype=float)
        data = SetpointDatagram(self._sequence, stamp, np.asarray(pose, dtype=float), vector).encode()
        self._socket.sendto(data, self._address)
        self._sequence += 1
        return self._sequence - 1

    def close(self) -> None:
        """Closes the socket."""
        self._socket.close()

    def __enter__(self) -> SetpointStream:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()


def play_poses(
    stream: SetpointStream,
    poses: Iterable[ArrayLike],
    times_s: Iterable[float] | None = None,
    *,
    sleep: Callable[[float], None] = time.sleep,
) -> int:
    """Sends ``poses`` (each (6,), m and rad): at ``times_s`` (s from the start, increasing), each
    stamped with its planned time on the stream's clock; without times, each as it comes (stamped
    when sent). The velocity is left to the receiver. Returns the number sent."""
    sent = 0
    if times_s is None:
        for pose in poses:
            stream.send(pose)
            sent += 1
        return sent
    start_ns = stream.now_ns()
    for pose, at_s in zip(poses, times_s, strict=True):
        due_ns = start_ns + round(at_s * 1e9)
        wait_s = (due_ns - stream.now_ns()) * 1e-9
        if wait_s > 0:
            sleep(wait_s)
        stream.send(pose, time_ns=due_ns)
        sent += 1
    return sent
