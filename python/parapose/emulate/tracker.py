"""The tracker emulator: the robot emulator's true pose, seen as a C-Track would see it.

It receives the true platform pose as pose datagrams on a UDP side channel (the robot emulator sends
one per tick), samples it at the tracker's rate, adds the tracker's noise, loses samples at the
dropout rate, holds each sample back by the latency, and emits it as the thesis's 77-byte ASCII frame
on a serial pseudo-terminal it creates (the runtime opens the device path it prints, as it would open
the real tracker's port), or as a pose datagram over UDP. A separate process, so the runtime is tested
through real I/O.

With ``record_truth`` it also writes every true pose it receives to a CSV
(:mod:`~parapose.emulate.truth`), to score a run of the runtime against the truth.

Clock: capture times are ``time.monotonic_ns()`` (Linux ``CLOCK_MONOTONIC``), the clock the runtime
reads on the same machine, so a pose datagram's ``capture_time_ns`` needs no conversion there.
"""

from __future__ import annotations

import collections
import math
import os
import socket
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..errors import InvalidInputError
from ..protocol import CtrackEncoder, PoseDatagram, ProtocolError
from .natnet import NatNetServer
from .qtm import EMULATED_BODIES, QtmServer, emulated_bodies
from .truth import TruthRecorder
from .vrpn import VrpnServer

__all__ = ["TrackerEmulator", "TrackerEmulatorConfig", "TrackerEmulatorStats"]

Output = Literal["pty", "udp", "natnet", "vrpn", "qtm"]


@dataclass(frozen=True)
class TrackerEmulatorConfig:
    """What the emulated tracker does (SI).

    Attributes
    ----------
    source_port : int
        UDP port on ``host`` where the true pose arrives (0: any free port, see
        :attr:`TrackerEmulator.source_address`).
    output : {"pty", "udp", "natnet", "vrpn", "qtm"}
        ASCII frames on a new pseudo-terminal, pose datagrams to ``udp_target``, or a motion-capture
        server serving the bodies ``Platform`` and ``Base``: NatNet on ``natnet_port``
        (:mod:`~parapose.emulate.natnet`), VRPN on ``server_port`` (:mod:`~parapose.emulate.vrpn`) or
        QTM RT on ``qtm_port`` (:mod:`~parapose.emulate.qtm`). A dropout is a frame with the platform
        untracked (NatNet, QTM) or a body not updated (VRPN, which has no tracking flag).
    udp_target : (str, int), optional
        Where the pose datagrams go (``output = "udp"``).
    rate_hz : float
        Samples per second (C-Track: 29).
    latency_s : float
        From capture to emission, s (thesis: 35 ms).
    position_sigma_m, angle_sigma_rad : float
        Standard deviation of the Gaussian noise on x, y, z (m) and on the angles (rad).
    dropout : float
        Probability that a sample is lost, in [0, 1).
    seed : int
        Seed of the noise and the dropouts.
    angle_unit : {"rad", "deg"}
        Angle unit of the ASCII frame's fields.
    host : str
        Address the side channel (and a protocol server) binds to.
    natnet_port : int
        ``output = "natnet"``: the command port of the NatNet server (Motive's 1510; 0: any free
        port, see :attr:`TrackerEmulator.natnet_address`).
    natnet_version : (int, int)
        The NatNet version served (:data:`~parapose.emulate.natnet.NATNET_VERSIONS`).
    server_port : int
        ``output = "vrpn"``: TCP (and UDP) port of the VRPN server (3883; 0: any free port).
    qtm_port : int
        ``output = "qtm"``: the QTM server's TCP port (0: any free one, see :attr:`TrackerEmulator.qtm`).
    frame_transform : tuple of 6 floats
        ``T``, the robot's base in the tracker's frame, ``(x, y, z, α, β, γ)`` m and rad: a protocol
        server serves ``Platform = T·pose`` and ``Base = T``.
    """

    source_port: int = 0
    output: Output = "pty"
    udp_target: tuple[str, int] | None = None
    rate_hz: float = 29.0
    latency_s: float = 0.035
    position_sigma_m: float = 3e-5
    angle_sigma_rad: float = 5e-5
    dropout: float = 0.0
    seed: int = 0
    angle_unit: Literal["rad", "deg"] = "rad"
    host: str = "127.0.0.1"
    natnet_port: int = 1510
    natnet_version: tuple[int, int] = (4, 1)
    server_port: int = 3883
    qtm_port: int = 0
    frame_transform: tuple[float, ...] = (0.0,) * 6

    def __post_init__(self) -> None:
        def require(ok: bool, message: str) -> None:
            if not ok:
                raise InvalidInputError(f"tracker emulator: {message}")

        require(
            self.output in ("pty", "udp", "natnet", "vrpn", "qtm"),
            f"output {self.output!r}: use 'pty' or 'udp' (or a motion-capture server: 'natnet', 'vrpn', "
            "'qtm')",
        )
        require(
            self.output != "udp" or self.udp_target is not None,
            "output 'udp' needs a target HOST:PORT (--udp)",
        )
        require(math.isfinite(self.rate_hz) and self.rate_hz > 0, f"rate {self.rate_hz} Hz: must be > 0")
        require(
            math.isfinite(self.latency_s) and self.latency_s >= 0, f"latency {self.latency_s} s: must be >= 0"
        )
        for name in ("position_sigma_m", "angle_sigma_rad"):
            value = getattr(self, name)
            require(math.isfinite(value) and value >= 0, f"{name} {value}: must be >= 0")
        require(0 <= self.dropout < 1, f"dropout {self.dropout}: must be in [0, 1)")
        require(0 <= self.source_port < 65536, f"source port {self.source_port}: must be in 0..65535")
        require(0 <= self.qtm_port < 65536, f"QTM port {self.qtm_port}: must be in 0..65535")
        frame = self.frame_transform
        require(
            len(frame) == 6 and all(map(math.isfinite, frame)), f"frame_transform {frame}: 6 finite values"
        )


