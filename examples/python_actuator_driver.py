"""A Python actuator driver for ``parapose run``: the model to copy for your own hardware.

The runtime's built-in actuator I/O speaks the actuator UDP protocol (``docs/wire-formats.md``). When
your actuators sit behind something else — a vendor DAQ card with its own Python library, a CAN
adapter, a serial servo bus — write a class with two methods and name it in the run file::

    [actuators]
    kind = "python"
    driver = "my_driver.py:MyDriver"        # or "my_package.module:MyDriver"
    [actuators.options]                      # keyword arguments of MyDriver(...)
    robot = "127.0.0.1:9100"

The contract (``docs/actuator-driver.md``): ``read_state(timeout_s)`` and ``exchange(sequence, mode,
values, timeout_s)`` each return ``(angles_rad, voltages_v or None, flags)`` — or ``None`` when no reply
came within ``timeout_s`` (a missed reply: the supervisor stops the run after ``max_missed_replies`` in a
row). Raising is a device fault: the run makes a controlled stop with ``actuator_fault`` and the
report's ``actuators.driver_error`` carries the exception's text. Both methods run in the loop thread
under the GIL, inside every tick.

:class:`UdpActuatorDriver` below is a real, complete driver: it talks to the robot emulator (or a robot)
over UDP with a plain Python socket and :mod:`parapose.protocol`'s datagram codecs — sequence echo
check, stale and corrupt replies skipped and counted, timeout → ``None``, a closed driver → an
exception. It does what the built-in driver does, in Python, so the two can be compared
(``benches/bench_actuator_driver.py``).

Run as a script, it starts the two emulator processes (``EmulatorSession``), runs a short thesis
trajectory through ``run_experiment(..., actuators=UdpActuatorDriver(...))`` and prints how the run
ended and the loop timing::

    python examples/python_actuator_driver.py --out out/driver [--duration 1] [--rate 1000] [--tracker none]
"""

from __future__ import annotations

import argparse
import json
import socket
import time
from pathlib import Path
from typing import Any

from parapose.errors import InvalidInputError, ParaposeError, ProtocolError
from parapose.protocol import ACTUATOR_STATE_LEN, ActuatorCommand, ActuatorState

__all__ = ["ActuatorDriverError", "UdpActuatorDriver"]

Reply = tuple[Any, Any, int] | None
"""What a driver method returns: ``(angles_rad (6,), voltages_v (6,) or None, flags)``, or None."""

_QUERY_VALUES = (0.0,) * 6
"""The state query's values (sequence 0, voltage mode: the robot answers without applying them)."""


class ActuatorDriverError(ParaposeError, ConnectionError):
    """The driver cannot talk to the actuators at all (it was closed); the run stops with
    ``actuator_fault`` and this message in the report."""

    code = "actuator_driver_closed"


def _address(text: str, what: str) -> tuple[str, int]:
    """``"HOST:PORT"`` → ``(host, port)``, or an InvalidInputError that says how to write it."""
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise InvalidInputError(f'{what}: {text!r} is not HOST:PORT (e.g. "127.0.0.1:9100")')
    return host, int(port)


class UdpActuatorDriver:
    """The six actuators behind the actuator UDP protocol, in Python.

    Parameters
    ----------
    robot : str
        ``HOST:PORT`` of the robot's (or the emulator's) actuator socket.
    bind : str
        The local address, ``HOST:PORT`` (port 0: any free port).

    Attributes
    ----------
    exchanges, replies, stale, corrupt, timeouts : int
        Requests sent, replies accepted, replies skipped for not echoing the request's sequence (a late
        reply to an earlier command), datagrams the decoder refused, and requests with no valid reply
        in time (a refused port — nobody listening — counts here too, as for the built-in driver).

    Notes
    -----
    Every call allocates (the datagram bytes, NumPy arrays, the reply tuple); the built-in drivers do
    not. That, the GIL and the interpreter's own cost are what ``docs/actuator-driver.md`` measures.
    """

    def __init__(self, robot: str = "127.0.0.1:9100", bind: str = "0.0.0.0:0") -> None:
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._socket.bind(_address(bind, "bind"))
            self._socket.connect(_address(robot, "robot"))  # only the robot's datagrams arrive
        except BaseException:
            self._socket.close()
            raise
        self.exchanges = self.replies = self.stale = self.corrupt = self.timeouts = 0

    # -- the contract -------------------------------------------------------------------------

    def read_state(self, timeout_s: float) -> Reply:
        """The actuators' state without commanding them (the protocol's sequence-0 state query).

        Parameters
        ----------
        timeout_s : float
            How long to wait for the reply, s.

        Returns
        -------
        tuple or None
            ``(angles_rad, None, flags)``; None when no state came in time.
        """
        return self._request(0, "voltage", _QUERY_VALUES, timeout_s)

    def exchange(self, sequence: int, mode: str, values: list[float], timeout_s: float) -> Reply:
        """Send one command and wait for the state that echoes it.

        Parameters
        ----------
        sequence : int
            The command's number (from 1, one more per tick); the reply must echo it.
        mode : {"setpoint", "voltage"}
            ``values`` are joint setpoints (rad; the actuators' own servo follows them) or motor
            voltages (V).
        values : list of 6 float
            Actuator 1 first; finite and within limits (the supervisor's output guard saw to it).
        timeout_s : float
            How long the reply may take, s (the run file's ``loop.exchange_timeout_ms``).

        Returns
        -------
        tuple or None
            ``(angles_rad, None, flags)`` — this protocol carries no voltages; None for no reply.

        Raises
        ------
        ActuatorDriverError
            The driver was closed.
        """
        return self._request(sequence, mode, values, timeout_s)

    # -- the rest -----------------------------------------------------------------------------

    def _request(self, sequence: int, mode: Any, values: Any, timeout_s: float) -> Reply:
        if self._socket.fileno() < 0:
            raise ActuatorDriverError(
                "UdpActuatorDriver: the driver's socket is closed; make a new driver for the next run"
            )
        deadline_s = time.monotonic() + timeout_s
        self.exchanges += 1
        try:
            self._socket.send(ActuatorCommand(sequence, values, mode).encode())
        except ConnectionRefusedError:  # the previous datagram met a closed port: nobody listens
            self.timeouts += 1
            return None
        while True:
            # Past the deadline, still look once without waiting (timeout 0: non-blocking): send() gave
            # the GIL away, and taking it back may have taken longer than the reply did.
            self._socket.settimeout(max(deadline_s - time.monotonic(), 0.0))
            try:
                data = self._socket.recv(2 * ACTUATOR_STATE_LEN)
            except (TimeoutError, BlockingIOError, ConnectionRefusedError):
                self.timeouts += 1
                return None
            try:
                state = ActuatorState.decode(data)
            except ProtocolError:
                self.corrupt += 1
                continue
            if state.sequence != sequence:
                self.stale += 1
                continue
            self.replies += 1
            return state.joint_angles, None, state.flags

    @property
    def stats(self) -> dict[str, int]:
        """The counts, as the built-in driver reports them."""
        names = ("exchanges", "replies", "stale", "corrupt", "timeouts")
        return {name: getattr(self, name) for name in names}

    def close(self) -> None:
        """Close the socket (a later call raises :class:`ActuatorDriverError`)."""
        self._socket.close()

    def __enter__(self) -> UdpActuatorDriver:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------------
