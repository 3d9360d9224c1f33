"""Runs through the CiA 402 driver (``[actuators] kind = "canopen"``, ``docs/canopen.md``): the thesis
experiment by ``parapose run`` against six emulated drives in front of the robot emulator, with the
tracker emulator, reaching the steady state the UDP path reaches; a heartbeat lost and a drive fault
mid-run (a controlled stop, the drives quick-stopped); a drive that never enables (refused before
motion).

The emulated drives run in this process on python-can's ``virtual`` bus (they must: a virtual bus is
in-process), the robot and tracker emulators as processes. The machine may be loaded, and the
emulated drives share the run's interpreter (its GIL), so the loop runs at 100 Hz (at 250 Hz and a load
of 12-16, stalls of up to 55 ms took the steady state to 2.6 times the UDP path's); the tests assert
stop codes and accuracy, never timing (``benches/bench_canopen.py`` measures that, 250 Hz sustained).
"""

from __future__ import annotations

import gc
import json
from collections.abc import Iterator

import pytest

from canopen_setup import NODE_IDS, SCALING, actuators_section, channel
from parapose.cli.main import main
from parapose.emulate.canopen import DriveFaults, EmulatedDrives
from parapose.emulate.robot import RobotEmulator
from parapose.emulate.session import EmulatorSession, SessionSettings
from parapose.run import RunError, load_run_string, run_experiment
from runfiles import thesis_run

RATE_HZ = 100
LOOP = f"""[loop]
realtime = false
rate_hz = {RATE_HZ}
exchange_timeout_ms = 8
[safety]
max_missed_replies = 50
"""

ATTEMPTS = 2
"""The steady-state run is tried again once when the first misses the bound: at a load of 9 one run in
three had 27 missed replies (stalls beyond the 8 ms timeout) and 1.6-2.7 mm."""
TOLERANT = {"heartbeat_period_ms": 50, "heartbeat_timeout_ms": 300, "sdo_timeout_ms": 1000}
"""The emulated drives' heartbeats and SDO answers come from python-can threads of this process: on a
loaded machine a heartbeat was seen 63 ms late and an SDO answer took over 0.1 s, so the tests give the
consumer 6 periods (the default is 3) and an SDO 1 s (the default is 0.3 s)."""


@pytest.fixture(scope="module")
def session() -> Iterator[EmulatorSession]:
    with EmulatorSession(SessionSettings(tracker="udp", realtime=False)) as emulators:
        yield emulators


def _steady_state_mm(metrics_path) -> dict[str, float]:  # type: ignore[no-untyped-def]
    metrics = json.loads(metrics_path.read_text(encoding="utf-8"))["metrics_measured"]
    return {axis: metrics[axis]["steady_state"] for axis in ("x", "y", "z")}


def test_parapose_run_of_the_thesis_experiment_over_canopen_reaches_the_udp_paths_steady_state(
    session, tmp_path
) -> None:
    tracker = f'[tracker]\nkind = "udp"\nbind = "{session.tracker_driver()["bind"]}"\n'
    udp = load_run_string(
        thesis_run(3.0, sections=tracker + LOOP + f'[actuators]\nrobot = "{session.robot_address}"\n')
    )
    reference = run_experiment(udp, tmp_path / "udp", figures=False)
    assert reference.finished, reference.report["stop"]

    udp_mm = _steady_state_mm(tmp_path / "udp" / "metrics.json")
    attempts = []
    for attempt in range(ATTEMPTS):
        bus, out = channel(), tmp_path / f"canopen-{attempt}"
        path = tmp_path / f"canopen-{attempt}.toml"
        sections = tracker + LOOP + actuators_section(bus, **TOLERANT)
        path.write_text(thesis_run(3.0, name="canopen", sections=sections), encoding="utf-8")
        with EmulatedDrives(session.robot_address, NODE_IDS, SCALING, channel=bus) as drives:
            assert main(["run", str(path), "--out", str(out), "--no-figures"]) == 0
            gc.collect()  # the run dropped the driver: its finalizer has stopped the drives
            assert drives.states == ["SWITCH ON DISABLED"] * 6
            assert drives.nmt_states == ["PRE-OPERATIONAL"] * 6 and drives.commands > RATE_HZ * 3
        report = json.loads((out / "report.json").read_text(encoding="utf-8"))["report"]
        assert report["stop"]["name"] == "finished" and report["actuators"]["kind"] == "python"
        canopen_mm = _steady_state_mm(out / "metrics.json")
        attempts.append((canopen_mm, report["missed_replies"], report["timing"]["overruns"]))
        # measured: 0.64 / 0.88 / 0.32 mm against 0.91 / 0.82 / 0.56
        if all(value <= 1.5 * udp_mm[axis] + 0.1 for axis, value in canopen_mm.items()):
            return
    pytest.fail(f"steady state (mm), missed replies, overruns per attempt: {attempts}; UDP path: {udp_mm}")


