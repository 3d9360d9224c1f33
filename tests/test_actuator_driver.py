"""The Python actuator-driver interface (``docs/actuator-driver.md``): the example driver against a
loopback robot socket, and through the runtime against the robot emulator — as an instance and named
in a run file; a driver that raises, one that returns a wrong shape, one that lacks a method.

The runs assert stop codes and counts, never timing. The machine may be loaded (on the shared 2-core
development machine the emulator, not realtime here, went 50 ms without answering), so the run file
gives the robot more time than the defaults: 200 Hz with a 4.5 ms exchange timeout (the runtime's own
first state query waits only that long and is not retried), and 1000 missed replies in a row before a
stop (a missed reply is not what is tested here).
"""

from __future__ import annotations

import importlib.util
import socket
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from parapose.emulate.session import EmulatorSession, SessionSettings
from parapose.errors import InvalidInputError
from parapose.protocol import ActuatorCommand, ActuatorState
from parapose.run import DriverSpec, RunError, load_driver, load_run_file, load_run_string, run_experiment
from runfiles import thesis_run

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "python_actuator_driver.py"

RUN = thesis_run(
    0.3,
    name="driver",
    sections="""
[tracker]
kind = "none"
[loop]
realtime = false
rate_hz = 200
exchange_timeout_ms = 4.5
[safety]
max_missed_replies = 1000
""",
)


@pytest.fixture(scope="module")
def example() -> ModuleType:
    """examples/python_actuator_driver.py as a module."""
    spec = importlib.util.spec_from_file_location("python_actuator_driver", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def session() -> Iterator[EmulatorSession]:
    """One robot emulator (and its tracker) for every run of this module."""
    with EmulatorSession(SessionSettings(tracker="udp", realtime=False)) as emulators:
        yield emulators


# -- the driver alone, against a loopback socket playing the robot ----------------------------


@pytest.fixture
def robot_socket() -> Iterator[socket.socket]:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as robot:
        robot.bind(("127.0.0.1", 0))
        robot.settimeout(2.0)
        yield robot


def _driver_for(example: ModuleType, robot: socket.socket) -> Any:
    host, port = robot.getsockname()
    return example.UdpActuatorDriver(robot=f"{host}:{port}", bind="127.0.0.1:0")


def test_the_driver_skips_stale_and_corrupt_replies_and_returns_the_echo(example, robot_socket) -> None:
    angles = np.linspace(-0.1, 0.1, 6)
    with _driver_for(example, robot_socket) as driver:
        assert driver.read_state(0.001) is None  # nobody answers; the robot learns the driver's address
        _, client = robot_socket.recvfrom(256)
        robot_socket.sendto(ActuatorState(6, angles + 1.0).encode(), client)  # stale: an earlier command
        robot_socket.sendto(b"PPAS not a state datagram", client)  # corrupt
        robot_socket.sendto(ActuatorState(7, angles, at_limit=True).encode(), client)
        reply = driver.exchange(7, "setpoint", [0.01] * 6, 1.0)
        assert reply is not None
        got_angles, voltages, flags = reply
        np.testing.assert_array_equal(got_angles, angles)
        assert voltages is None and flags == ActuatorState(7, angles, at_limit=True).flags
        command = ActuatorCommand.decode(robot_socket.recv(256))
        assert (command.sequence, command.mode) == (7, "setpoint")
        np.testing.assert_array_equal(command.values, [0.01] * 6)
        assert driver.stats == {"exchanges": 2, "replies": 1, "stale": 1, "corrupt": 1, "timeouts": 1}


def test_no_reply_in_time_is_none_and_a_closed_driver_raises(example, robot_socket) -> None:
    driver = _driver_for(example, robot_socket)
    assert driver.read_state(0.01) is None
    query = ActuatorCommand.decode(robot_socket.recv(256))
    assert query.sequence == 0 and query.mode == "voltage"  # the protocol's state query
    assert driver.stats["timeouts"] == 1
    driver.close()
    with pytest.raises(example.ActuatorDriverError, match="socket is closed"):
        driver.exchange(1, "setpoint", [0.0] * 6, 0.01)


def test_a_bad_address_option_is_refused_with_the_form_to_use(example) -> None:
    with pytest.raises(InvalidInputError, match="HOST:PORT"):
        example.UdpActuatorDriver(robot="localhost")


# -- the driver in the runtime, against the robot emulator -----------------------------------


def test_the_example_driver_instance_runs_to_the_end(example, session, tmp_path) -> None:
    text = RUN.replace('kind = "none"', f'kind = "udp"\nbind = "{session.tracker_driver()["bind"]}"')
    run = load_run_string(text)
    with example.UdpActuatorDriver(robot=session.robot_address, bind="127.0.0.1:0") as driver:
        result = run_experiment(run, tmp_path, actuators=driver, figures=False)
    report = result.report
    assert result.finished, report["stop"]
    assert report["actuators"] == {"kind": "python", "driver_error": None}
    # Every command went through the driver, and the three state queries (run_experiment's, start_run's
    # and the runtime's before its first tick).
    assert driver.exchanges == report["commands_sent"] + 3, (driver.stats, report["commands_sent"])
    assert driver.replies + driver.timeouts == driver.exchanges
    assert report["tracker_samples_used"] > 0 and result.log_path.is_file()


def test_the_example_driver_named_in_a_run_file_runs_to_the_end(session, tmp_path) -> None:
    path = tmp_path / "run.toml"
    path.write_text(
        RUN
        + f'[actuators]\nkind = "python"\ndriver = "{EXAMPLE}:UdpActuatorDriver"\n'
        + f'[actuators.options]\nrobot = "{session.robot_address}"\nbind = "127.0.0.1:0"\n',
        encoding="utf-8",
    )
    run = load_run_file(path)
    assert run.actuators.kind == "python"
    result = run_experiment(run, tmp_path / "out", figures=False)
    assert result.finished, result.report["stop"]
    assert result.report["actuators"]["kind"] == "python"


def _faulty(example: ModuleType, robot: str, after: int, fault: str) -> Any:
    """The example driver, made to fail from its ``after``-th exchange on."""

    class Faulty(example.UdpActuatorDriver):  # type: ignore[name-defined,misc]
        def exchange(self, sequence: int, mode: str, values: list[float], timeout_s: float) -> Any:
            reply = super().exchange(sequence, mode, values, timeout_s)
            if sequence < after or reply is None:
                return reply
            if fault == "raise":
                raise OSError("DAQ card: amplifier 3 over temperature")
            angles, voltages, flags = reply
            if fault == "flag":
                return angles, voltages, flags | 0x01  # the state's fault bit
            return angles[:5], voltages, flags

    return Faulty(robot=robot, bind="127.0.0.1:0")


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        ("raise", "amplifier 3 over temperature"),
        ("shape", "return (angles_rad: 6 floats, voltages_v: 6 floats or None, flags: int)"),
        ("flag", None),
    ],
)
def test_a_failing_driver_stops_the_run_with_actuator_fault(
    example, session, tmp_path, fault: str, message: str | None
) -> None:
    run = load_run_string(RUN)
    with _faulty(example, session.robot_address, 5, fault) as driver:
        result = run_experiment(run, tmp_path, actuators=driver, figures=False)
    report = result.report
    assert report["stop"]["name"] == "actuator_fault" and not result.finished
    if message is None:  # the fault flag is the actuators' report, not the driver's failure
        assert report["actuators"]["driver_error"] is None and int(report["stop"]["value"]) & 0x01
    else:
        assert message in report["actuators"]["driver_error"]
    assert report["stop"]["tick"] < len(result.plan.setpoints) - 1  # at the fault, before the end
    assert result.log_path.is_file()