# The script: a short run against the emulated robot

RUN_FILE = """
[experiment]
name = "python-actuator-driver"
description = "thesis-experiment through a Python actuator driver, on the emulators"
[robot]
model = "thesis"
[controller]
use = "thesis-pi"
[trajectory]
thesis = "thesis-experiment"
duration_s = {duration_s}
[tracker]
kind = "{tracker}"
{tracker_keys}
[loop]
realtime = {realtime}
rate_hz = {rate_hz}
exchange_timeout_ms = {exchange_timeout_ms}
"""


def run_file_text(duration_s: float, tracker: str, tracker_bind: str, realtime: bool, rate_hz: float) -> str:
    """The script's run file: ``thesis-experiment`` on ``thesis``, the exchange timeout 80 % of the period
    (the run file's default at 1 kHz, 0.8 ms)."""
    keys = f'bind = "{tracker_bind}"' if tracker == "udp" else ""
    return RUN_FILE.format(
        duration_s=duration_s,
        tracker=tracker,
        tracker_keys=keys,
        realtime=str(realtime).lower(),
        rate_hz=rate_hz,
        exchange_timeout_ms=0.8e3 / rate_hz,
    )


def main() -> None:
    from parapose.emulate.session import EmulatorSession, SessionSettings
    from parapose.run import load_run_string, run_experiment

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output folder of the run (created)")
    parser.add_argument("--duration", type=float, default=1.0, help="trajectory duration, s (default 1)")
    parser.add_argument(
        "--tracker", choices=["udp", "none"], default="udp", help="emulated UDP tracker, or angle-only"
    )
    parser.add_argument("--rate", type=float, default=1000.0, help="loop rate, Hz (default 1000)")
    parser.add_argument(
        "--realtime", action="store_true", help="ask for SCHED_FIFO and locked memory (refusal not fatal)"
    )
    args = parser.parse_args()

    settings = SessionSettings(tracker="udp", realtime=args.realtime)
    with EmulatorSession(settings) as session:
        bind = session.tracker_driver()["bind"]
        run = load_run_string(run_file_text(args.duration, args.tracker, bind, args.realtime, args.rate))
        with UdpActuatorDriver(robot=session.robot_address, bind="127.0.0.1:0") as driver:
            result = run_experiment(run, args.out, actuators=driver, figures=False)
            counts = driver.stats
    report = result.report
    stop, timing = report["stop"], report["timing"]
    us = 1e6
    print(f"stop: {stop['name']} at t = {stop['time_s']:.3f} s ({stop['message']})")
    if report["actuators"]["driver_error"]:
        print(f"driver error: {report['actuators']['driver_error']}")
    print(
        f"loop: {timing['ticks']} ticks, compute p50 {timing['compute']['p50_s'] * us:.0f} us "
        f"p99 {timing['compute']['p99_s'] * us:.0f} us; period error p99 "
        f"{timing['period_error']['p99_s'] * us:.0f} us max {timing['period_error']['max_s'] * us:.0f} us; "
        f"{timing['overruns']} overruns; missed replies {report['missed_replies']}"
    )
    print(f"driver: {counts}")
    if stop["name"] == "actuator_missed_reply":
        print("(a loaded machine delays the emulator and the driver: try --rate 500 or --realtime)")
    (args.out / "driver.json").write_text(json.dumps(counts, indent=2) + "\n", encoding="utf-8")
    print(f"results in {args.out}")


if __name__ == "__main__":
    main()