@pytest.fixture(scope="module")
def robot() -> Iterator[RobotEmulator]:
    with RobotEmulator(bind="127.0.0.1:0") as emulator:
        yield emulator


def _fault_run(robot: RobotEmulator, tmp_path, faults: DriveFaults):  # type: ignore[no-untyped-def]
    bus = channel()
    loop = LOOP.replace("max_missed_replies = 50", "max_missed_replies = 1000")  # not what is tested here
    text = thesis_run(2.0, sections='[tracker]\nkind = "none"\n' + loop + actuators_section(bus, **TOLERANT))
    with EmulatedDrives(robot.address, NODE_IDS, SCALING, channel=bus, faults=faults) as drives:
        result = run_experiment(load_run_string(text), tmp_path, figures=False)
        gc.collect()
        histories = [drive.states for drive in drives.drives]
        return result, drives.states, histories


def test_a_heartbeat_lost_mid_run_stops_the_run_and_quick_stops_the_drives(robot, tmp_path) -> None:
    faults = DriveFaults(heartbeat_stops_after_syncs={3: 150})
    result, states, histories = _fault_run(robot, tmp_path, faults)
    report = result.report
    assert report["stop"]["name"] == "actuator_fault", report["stop"]
    assert "drive 4 (node 14): heartbeat lost" in report["actuators"]["driver_error"]
    assert "all drives quick-stopped" in report["actuators"]["driver_error"]
    assert all(history[-2:] == ["QUICK STOP ACTIVE", "SWITCH ON DISABLED"] for history in histories), (
        histories
    )
    assert states == ["SWITCH ON DISABLED"] * 6


def test_a_drive_fault_mid_run_stops_the_run_with_the_fault_flag(robot, tmp_path) -> None:
    result, states, histories = _fault_run(robot, tmp_path, DriveFaults(fault_after_syncs={1: 150}))
    report = result.report
    assert report["stop"]["name"] == "actuator_fault", report["stop"]
    assert int(report["stop"]["value"]) & 0x01 and report["actuators"]["driver_error"] is None
    assert histories[1][-2:] == ["FAULT REACTION ACTIVE", "FAULT"]
    others = [history for joint, history in enumerate(histories) if joint != 1]
    assert all(history[-2:] == ["QUICK STOP ACTIVE", "SWITCH ON DISABLED"] for history in others), histories
    assert states[1] == "FAULT"


def test_a_drive_that_never_enables_refuses_the_run_before_motion(robot, tmp_path) -> None:
    bus = channel()
    text = thesis_run(
        1.0, sections='[tracker]\nkind = "none"\n' + LOOP + actuators_section(bus, enable_timeout_ms=500)
    )
    with EmulatedDrives(
        robot.address, NODE_IDS, SCALING, channel=bus, faults=DriveFaults(never_enables=frozenset({0}))
    ) as drives:
        with pytest.raises(RunError, match=r"drive 1 \(node 11\) is in SWITCHED ON") as refused:
            run_experiment(load_run_string(text), tmp_path, figures=False)
        assert refused.value.code == "driver_unavailable"
        assert drives.states == ["SWITCH ON DISABLED"] * 6
    assert not (tmp_path / "run.mcap").exists()
