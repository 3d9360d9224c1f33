"""The thesis's two-PC setup on one machine: the robot emulator and the tracker emulator as separate
processes (``parapose emulate robot``, ``parapose emulate tracker``), wired as the real ones are.

:class:`EmulatorSession` starts the tracker emulator first (its side-channel port is where the robot
emulator sends the true pose), then the robot emulator, reads the addresses each prints on its first
lines, and stops both (SIGTERM, then SIGKILL) when the session ends. The runtime then talks to them
through real I/O: the actuator UDP protocol to the robot, and the tracker's serial pseudo-terminal
(``tracker="pty"``), its pose datagrams (``tracker="udp"``) or its QTM RT server (``tracker="qtm"``).
"""

from __future__ import annotations

import math
import os
import selectors
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import IO, Any, Literal

from ..errors import ParaposeError
from .tracker import TrackerEmulatorConfig

__all__ = ["EmulatorSession", "EmulatorSessionError", "SessionSettings"]

_START_TIMEOUT_S = 120.0
"""How long a process may take to print its addresses: a cold Python start imports every command (3 s of CPU;
41 s of wall time at load 12 on 2 cores, past the 30 s this was)."""
_STOP_TIMEOUT_S = 5.0


class EmulatorSessionError(ParaposeError, RuntimeError):
    """An emulator process did not start (or died); the message carries what it printed."""

    code = "emulator_failed"


