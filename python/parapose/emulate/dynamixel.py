"""Six emulated Dynamixel servos on a pseudo-terminal, with a scenario's plant behind their position loop.

:class:`DynamixelEmulator` runs the digital twin's plant — the scenario's plant robot and its six
actuators — at a fixed rate (1 kHz by default) on absolute deadlines, in Rust with the GIL released
(``parapose_rt::drivers::dynamixel_emulator``), behind six XM430-W350 servos (model number 1020)
speaking ROBOTIS's Protocol 2.0 on a pseudo-terminal (:attr:`~DynamixelEmulator.device`): Ping, Read,
Write, Sync Read, Sync Write on the e-Manual's control table (operating mode 11, torque enable 64,
hardware error status 70, goal position 116, present position 132, …). While a servo's torque is
on, its joint follows the goal position through the twin's servo model; present position is the
true joint angle in ticks through each servo's mapping (``servos``: ids, zero ticks, directions,
ticks per revolution, transmission ratios, as the run file's ``[actuators]``). With ``pose_to``
the true platform pose goes out each tick as a pose datagram (the tracker emulator's side channel).

Faults for the tests (:meth:`~DynamixelEmulator.inject`): a hardware error (torque off, the alert
bit in the servo's statuses), an error status, a mute servo, corrupted CRCs.

Examples
--------
>>> from parapose.emulate.dynamixel import DynamixelEmulator
>>> with DynamixelEmulator() as emulator:  # doctest: +SKIP
...     talk_to(emulator.device)  # e.g. dynamixel_sdk.PortHandler(emulator.device)
>>> emulator.register(1, 64, 1)  # torque enable of joint 1's servo, once stopped  # doctest: +SKIP
0
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any, cast

from .. import _core
from ..sim.scenario import Scenario, load_scenario
from ..sim.simulation import actuator_arguments
from .robot import DEFAULT_SCENARIO, BackgroundRun, RobotEmulatorError, parse_address, rss_plant

__all__ = ["DEFAULT_SERVOS", "DynamixelEmulator"]

DEFAULT_SERVOS: Mapping[str, Sequence[int] | int] = {"ids": [1, 2, 3, 4, 5, 6]}
"""Ids 1 … 6 in leg order, zero at 2048 ticks, direction +1, 4096 ticks per revolution, direct drive."""
_MAX_RATE_HZ = 20_000.0


def _refused(error: _core.EmulatorError) -> RobotEmulatorError:
    code, message = error.args
    return RobotEmulatorError(str(message), code=str(code))


class DynamixelEmulator(BackgroundRun):
    """Six Dynamixel servos on a pty with a scenario's plant behind them (see the module docs).

    Parameters
    ----------
    scenario : str, path or Scenario
        Whose plant robot and actuators to emulate (default ``thesis-experiment``).
    servos : mapping or None
        ``ids`` (six, in leg order) and optionally ``zero_ticks``, ``directions`` (one per id),
        ``ticks_per_rev``, ``ratios`` (a number or one per joint); None = :data:`DEFAULT_SERVOS`.
    rate_hz : float
        Plant steps per second, Hz (1 … 20000).
    model_number : int
        What the servos report to Ping and at address 0 (XM430-W350: 1020).
    pose_to : str or None
        ``HOST:PORT`` to send the true pose to each tick; None = no side channel.
    seed : int or None
        Replaces the scenario's actuator seed.
    realtime : bool
        Ask for SCHED_FIFO and locked memory for the run's thread (a refusal is reported, not fatal).

    Raises
    ------
    RobotEmulatorError
        A bad setting (``invalid_rate``, ``invalid_servos``, ``invalid_address``, ``pty_failed``, …).
    """

    def __init__(
        self,
        scenario: str | os.PathLike[str] | Scenario = DEFAULT_SCENARIO,
        *,
        servos: Mapping[str, Any] | None = None,
        rate_hz: float = 1000.0,
        model_number: int = 1020,
        pose_to: str | None = None,
        seed: int | None = None,
        realtime: bool = False,
    ) -> None:
        if pose_to is not None:
            parse_address(pose_to, "pose_to")
        if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= _MAX_RATE_HZ):
            raise RobotEmulatorError(
                f"rate_hz = {rate_hz}: must be within 1 … {_MAX_RATE_HZ:g} Hz (e.g. 1000)",
                code="invalid_rate",
            )
        if not 0 <= model_number <= 0xFFFF:
            raise RobotEmulatorError(
                f"model_number = {model_number}: must be in 0 … 65535", code="invalid_servos"
            )
        if seed is not None and not 0 <= seed < 2**64:
            raise RobotEmulatorError(f"seed = {seed}: must be in 0 … 2**64 - 1", code="invalid_seed")
        self.scenario = load_scenario(scenario)
        try:
            self._core = _core.DynamixelEmulator(
                rss_plant(self.scenario, "Dynamixel emulator"),
                actuator_arguments(self.scenario),
                servos=cast("_core.DynamixelServos", dict(servos if servos is not None else DEFAULT_SERVOS)),
                rate_hz=float(rate_hz),
                model_number=int(model_number),
                pose_to=pose_to,
                seed=seed,
                realtime=bool(realtime),
            )
        except _core.EmulatorError as error:
            raise _refused(error) from None
        self.pose_to = pose_to
        self.stats = {}
        self._thread = None
        self._thread_name = "dynamixel-emulator"

    @property
    def device(self) -> str:
        """The pseudo-terminal's path: the serial device a client opens."""
        return self._core.device

    @property
    def rate_hz(self) -> float:
        """Plant steps per second, Hz."""
        return self._core.rate_hz

    def run(self, duration_s: float | None = None) -> dict[str, Any]:
        """Run in this thread until :meth:`stop` or ``duration_s`` (s; None = until stopped).

        Returns the stats (cumulative): ``packets``, ``bad_packets``, ``statuses``,
        ``error_statuses``, ``corrupted``, ``sync_writes``, ``ignored_items``, ``dropped_output``,
        ``pose_datagrams``, ``pose_errors``, ``faulted``, the tick timing and ``sched_fifo`` /
        ``memory_lock``.
        """
        self.stats = dict(self._core.run(duration_s))
        return self.stats

    def inject(
        self,
        joint: int | None = None,
        *,
        hardware_error: int | None = None,
        status_error: int | None = None,
        mute: bool | None = None,
        corrupt_every: int | None = None,
    ) -> None:
        """Inject faults (while running or not): into the servo of ``joint`` (1 … 6) a
        ``hardware_error`` (bits of address 70: 0x01 input voltage, 0x04 overheating, 0x08 motor
        encoder, 0x10 electrical shock, 0x20 overload; the servo turns its torque off and sets the
        alert bit), a ``status_error`` (1 … 7 in every status it sends, 0 = none), ``mute`` (it stops
        answering); and ``corrupt_every`` = n: every n-th status packet of any servo has a bad CRC."""
        self._core.inject(
            joint,
            hardware_error=hardware_error,
            status_error=status_error,
            mute=mute,
            corrupt_every=corrupt_every,
        )

    def register(self, joint: int, address: int, length: int = 1) -> int:
        """The control table item of ``length`` bytes (1, 2, 4) at ``address`` of ``joint``'s servo (1 … 6);
        only while not running (e.g. torque enable, 64, after a run)."""
        return self._core.register(joint, address, length)

    def true_angles(self) -> list[float]:
        """The plant's true joint angles, rad (while not running)."""
        return list(self._core.true_angles())

    def __repr__(self) -> str:
        name, device = self.scenario.name, self.device
        return f"DynamixelEmulator(scenario={name!r}, device={device!r}, rate_hz={self.rate_hz:g})"