@dataclass
class TrackerEmulatorStats:
    """Counts since the emulator started."""

    true_poses: int = 0
    """Pose datagrams received on the side channel."""
    bad_datagrams: int = 0
    """Side-channel datagrams refused by the decoder."""
    captured: int = 0
    """Samples taken (at the rate), with a true pose known."""
    no_pose: int = 0
    """Sample instants before any true pose had arrived (nothing emitted)."""
    dropped: int = 0
    """Samples lost on purpose (dropout)."""
    emitted: int = 0
    """Frames or datagrams written."""
    write_errors: int = 0
    """Writes that failed (nobody reading a full pty, an unreachable UDP target)."""


@dataclass
class _Pending:
    due_ns: int
    capture_ns: int
    pose: np.ndarray = field(repr=False)
    tracked: bool = True


class TrackerEmulator:
    """An emulated tracker; :meth:`poll` does the work due now and never blocks.

    Opens its side-channel socket and its output (a pseudo-terminal in raw mode, or a UDP socket)
    when made; :meth:`close` releases them (also on ``with``).

    Parameters
    ----------
    config : TrackerEmulatorConfig
        What the tracker does.
    clock_ns : callable
        The clock of the capture times, ns (``CLOCK_MONOTONIC``).
    record_truth : path-like, optional
        Write every true pose received (its ``capture_time_ns`` and the pose, m and rad) to this
        CSV (:class:`~parapose.emulate.truth.TruthRecorder`); the rows are buffered and written in
        chunks and by :meth:`close`.
    """

    def __init__(
        self,
        config: TrackerEmulatorConfig,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        record_truth: str | os.PathLike[str] | None = None,
    ) -> None:
        self.config = config
        self.stats = TrackerEmulatorStats()
        self._clock_ns = clock_ns
        self._rng = np.random.default_rng(config.seed)
        self._period_ns = round(1e9 / config.rate_hz)
        self._latency_ns = round(config.latency_s * 1e9)
        self._sigma = np.array([config.position_sigma_m] * 3 + [config.angle_sigma_rad] * 3)
        self._pending: collections.deque[_Pending] = collections.deque()
        self._true_pose: np.ndarray | None = None
        self._sequence = 0
        self._encoder = CtrackEncoder(config.angle_unit)
        self.truth: TruthRecorder | None = None if record_truth is None else TruthRecorder(record_truth)
        """The truth recording (``record_truth``), or None."""
        self._source = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._source.bind((config.host, config.source_port))
        except OSError as error:
            self._source.close()
            if self.truth is not None:
                self.truth.close()
            raise InvalidInputError(
                f"tracker emulator: cannot listen on {config.host}:{config.source_port} ({error.strerror}); "
                "choose another --source-port"
            ) from None
        self._source.setblocking(False)
        self._pty: tuple[int, int] | None = None
        self._udp: socket.socket | None = None
        self._natnet: NatNetServer | None = None
        self.vrpn: VrpnServer | None = None
        """The VRPN server (``output = "vrpn"``)."""
        self.device: str | None = None
        """The pseudo-terminal's path for the runtime (``output = "pty"``)."""
        self.qtm: QtmServer | None = None
        """The QTM RT server (``output = "qtm"``)."""
        if config.output == "qtm":
            self.qtm = QtmServer(EMULATED_BODIES, config.host, config.qtm_port, config.rate_hz)
        elif config.output == "pty":
            master, slave = os.openpty()
            tty.setraw(slave)  # no echo, no line discipline: the bytes as written
            os.set_blocking(master, False)
            self._pty = (master, slave)
            self.device = os.ttyname(slave)
        elif config.output == "natnet":
            try:
                self._natnet = NatNetServer(
                    config.host, config.natnet_port, config.natnet_version, config.frame_transform, clock_ns
                )
            except InvalidInputError:
                self.close()
                raise
        elif config.output == "vrpn":
            try:
                self.vrpn = VrpnServer(
                    config.host, config.server_port, frame_transform=config.frame_transform
                )
            except InvalidInputError:
                self.close()
                raise
        else:
            self._udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._udp.setblocking(False)
        self._next_capture_ns = self._clock_ns()

    @property
    def source_address(self) -> tuple[str, int]:
        """Where to send the true pose (host, port)."""
        host, port = self._source.getsockname()[:2]
        return host, port

    @property
    def natnet_address(self) -> tuple[str, int] | None:
        """Where the NatNet server's command channel listens (``output = "natnet"``), else None."""
        return None if self._natnet is None else self._natnet.address

    def __enter__(self) -> TrackerEmulator:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        """Write the rest of the truth recording; release the sockets and the pseudo-terminal."""
        if self.truth is not None:
            self.truth.close()
        self._source.close()
        if self._udp is not None:
            self._udp.close()
        if self._natnet is not None:
            self._natnet.close()
        if self.vrpn is not None:
            self.vrpn.close()
        if self.qtm is not None:
            self.qtm.close()
        if self._pty is not None:
            for fd in self._pty:
                os.close(fd)
            self._pty = None

    def _receive(self) -> None:
        while True:
            try:
                data = self._source.recv(512)
            except BlockingIOError:
                return
            try:
                datagram = PoseDatagram.decode(data)
            except ProtocolError:
                self.stats.bad_datagrams += 1
                continue
            self._true_pose = datagram.pose
            self.stats.true_poses += 1
            if self.truth is not None:
                self.truth.add(datagram.capture_time_ns, datagram.pose)

    def _capture(self, now_ns: int) -> None:
        while self._next_capture_ns <= now_ns:
            capture_ns = self._next_capture_ns
            self._next_capture_ns += self._period_ns
            if self._true_pose is None:
                self.stats.no_pose += 1
                continue
            self.stats.captured += 1
            tracked = not (self.config.dropout > 0 and self._rng.random() < self.config.dropout)
            if not tracked:
                self.stats.dropped += 1
                if self._natnet is None and self.qtm is None:  # those say so: an untracked frame
                    continue
            noisy = self._true_pose + self._sigma * self._rng.standard_normal(6)
            self._pending.append(_Pending(capture_ns + self._latency_ns, capture_ns, noisy, tracked))

    def _emit(self, sample: _Pending) -> None:
        try:
            if self.qtm is not None:
                pose = sample.pose if sample.tracked else None
                bodies = emulated_bodies(pose, self.config.frame_transform)
                self.qtm.send_frame(sample.capture_ns // 1000, self._sequence, bodies)
            elif self._pty is not None:
                os.write(self._pty[0], self._encoder.encode(sample.pose))
            elif self._natnet is not None:
                self._natnet.send(sample.capture_ns, sample.pose, sample.tracked)
            elif self._udp is not None and self.config.udp_target is not None:
                datagram = PoseDatagram(self._sequence, sample.capture_ns, sample.pose)
                self._udp.sendto(datagram.encode(), self.config.udp_target)
            elif self.vrpn is not None:
                self.vrpn.send(sample.capture_ns, sample.pose)
            self._sequence += 1
            self.stats.emitted += 1
        except (OSError, ProtocolError):
            self.stats.write_errors += 1

    def poll(self) -> float:
        """Take the true poses that arrived, capture and emit what is due; the seconds until the next
        event (a capture or an emission)."""
        self._receive()
        if self._natnet is not None:
            self._natnet.poll()
        if self.vrpn is not None:
            self.vrpn.poll()
        if self.qtm is not None:
            self.qtm.poll()
        now_ns = self._clock_ns()
        self._capture(now_ns)
        while self._pending and self._pending[0].due_ns <= now_ns:
            self._emit(self._pending.popleft())
        next_ns = self._next_capture_ns
        if self._pending:
            next_ns = min(next_ns, self._pending[0].due_ns)
        return max(0.0, (next_ns - self._clock_ns()) * 1e-9)

    def run(self, duration_s: float | None = None, should_stop: Callable[[], bool] = lambda: False) -> None:
        """Poll until ``duration_s`` has passed or ``should_stop()`` is true, sleeping in between (at
        most 1 ms, so a true pose is never older than that when sampled)."""
        end_ns = None if duration_s is None else self._clock_ns() + round(duration_s * 1e9)
        while not should_stop() and (end_ns is None or self._clock_ns() < end_ns):
            time.sleep(min(self.poll(), 1e-3))