@dataclass(frozen=True)
class SessionSettings:
    """What the two emulators do (SI).

    Attributes
    ----------
    scenario : str
        The robot emulator's scenario (its plant; default ``thesis-experiment``: the as-built robot).
    robot_seed : int or None
        Replaces the scenario's actuator seed.
    tracker : {"pty", "udp", "natnet", "vrpn", "qtm"}
        ASCII frames on a pseudo-terminal, pose datagrams over UDP, or a motion-capture server on
        127.0.0.1: NatNet (unicast; bodies ``Platform`` and ``Base``), VRPN (its devices ``Platform``
        and ``Base``) or QTM RT (bodies ``Platform`` and ``Base``); the runtime reads the platform
        relative to the base.
    frame_transform : six floats
        With a motion-capture server: ``T``, the robot's base in the tracker's frame (m, rad).
    tracker_rate_hz, tracker_latency_s, noise_position_m, noise_angle_rad, dropout, tracker_seed
        The tracker emulator's settings; the defaults are
        :class:`~parapose.emulate.tracker.TrackerEmulatorConfig`'s (thesis: 29 Hz, 35 ms, 0.03 mm,
        0.05 mrad, 0).
    watchdog_s : float
        The robot emulator's command watchdog, s.
    record_truth : path-like or None
        Where the tracker emulator writes the true poses it receives (CSV, ``parapose.run.log``).
    realtime : bool
        Ask for SCHED_FIFO for both emulators (and locked memory for the robot emulator's loop); a
        refusal is not fatal.
    protocol : {"udp", "dynamixel"}
        The robot emulator's: the actuator datagrams over UDP, or six Dynamixel servos on a pty
        (``parapose emulate robot --protocol dynamixel``; ids 1 … 6, zero 2048 ticks).
    """

    scenario: str = "thesis-experiment"
    robot_seed: int | None = None
    tracker: Literal["pty", "udp", "natnet", "vrpn", "qtm"] = "pty"
    frame_transform: tuple[float, ...] = (0.0,) * 6
    tracker_rate_hz: float = TrackerEmulatorConfig.rate_hz
    tracker_latency_s: float = TrackerEmulatorConfig.latency_s
    noise_position_m: float = TrackerEmulatorConfig.position_sigma_m
    noise_angle_rad: float = TrackerEmulatorConfig.angle_sigma_rad
    dropout: float = TrackerEmulatorConfig.dropout
    tracker_seed: int = TrackerEmulatorConfig.seed
    watchdog_s: float = 0.1
    record_truth: str | os.PathLike[str] | None = None
    realtime: bool = True
    protocol: Literal["udp", "dynamixel"] = "udp"


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class _Process:
    """A ``python -m parapose`` child whose first lines are read as ``key value`` pairs."""

    def __init__(self, name: str, arguments: Sequence[str], keys: Sequence[str]) -> None:
        self.name = name
        command = [sys.executable, "-m", "parapose", *arguments]
        self.process = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        self._stderr: str | None = None
        self.values = self._read(keys)

    def _read(self, keys: Sequence[str]) -> dict[str, str]:
        """The ``key value`` lines for ``keys`` (unbuffered reads of stdout, with a deadline)."""
        stdout: IO[str] = self.process.stdout  # type: ignore[assignment]
        fd = stdout.fileno()
        values: dict[str, str] = {}
        pending = b""
        deadline = time.monotonic() + _START_TIMEOUT_S
        with selectors.DefaultSelector() as selector:
            selector.register(fd, selectors.EVENT_READ)
            while len(values) < len(keys):
                if time.monotonic() > deadline or self.process.poll() is not None:
                    self.stop()
                    raise EmulatorSessionError(
                        f"the {self.name} emulator did not start: {self.output()}", code="emulator_failed"
                    )
                if not selector.select(timeout=0.1):
                    continue
                pending += os.read(fd, 4096)
                *lines, pending = pending.split(b"\n")
                for line in lines:
                    key, _, value = line.decode(errors="replace").strip().partition(" ")
                    if key in keys:
                        values[key] = value
        return values

    def output(self) -> str:
        """What the process printed on stderr (once stopped), one line."""
        if self._stderr is None:
            return "(still running)"
        return "; ".join(line for line in self._stderr.splitlines() if line.strip())[-2000:] or "(nothing)"

    @property
    def alive(self) -> bool:
        return self.process.poll() is None

    def signal(self, number: int) -> None:
        if self.alive:
            self.process.send_signal(number)

    def stop(self) -> int | None:
        """SIGTERM, then SIGKILL after a grace period; the exit status."""
        self.signal(signal.SIGTERM)
        try:
            return self.process.wait(_STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return self.process.wait(_STOP_TIMEOUT_S)
        finally:
            if self._stderr is None and self.process.stderr is not None:
                self._stderr = self.process.stderr.read()
            for stream in (self.process.stdout, self.process.stderr):
                if stream is not None:
                    stream.close()


class EmulatorSession:
    """The robot emulator and the tracker emulator as two processes (a context manager).

    Attributes
    ----------
    robot_address : str
        ``HOST:PORT`` of the robot emulator's actuator socket.
    tracker_device : str or None
        The tracker's pseudo-terminal (``tracker="pty"``).
    tracker_port : int or None
        The UDP port the tracker sends pose datagrams to (``tracker="udp"``), on 127.0.0.1.
    natnet_server, vrpn_server : str or None
        ``HOST:PORT`` of the tracker's NatNet or VRPN server (``tracker="natnet"``, ``"vrpn"``).
    """

    def __init__(self, settings: SessionSettings | None = None) -> None:
        self.settings = settings or SessionSettings()
        s = self.settings
        self.tracker_port: int | None = None
        tracker_args = [
            "emulate",
            "tracker",
            "--rate",
            repr(s.tracker_rate_hz),
            "--latency-ms",
            repr(s.tracker_latency_s * 1e3),
            "--noise-mm",
            repr(s.noise_position_m * 1e3),
            "--noise-mrad",
            repr(s.noise_angle_rad * 1e3),
            "--dropout",
            repr(s.dropout),
            "--seed",
            str(s.tracker_seed),
        ]
        if s.tracker == "udp":
            self.tracker_port = _free_udp_port()
            tracker_args += ["--udp", f"127.0.0.1:{self.tracker_port}"]
        t = s.frame_transform
        transform = [*(repr(v * 1e3) for v in t[:3]), *(repr(math.degrees(v)) for v in t[3:])]
        if s.tracker == "natnet":
            tracker_args += ["--protocol", "natnet", "--natnet-port", "0", "--frame-transform", *transform]
        if s.tracker in ("vrpn", "qtm"):
            tracker_args += ["--protocol", s.tracker, "--port", "0", "--frame-transform", *transform]
        if s.record_truth is not None:
            tracker_args += ["--record-truth", os.fspath(s.record_truth)]
        if s.realtime:
            tracker_args.append("--realtime")
        self._tracker = _Process("tracker", tracker_args, ["source", s.tracker])
        source = self._tracker.values["source"]
        self.tracker_device = self._tracker.values.get("pty")
        self.natnet_server: str | None = self._tracker.values.get("natnet")
        self.vrpn_server: str | None = self._tracker.values.get("vrpn")
        robot_args = [
            "emulate",
            "robot",
            "--scenario",
            s.scenario,
            "--bind",
            "127.0.0.1:0",
            "--pose-to",
            source,
            "--watchdog",
            repr(s.watchdog_s),
        ]
        if s.realtime:
            robot_args.append("--realtime")
        robot_args += ["--protocol", s.protocol]
        if s.robot_seed is not None:
            robot_args += ["--seed", str(s.robot_seed)]
        try:
            self._robot = _Process("robot", robot_args, ["robot"])
        except EmulatorSessionError:
            self._tracker.stop()
            raise
        self.robot_address = self._robot.values["robot"].removeprefix(f"{s.protocol} ").strip()
        """``HOST:PORT`` of the actuator socket, or the servos' pty (``protocol = "dynamixel"``)."""

    def tracker_driver(self) -> dict[str, Any]:
        """The runtime's tracker settings for this session's tracker."""
        if self.tracker_device is not None:
            return {"kind": "serial", "device": self.tracker_device}
        if self.natnet_server is not None:
            server = self.natnet_server.strip()
            return {
                "kind": "natnet",
                "address": server,
                "local": "127.0.0.1:0",
                "body": "Platform",
                "base_body": "Base",
            }
        if self.vrpn_server is not None:
            return {"kind": "vrpn", "address": self.vrpn_server, "body": "Platform", "base_body": "Base"}
        if self.settings.tracker == "qtm":
            address = self._tracker.values["qtm"]
            return {"kind": "qtm", "address": address, "body": "Platform", "base_body": "Base"}
        return {"kind": "udp", "bind": f"127.0.0.1:{self.tracker_port}"}

    def actuators_driver(self) -> dict[str, Any]:
        """The runtime's actuator settings for this session's robot."""
        if self.settings.protocol == "dynamixel":
            return {"kind": "dynamixel", "device": self.robot_address, "ids": [1, 2, 3, 4, 5, 6]}
        return {"kind": "udp", "robot": self.robot_address, "bind": "127.0.0.1:0"}

    def kill_tracker(self) -> None:
        """Kill the tracker emulator at once (SIGKILL): a tracker that dies mid-run."""
        self._tracker.signal(signal.SIGKILL)
        self._tracker.process.wait(_STOP_TIMEOUT_S)

    def kill_robot(self) -> None:
        """Kill the robot emulator at once (SIGKILL): a robot controller that dies mid-run."""
        self._robot.signal(signal.SIGKILL)
        self._robot.process.wait(_STOP_TIMEOUT_S)

    def stop_robot(self) -> None:
        """Stop the robot emulator (SIGTERM): a robot that stops answering mid-run."""
        self._robot.stop()

    @property
    def alive(self) -> bool:
        """Whether both processes run."""
        return self._tracker.alive and self._robot.alive

    def close(self) -> None:
        """Stop both processes (the tracker last, so that it writes its truth recording)."""
        self._robot.stop()
        self._tracker.stop()

    def __enter__(self) -> EmulatorSession:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
