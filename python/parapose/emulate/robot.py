"""The emulated robot: a scenario's plant in real time behind the actuator UDP protocol.

:class:`RobotEmulator` runs the digital twin's plant — the scenario's plant robot, its six actuators
(motor models or spread, servo, seed) and its potentiometer zero offsets — at a fixed rate (1 kHz by
default) on absolute deadlines, in Rust with the GIL released (``parapose_rt::emulator``). It
answers every actuator command datagram (``docs/wire-formats.md``) at once with an actuator state
echoing the command's sequence: the potentiometer angles of the latest tick (rad) and the flags
``fault`` (a plant step failed; latched), ``stopped`` (the command watchdog holds the robot at
0 V) and ``at_limit`` (a setpoint was clamped into the joint limits, or a joint is beyond them).
A command is held (zero-order hold) from the next tick on; before the first one the robot rests at
its home pose. Datagrams that are not valid commands are counted and not answered. With
``pose_to`` the true platform pose goes out each tick as a pose datagram (capture time =
CLOCK_MONOTONIC ns) — the side channel of the tracker emulator.

Examples
--------
>>> from parapose.emulate.robot import RobotEmulator
>>> emulator = RobotEmulator(bind="127.0.0.1:0")  # doctest: +SKIP
>>> with emulator:  # runs in a background thread until the block ends  # doctest: +SKIP
...     talk_to(emulator.address)
>>> emulator.stats["commands"]  # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
import threading
from types import TracebackType
from typing import Any, TypeVar

from .. import _core
from ..errors import ParaposeError
from ..robot.robot import Robot
from ..sim.scenario import Scenario, load_scenario
from ..sim.simulation import actuator_arguments

__all__ = [
    "DEFAULT_BIND",
    "DEFAULT_SCENARIO",
    "BackgroundRun",
    "RobotEmulator",
    "RobotEmulatorError",
    "parse_address",
]

DEFAULT_SCENARIO = "thesis-experiment"
"""The scenario whose plant is emulated by default (plant robot ``thesis-as-built``)."""
DEFAULT_BIND = "127.0.0.1:9100"
"""The default address of the actuator socket."""
_MAX_RATE_HZ = 20_000.0


class RobotEmulatorError(ParaposeError, ValueError):
    """The robot emulator was refused its settings.

    ``code``: ``invalid_address``, ``invalid_rate``, ``invalid_watchdog``, ``invalid_duration``,
    ``invalid_seed``, ``bind_failed`` (the port is taken or not ours), ``pose_channel_failed``,
    ``home_unreachable``, ``invalid_plant``, ``unsupported_kind`` (a 6-UPS plant), ``already_running``.
    """

    code = "robot_emulator"


def rss_plant(scenario: Scenario, emulator: str) -> _core.RobotModel:
    """The scenario's 6-RSS plant; a 6-UPS one is refused (``unsupported_kind``): the emulators
    serve crank robots (a strut plant runs on the twin, ``parapose simulate``)."""
    plant = scenario.plant
    if not isinstance(plant, Robot):
        raise RobotEmulatorError(
            f"scenario {scenario.name}: the plant {plant.name!r} is a 6-UPS robot; the {emulator} serves "
            "6-RSS robots (give a thesis scenario, or run this one with parapose simulate)",
            code="unsupported_kind",
        )
    return plant._model


def parse_address(text: str, what: str = "address") -> tuple[str, int]:
    """``"HOST:PORT"`` as ``(host, port)``; ``[v6]:port`` for IPv6. Port 0 = any free port.

    Raises
    ------
    RobotEmulatorError
        ``invalid_address`` when ``text`` is not of that form or the port is not in 0 … 65535.
    """
    host, sep, port = text.rpartition(":")
    host = host.removeprefix("[").removesuffix("]")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise RobotEmulatorError(
            f"{what}: {text!r} is not HOST:PORT with a port in 0 … 65535 (e.g. 127.0.0.1:9100)",
            code="invalid_address",
        )
    return host, int(port)


def _refused(error: _core.EmulatorError) -> RobotEmulatorError:
    code, message = error.args
    return RobotEmulatorError(str(message), code=str(code))


_Emulator = TypeVar("_Emulator", bound="BackgroundRun")


class BackgroundRun:
    """An emulator whose :meth:`run` can go on in a background thread: :meth:`start`, :meth:`stop`,
    :attr:`running`, :meth:`join`, and a context manager (started on entry, stopped and joined on
    exit). A subclass sets ``_core`` (its ``_core`` emulator, with ``stop()``), ``stats``,
    ``_thread = None`` and ``_thread_name``, and defines ``run(duration_s)``."""

    _core: Any
    _thread: threading.Thread | None
    _thread_name = "emulator"
    stats: dict[str, Any]

    def run(self, duration_s: float | None = None) -> dict[str, Any]:
        """Run in this thread until :meth:`stop` or ``duration_s``; the stats (the subclass's)."""
        raise NotImplementedError(f"{type(self).__name__} defines run()")

    def start(self, duration_s: float | None = None) -> None:
        """Run in a background thread (see :meth:`run`); :meth:`join` waits for it."""
        if self.running:
            raise RobotEmulatorError("the emulator is already running", code="already_running")
        self._thread = threading.Thread(
            target=self.run, args=(duration_s,), name=self._thread_name, daemon=True
        )
        self._thread.start()

    def stop(self) -> None:
        """Ask the run to end within one tick; safe from any thread and from a signal handler."""
        self._core.stop()

    @property
    def running(self) -> bool:
        """Whether a background run (:meth:`start`) is still going."""
        return self._thread is not None and self._thread.is_alive()

    def join(self, timeout_s: float | None = None) -> dict[str, Any]:
        """Wait for the background run to end; returns its stats."""
        if self._thread is not None:
            self._thread.join(timeout_s)
        return self.stats

    def __enter__(self: _Emulator) -> _Emulator:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.stop()
        self.join()


class RobotEmulator(BackgroundRun):
    """A scenario's plant in real time behind the actuator UDP protocol (see the module docs).

    Parameters
    ----------
    scenario : str, path or Scenario
        Whose plant robot and actuators to emulate (default ``thesis-experiment``).
    bind : str
        ``HOST:PORT`` of the actuator socket (port 0 = any free port; see :attr:`address`).
    rate_hz : float
        Plant steps per second, Hz (1 … 20000).
    pose_to : str or None
        ``HOST:PORT`` to send the true pose to each tick (the tracker emulator); None = no side
        channel.
    seed : int or None
        Replaces the scenario's actuator seed (parameter spread, sensor noise, zero offsets): another
        robot of the same make. None = the scenario's.
    watchdog_s : float
        After the first command, no command for this long holds the robot at 0 V (``stopped``)
        until the next one, s; ``math.inf`` = no watchdog.
    realtime : bool
        Ask the OS for SCHED_FIFO (priority 80) and locked memory for the run's thread; a refusal
        (no ``CAP_SYS_NICE``, an ``RLIMIT_MEMLOCK``) is reported in the stats (``sched_fifo``,
        ``memory_lock``), never fatal.

    Raises
    ------
    RobotEmulatorError
        A bad setting (with its ``code``), or a socket that cannot be bound.
    ScenarioError
        An unknown or malformed scenario.
    """

    def __init__(
        self,
        scenario: str | os.PathLike[str] | Scenario = DEFAULT_SCENARIO,
        *,
        bind: str = DEFAULT_BIND,
        rate_hz: float = 1000.0,
        pose_to: str | None = None,
        seed: int | None = None,
        watchdog_s: float = 0.1,
        realtime: bool = False,
    ) -> None:
        parse_address(bind, "bind")
        if pose_to is not None:
            parse_address(pose_to, "pose_to")
        if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= _MAX_RATE_HZ):
            raise RobotEmulatorError(
                f"rate_hz = {rate_hz}: must be within 1 … {_MAX_RATE_HZ:g} Hz (e.g. 1000)",
                code="invalid_rate",
            )
        if seed is not None and not 0 <= seed < 2**64:
            raise RobotEmulatorError(f"seed = {seed}: must be in 0 … 2**64 - 1", code="invalid_seed")
        self.scenario = load_scenario(scenario)
        try:
            self._core = _core.RobotEmulator(
                rss_plant(self.scenario, "robot emulator"),
                actuator_arguments(self.scenario),
                bind=bind,
                rate_hz=float(rate_hz),
                pose_to=pose_to,
                seed=seed,
                watchdog_s=float(watchdog_s),
                realtime=bool(realtime),
            )
        except _core.EmulatorError as error:
            raise _refused(error) from None
        self.pose_to = pose_to
        self.stats = {}
        self._thread = None
        self._thread_name = "robot-emulator"

    @property
    def address(self) -> str:
        """``HOST:PORT`` the actuator socket is bound to (the real port when bound to port 0)."""
        return self._core.address

    @property
    def host_port(self) -> tuple[str, int]:
        """:attr:`address` as ``(host, port)``, ready for ``socket.sendto``."""
        return parse_address(self.address)

    @property
    def rate_hz(self) -> float:
        """Plant steps per second, Hz."""
        return self._core.rate_hz

    def run(self, duration_s: float | None = None) -> dict[str, Any]:
        """Run in this thread until :meth:`stop` or ``duration_s`` (s; None = until stopped).

        Returns the stats (cumulative over runs): ``ticks``, ``commands``, ``replies``,
        ``bad_datagrams``, ``overruns``, ``skipped_deadlines``, ``watchdog_stops``, ``faulted``,
        ``pose_datagrams``, ``pose_errors``, ``sched_fifo`` and ``memory_lock`` (what the OS gave
        the thread: ``granted``, ``refused (errno …)``, ``not_requested``), and ``period_error`` /
        ``lateness`` / ``compute`` (``{"p50_s", "p99_s", "max_s", "mean_s"}``) of the ticks.
        """
        if duration_s is not None and not (math.isfinite(duration_s) and duration_s >= 0):
            raise RobotEmulatorError(
                f"duration_s = {duration_s}: must be finite and >= 0 s (or None: until stopped)",
                code="invalid_duration",
            )
        self.stats = dict(self._core.run(duration_s))
        return self.stats

    def __repr__(self) -> str:
        name, address = self.scenario.name, self.address
        return f"RobotEmulator(scenario={name!r}, address={address!r}, rate_hz={self.rate_hz:g})"
