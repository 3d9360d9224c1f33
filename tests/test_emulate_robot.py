"""The robot emulator through its Python API and CLI action, over a real loopback UDP socket."""

from __future__ import annotations

import argparse
import json
import math
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator

import numpy as np
import pytest

from parapose.cli.emulate_robot_cmd import add_robot_parser
from parapose.emulate.robot import RobotEmulator, RobotEmulatorError, parse_address
from parapose.errors import ScenarioError
from parapose.protocol import ActuatorCommand, ActuatorState


@pytest.fixture
def client() -> Iterator[socket.socket]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(1.0)
    yield sock
    sock.close()


def _exchange(sock: socket.socket, to: tuple[str, int], command: ActuatorCommand) -> ActuatorState:
    sock.sendto(command.encode(), to)
    data, _ = sock.recvfrom(256)
    return ActuatorState.decode(data)


def test_replies_echo_sequences_and_the_joints_follow_setpoints(client: socket.socket) -> None:
    emulator = RobotEmulator(bind="127.0.0.1:0", watchdog_s=math.inf)
    plant = emulator.scenario.plant
    rest = plant.ik(plant.home)
    target_pose = plant.home.copy()
    target_pose[0] += 0.004  # 4 mm along x
    target = plant.ik(target_pose)
    step = float(np.max(np.abs(target - rest)))
    assert step > 1e-3
    with emulator:
        first = _exchange(client, emulator.host_port, ActuatorCommand(5, rest, "setpoint"))
        # At rest at home; the potentiometers read the true angles plus the scenario's zero offsets
        # (thesis-experiment: up to 0.5 deg).
        assert first.sequence == 5
        assert np.max(np.abs(first.joint_angles - rest)) <= math.radians(0.5) + 1e-9
        offsets = first.joint_angles - rest
        states = []
        for k in range(300):
            command = ActuatorCommand(100 + k, target + offsets, "setpoint")
            states.append(_exchange(client, emulator.host_port, command))
            time.sleep(1e-3)  # about one exchange per tick, as the runtime does: 0.3 s of motion
    assert [s.sequence for s in states] == list(range(100, 400))
    assert not any(s.fault or s.stopped or s.at_limit for s in states)
    errors = [float(np.max(np.abs(s.joint_angles - offsets - target))) for s in states]
    assert errors[-1] < 0.5 * step, (errors[0], errors[-1], step)
    assert errors[-1] < errors[len(errors) // 2] < errors[0] + 1e-9
    stats = emulator.stats
    assert stats["commands"] == stats["replies"] == 301
    assert stats["bad_datagrams"] == 0
    assert stats["ticks"] > 0 and stats["period_s"] == pytest.approx(1e-3)


def test_corrupt_datagrams_are_counted_and_not_answered(client: socket.socket) -> None:
    emulator = RobotEmulator(bind="127.0.0.1:0")
    good = ActuatorCommand(9, np.zeros(6), "voltage").encode()
    with emulator:
        for bad in (good[:-1] + bytes([good[-1] ^ 1]), good[:30], b"x" * 68):
            client.sendto(bad, emulator.host_port)
        reply = _exchange(client, emulator.host_port, ActuatorCommand(10, np.zeros(6), "voltage"))
    assert reply.sequence == 10  # the first reply is to the valid command: the others got none
    assert emulator.stats["bad_datagrams"] == 3
    assert emulator.stats["commands"] == 1


def test_run_returns_after_its_duration_with_tick_timing() -> None:
    emulator = RobotEmulator(bind="127.0.0.1:0", rate_hz=500.0)
    stats = emulator.run(0.1)
    # 0.1 s at 500 Hz is 50 deadlines: each ran as a tick or, after a late wake-up, was skipped.
    deadlines = stats["ticks"] + stats["skipped_deadlines"]
    assert 45 <= deadlines <= 52, (stats["ticks"], stats["skipped_deadlines"])
    assert stats["period_s"] == pytest.approx(2e-3)
    assert 0 <= stats["period_error"]["p50_s"] <= stats["period_error"]["max_s"]
    assert stats["sched_fifo"] == stats["memory_lock"] == "not_requested"


def test_a_realtime_request_is_granted_or_refused_with_its_errno_never_fatal() -> None:
    stats = RobotEmulator(bind="127.0.0.1:0", realtime=True).run(0.01)
    for outcome in (stats["sched_fifo"], stats["memory_lock"]):
        assert outcome == "granted" or outcome.startswith("refused (errno "), outcome
    assert stats["ticks"] > 0


@pytest.mark.parametrize(
    ("settings", "code"),
    [
        ({"bind": "localhost"}, "invalid_address"),
        ({"bind": "127.0.0.1:70000"}, "invalid_address"),
        ({"pose_to": "nowhere"}, "invalid_address"),
        ({"rate_hz": 0.0}, "invalid_rate"),
        ({"rate_hz": math.nan}, "invalid_rate"),
        ({"watchdog_s": 0.0}, "invalid_watchdog"),
        ({"seed": -1}, "invalid_seed"),
    ],
)
def test_bad_settings_are_refused_with_a_code(settings: dict[str, object], code: str) -> None:
    arguments: dict[str, object] = {"bind": "127.0.0.1:0", **settings}
    with pytest.raises(RobotEmulatorError) as error:
        RobotEmulator(**arguments)  # type: ignore[arg-type]
    assert error.value.code == code


def test_a_busy_port_and_an_unknown_scenario_are_refused() -> None:
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    try:
        with pytest.raises(RobotEmulatorError, match="cannot bind") as error:
            RobotEmulator(bind=f"127.0.0.1:{taken.getsockname()[1]}")
        assert error.value.code == "bind_failed"
    finally:
        taken.close()
    with pytest.raises(ScenarioError):
        RobotEmulator("no-such-scenario", bind="127.0.0.1:0")
    assert parse_address("[::1]:9100") == ("::1", 9100)


def test_the_cli_action_prints_its_address_then_the_stats(capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    emulate = parser.add_subparsers(dest="command").add_parser("emulate")
    add_robot_parser(emulate.add_subparsers(dest="action"))
    args = parser.parse_args(["emulate", "robot", "--bind", "127.0.0.1:0", "--duration", "0.05"])
    report = args.run(args)
    first_line = capsys.readouterr().out.splitlines()[0]
    host, port = parse_address(first_line.removeprefix("robot udp "))
    assert first_line.startswith("robot udp 127.0.0.1:") and port > 0 and host == "127.0.0.1"
    assert report.failure is None
    assert report.data["scenario"] == "thesis-experiment" and report.data["plant"] == "thesis-as-built"
    assert report.data["ticks"] > 10
    json.dumps(report.data)
    assert "period error" in report.text


_CLI = """
import argparse, sys
from parapose.cli.common import to_json
from parapose.cli.emulate_robot_cmd import add_robot_parser
parser = argparse.ArgumentParser()
add_robot_parser(parser.add_subparsers().add_parser("emulate").add_subparsers())
args = parser.parse_args(sys.argv[1:])
print(to_json(args.run(args).data))
"""


def test_as_a_process_it_prints_its_address_first_and_stops_on_sigint(client: socket.socket) -> None:
    process = subprocess.Popen(
        [sys.executable, "-c", _CLI, "emulate", "robot", "--bind", "127.0.0.1:0", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stderr is not None
        first = process.stderr.readline().strip()  # with --json the address line goes to stderr
        assert first.startswith("robot udp 127.0.0.1:"), first
        to = parse_address(first.removeprefix("robot udp "))
        for k in range(1, 21):  # sequence 0 would be a state query
            assert _exchange(client, to, ActuatorCommand(k, np.zeros(6), "voltage")).sequence == k
        process.send_signal(signal.SIGINT)
        out, _ = process.communicate(timeout=10)
    finally:
        process.kill()
    assert process.returncode == 0
    data = json.loads(out)
    assert data["commands"] == data["replies"] == 20
    assert data["address"] == f"127.0.0.1:{to[1]}"