class _NoExchange:
    def read_state(self, timeout_s: float) -> Any:
        return [0.0] * 6, None, 0


def test_a_driver_missing_a_method_is_refused_before_motion(tmp_path) -> None:
    with pytest.raises(RunError) as caught:
        run_experiment(load_run_string(RUN), tmp_path, actuators=_NoExchange(), figures=False)
    assert caught.value.code == "invalid_argument"
    assert "no method exchange()" in str(caught.value)
    assert not (tmp_path / "run.mcap").exists()


class _BrokenCard(_NoExchange):
    def read_state(self, timeout_s: float) -> Any:
        raise OSError("DAQ card not found")

    def exchange(self, sequence: int, mode: str, values: list[float], timeout_s: float) -> Any:
        raise AssertionError("nothing may be commanded")


def test_a_driver_whose_first_state_fails_is_refused_before_motion(tmp_path) -> None:
    with pytest.raises(RunError) as caught:
        run_experiment(load_run_string(RUN), tmp_path, actuators=_BrokenCard(), figures=False)
    assert caught.value.code == "no_initial_state"
    assert not (tmp_path / "run.mcap").exists()


def test_a_driver_that_cannot_be_loaded_or_built_is_refused(tmp_path) -> None:
    missing = DriverSpec("python", {"driver": f"{tmp_path / 'nowhere.py'}:Driver", "options": {}})
    with pytest.raises(RunError) as caught:
        load_driver(missing)
    assert caught.value.code == "driver_unavailable"
    wrong_option = DriverSpec("python", {"driver": f"{EXAMPLE}:UdpActuatorDriver", "options": {"port": 1}})
    with pytest.raises(RunError, match="port") as caught:
        load_driver(wrong_option)
    assert caught.value.code == "driver_unavailable"
