"""CiA 402 over CANopen (``docs/canopen.md``): the emulated drives proven against canopen's own
``BaseNode402`` master first, then Parapose's driver against them — enabling, the exchange and its
angles in rad, the quick stop on close — and every refusal: a drive in fault, one that never
enables, a heartbeat lost, voltage mode, a missing EDS object, the run file's keys.

The drives run in this process on python-can's ``virtual`` bus (a fresh channel per test), in front
of an in-process robot emulator; the tests assert states and values, never timing.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import canopen
import numpy as np
import pytest
from canopen.profiles.p402 import BaseNode402
from canopen.sdo import SdoAbortedError

from canopen_setup import COUNT_RAD, NODE_IDS, SCALING, actuators_section, channel, open_driver, robot_angles
from parapose.cli.main import main
from parapose.drives import EMULATED_EDS, DriveError, JointScaling
from parapose.drives.eds import load_object_dictionary
from parapose.emulate.canopen import DriveFaults, EmulatedDrives, next_state
from parapose.emulate.robot import RobotEmulator
from parapose.errors import InvalidInputError, ScenarioError
from parapose.run import load_run_string
from runfiles import thesis_run


@pytest.fixture(scope="module")
def robot() -> Iterator[RobotEmulator]:
    with RobotEmulator(bind="127.0.0.1:0") as emulator:
        yield emulator


def _drives(robot: RobotEmulator, bus: str, faults: DriveFaults | None = None) -> EmulatedDrives:
    return EmulatedDrives(robot.address, NODE_IDS, SCALING, channel=bus, faults=faults)


# -- the scaling and the drive's state machine, by hand -----------------------------------------


def test_the_scaling_converts_counts_to_joint_radians_per_joint() -> None:
    scaling = JointScaling((4096,) * 6, (1, -1, 1, 1, 1, 1), (100, 100, 0, 0, 0, 0), (10.0,) * 6)
    # A quarter joint turn is 2.5 motor turns of 4096 counts.
    assert scaling.angle_rad(0, 100 + 10240) == pytest.approx(np.pi / 2)
    assert scaling.angle_rad(1, 100 - 10240) == pytest.approx(np.pi / 2)
    assert scaling.counts(1, np.pi / 2) == 100 - 10240
    with pytest.raises(InvalidInputError, match="INTEGER32"):
        scaling.counts(0, 1e9)
    with pytest.raises(InvalidInputError, match="direction"):
        JointScaling((4096,) * 6, (1, 0, 1, 1, 1, 1))


def test_the_emulated_state_machine_follows_cia_402() -> None:
    def step(state: str, word: int, previous: int = 0) -> str:
        return next_state(state, word, previous, can_enable=True, resettable=True)

    assert step("SWITCH ON DISABLED", 0x06) == "READY TO SWITCH ON"
    assert step("READY TO SWITCH ON", 0x07) == "SWITCHED ON"
    assert step("SWITCHED ON", 0x0F) == "OPERATION ENABLED"
    assert step("OPERATION ENABLED", 0x02) == "QUICK STOP ACTIVE"
    assert step("QUICK STOP ACTIVE", 0x00) == "SWITCH ON DISABLED"
    assert step("OPERATION ENABLED", 0x07) == "SWITCHED ON"
    assert step("FAULT", 0x80, previous=0x00) == "SWITCH ON DISABLED"
    assert step("FAULT", 0x80, previous=0x80) == "FAULT"  # the reset is the rising edge
    assert next_state("SWITCHED ON", 0x0F, 0, can_enable=False, resettable=True) == "SWITCHED ON"


# -- the emulated drives, driven by canopen's own master ----------------------------------------


def test_canopens_own_cia_402_master_configures_enables_and_moves_the_emulated_drives(robot) -> None:
    bus = channel()
    with _drives(robot, bus) as drives:
        network = canopen.Network()
        network.connect(interface="virtual", channel=bus, bitrate=1_000_000)
        try:
            nodes = [BaseNode402(node_id, str(EMULATED_EDS)) for node_id in NODE_IDS]
            for node in nodes:
                network.add_node(node)
                node.nmt.state = "PRE-OPERATIONAL"
                assert node.sdo[0x1000].raw & 0xFFFF == 402
                node.sdo[0x1017].raw = 20
                node.rpdo.read()
                node.tpdo.read()
                for pdo, objects in (
                    (node.rpdo[1], (0x6040, 0x607A)),
                    (node.tpdo[1], (0x6041, 0x6064, 0x6061)),
                ):
                    pdo.clear()
                    for index in objects:
                        pdo.add_variable(index)
                    pdo.trans_type, pdo.enabled = 1, True
                    pdo.save()
                node.setup_402_state_machine(read_pdos=False)
                with pytest.raises(SdoAbortedError):  # profiled position: the emulated drive is CSP only
                    node.sdo[0x6060].raw = 1
            network.sync.start(0.01)
            for node in nodes:
                node.nmt.state = "OPERATIONAL"
                node.nmt.wait_for_heartbeat(1.0)
            for node in nodes:
                node.op_mode = "CYCLIC SYNCHRONOUS POSITION"
                assert node.op_mode == "CYCLIC SYNCHRONOUS POSITION"
                node.rpdo[1][0x607A].raw = node.tpdo_values[0x6064]
                node.rpdo[1].start(0.01)
                node.state = "OPERATION ENABLED"
                assert node.state == "OPERATION ENABLED"
            assert drives.states == ["OPERATION ENABLED"] * 6
            assert all(node.nmt.state == "OPERATIONAL" for node in nodes)
            # The TPDO's counts are the robot's angles through the scaling, each joint its own.
            angles = robot_angles(robot.address)
            for joint, node in enumerate(nodes):
                node.check_statusword()
                expected = SCALING.zero_offset_counts[joint] + angles[joint] * SCALING.counts_per_rad[joint]
                assert node.tpdo_values[0x6064] == pytest.approx(expected, abs=3), joint
            # A target 0.02 rad away on joint 4: the plant behind the drive follows.
            start = node_counts = nodes[3].tpdo_values[0x6064]
            nodes[3].rpdo[1][0x607A].raw = start + round(0.02 * SCALING.counts_per_rad[3])
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline:
                nodes[3].check_statusword()
                node_counts = nodes[3].tpdo_values[0x6064]
                if abs(node_counts - start) >= 0.015 * abs(SCALING.counts_per_rad[3]):
                    break
            assert abs(node_counts - start) >= 0.015 * abs(SCALING.counts_per_rad[3])
            for node in nodes:
                node.state = "SWITCH ON DISABLED"
            assert drives.states == ["SWITCH ON DISABLED"] * 6
            assert drives.commands > 0 and drives.replies > 0
        finally:
            network.sync.stop()
            for node in nodes:
                node.rpdo[1].stop()
            network.disconnect()


# -- Parapose's driver against them -------------------------------------------------------------


def test_the_driver_enables_the_drives_and_reads_the_joint_angles_in_radians(robot) -> None:
    bus = channel()
    with _drives(robot, bus) as drives, open_driver(bus) as driver:
        assert drives.states == ["OPERATION ENABLED"] * 6
        assert drives.nmt_states == ["OPERATIONAL"] * 6
        reply = driver.read_state(0.5)
        assert reply is not None
        angles, voltages, flags = reply
        assert voltages is None and flags == 0
        np.testing.assert_allclose(angles, robot_angles(robot.address), atol=3 * COUNT_RAD)
        # Every drive was configured by SDO: CSP, the cycle period (0x60C2: 5 ms), the heartbeat.
        for drive in drives.drives:
            assert drive.node.sdo[0x6060].raw == 8
            assert (drive.node.sdo[0x60C2][1].raw, drive.node.sdo[0x60C2][2].raw) == (5, -3)
            assert drive.node.sdo[0x1006].raw == 5000 and drive.node.sdo[0x1017].raw == 50


def test_the_exchange_moves_the_joints_to_the_setpoints(robot) -> None:
    bus = channel()
    with _drives(robot, bus), open_driver(bus) as driver:
        reply = driver.read_state(0.5)
        assert reply is not None
        start = np.asarray(reply[0])
        step = np.array([0.05, -0.05, 0.04, -0.04, 0.045, -0.045])
        settled = []
        for setpoints in (start, start + step):  # 0.75 s each
            angles = start
            for sequence in range(1, 150):
                reply = driver.exchange(sequence, "setpoint", list(setpoints), 0.05)
                angles = angles if reply is None else np.asarray(reply[0])
                time.sleep(0.005)
            settled.append(angles)
        # The joints moved by the step, less the few mrad that the plant's position servo leaves against
        # its friction (the same through the UDP path: the emulator's plant, not the CAN path).
        assert np.all(np.abs(settled[1] - settled[0] - step) < 0.2 * np.abs(step)), settled[1] - settled[0]
        np.testing.assert_allclose(robot_angles(robot.address), settled[1], atol=1e-3)
        assert driver.stats["exchanges"] == driver.stats["replies"] + driver.stats["timeouts"]


def test_close_quick_stops_then_disables_and_leaves_the_drives_pre_operational(robot) -> None:
    bus = channel()
    with _drives(robot, bus) as drives:
        driver = open_driver(bus)
        driver.close()
        driver.close()  # idempotent
        for drive in drives.drives:
            assert drive.states[-2:] == ["QUICK STOP ACTIVE", "SWITCH ON DISABLED"], drive.states
        assert drives.nmt_states == ["PRE-OPERATIONAL"] * 6
        assert driver.drives.final_states == ["SWITCH ON DISABLED"] * 6
        with pytest.raises(DriveError) as closed:
            driver.exchange(1, "setpoint", [0.0] * 6, 0.01)
        assert closed.value.code == "driver_closed"


def test_a_dropped_driver_shuts_the_drives_down(robot) -> None:
    bus = channel()
    with _drives(robot, bus) as drives:
        driver = open_driver(bus)
        del driver  # no reference left: the finalizer quick-stops and disables
        assert drives.states == ["SWITCH ON DISABLED"] * 6
        assert all("QUICK STOP ACTIVE" in drive.states for drive in drives.drives)


def test_voltage_mode_is_refused_csp_only(robot) -> None:
    bus = channel()
    with _drives(robot, bus), open_driver(bus) as driver:
        with pytest.raises(DriveError, match="cyclic synchronous position only") as refused:
            driver.exchange(1, "voltage", [0.0] * 6, 0.05)
        assert refused.value.code == "mode_refused"


# -- faults ---------------------------------------------------------------------------------------


def test_a_drive_in_fault_at_power_on_is_reset_and_enabled(robot) -> None:
    bus = channel()
    with _drives(robot, bus, DriveFaults(faulted_at_start=frozenset({2}))) as drives, open_driver(bus):
        assert drives.states == ["OPERATION ENABLED"] * 6
        assert drives.drives[2].states[:2] == ["FAULT", "SWITCH ON DISABLED"]


@pytest.mark.parametrize(
    ("faults", "code", "words"),
    [
        (
            DriveFaults(fault_stays=frozenset({2})),
            "drive_fault",
            ["drive 3 (node 13) is in FAULT", "0x603F = 0x8611"],
        ),
        (
            DriveFaults(never_enables=frozenset({4})),
            "enable_timeout",
            ["drive 5 (node 15) is in SWITCHED ON (statusword 0x0233)"],
        ),
    ],
)
def test_drives_that_cannot_be_enabled_are_refused_naming_the_drive_and_its_state(
    robot, faults, code, words
) -> None:
    bus = channel()
    with _drives(robot, bus, faults) as drives:
        with pytest.raises(DriveError) as refused:
            open_driver(bus, enable_timeout_s=0.5)
        assert refused.value.code == code
        assert all(word in str(refused.value) for word in words), str(refused.value)
        # The others were enabled: they are disabled again, and every drive is back in pre-operational.
        assert all(state in ("SWITCH ON DISABLED", "FAULT") for state in drives.states), drives.states
        assert drives.nmt_states == ["PRE-OPERATIONAL"] * 6


def test_a_drive_that_faults_sets_the_fault_flag(robot) -> None:
    bus = channel()
    with _drives(robot, bus) as drives, open_driver(bus) as driver:
        reply = driver.read_state(0.5)
        assert reply is not None and reply[2] == 0
        drives.drives[1].fault()
        flags = 0
        for sequence in range(1, 50):
            reply = driver.exchange(sequence, "setpoint", list(reply[0]), 0.05) or reply
            flags = reply[2]
            if flags & 0x01:
                break
        assert flags & 0x01 and flags & 0x04  # fault, and a drive not in OPERATION ENABLED
        assert drives.drives[1].state == "FAULT"


def test_a_lost_heartbeat_raises_and_quick_stops_every_drive(robot) -> None:
    bus = channel()
    with (
        _drives(robot, bus) as drives,
        open_driver(bus, heartbeat_period_s=0.02, heartbeat_timeout_s=0.06) as driver,
    ):
        reply = driver.read_state(0.5)
        assert reply is not None
        drives.drives[5].node.nmt.stop_heartbeat()
        with pytest.raises(DriveError) as lost:
            for sequence in range(1, 200):
                driver.exchange(sequence, "setpoint", list(reply[0]), 0.05)
                time.sleep(0.005)
        assert lost.value.code == "heartbeat_lost"
        assert "drive 6 (node 16): heartbeat lost" in str(lost.value)
        assert drives.states == ["QUICK STOP ACTIVE"] * 6
        with pytest.raises(DriveError, match="heartbeat lost"):  # and it stays stopped
            driver.exchange(500, "setpoint", list(reply[0]), 0.05)


def test_drives_that_do_not_answer_are_refused_naming_the_first(robot) -> None:
    with pytest.raises(DriveError, match=r"drive 1 \(node 11\) does not answer SDO") as refused:
        open_driver(channel(), sdo_timeout_s=0.05)
    assert refused.value.code == "no_answer"


def test_a_missing_drive_is_refused_naming_it_and_the_others_are_left_pre_operational(robot) -> None:
    bus = channel()
    with EmulatedDrives(robot.address, NODE_IDS[:5], SCALING, channel=bus) as drives:
        with pytest.raises(DriveError, match=r"drive 6 \(node 16\) does not answer SDO") as refused:
            open_driver(bus)
        assert refused.value.code == "no_answer"
        assert drives.nmt_states == ["PRE-OPERATIONAL"] * 5
        assert drives.states == ["SWITCH ON DISABLED"] * 5


# -- the EDS and the run file ---------------------------------------------------------------------


def _eds_without(tmp_path: Path, index: str) -> Path:
    """The emulated EDS with object ``index`` (e.g. ``"6064"``) and its sub-objects removed."""
    sections = EMULATED_EDS.read_text(encoding="utf-8").split("\n[")
    kept = [s for s in sections if not s.upper().startswith((f"{index}]", f"{index}SUB"))]
    path = tmp_path / f"without-{index}.eds"
    path.write_text("\n[".join(kept).replace(f"=0x{index}\n", "=0x1000\n"), encoding="utf-8")
    return path


def test_an_eds_without_a_needed_object_is_refused_naming_it(tmp_path) -> None:
    with pytest.raises(DriveError, match=r"no object 0x6064 \(position actual value\)") as refused:
        load_object_dictionary(_eds_without(tmp_path, "6064"), 1)
    assert refused.value.code == "eds_object_missing"


RUN_HEAD = '[tracker]\nkind = "none"\n[loop]\nrate_hz = 200\nexchange_timeout_ms = 4\n'


def _run_text(**extra: object) -> str:
    return thesis_run(0.5, sections=RUN_HEAD + actuators_section("unused", **extra))


def test_a_canopen_run_file_is_read_into_the_drivers_options_in_si() -> None:
    run = load_run_string(_run_text(heartbeat_period_ms=20))
    assert run.actuators.kind == "python"
    assert run.actuators.settings["driver"] == "parapose.drives.cia402:Cia402Driver"
    options = run.actuators.settings["options"]
    assert options["cycle_s"] == pytest.approx(0.005) and options["node_ids"] == NODE_IDS
    assert options["heartbeat_period_s"] == pytest.approx(0.02)
    assert options["heartbeat_timeout_s"] == pytest.approx(0.06)
    assert options["ratio"] == SCALING.ratio and options["bitrate"] == 1_000_000


@pytest.mark.parametrize(
    ("extra", "field", "code", "words"),
    [
        ({"node_ids": [11, 12, 13, 14, 15]}, "actuators.node_ids", "wrong_length", "exactly 6"),
        ({"node_ids": [11, 12, 13, 14, 15, 15]}, "actuators.node_ids", "out_of_range", "must differ"),
        ({"node_ids": [11, 12, 13, 14, 15, 128]}, "actuators.node_ids", "out_of_range", "1-127"),
        ({"bitrate": 1_000_001}, "actuators.bitrate", "out_of_range", "CANopen bit rate"),
        ({"direction": [1, 1, 0, 1, 1, 1]}, "actuators.direction", "out_of_range", "1 or -1"),
        ({"ratio": [1, 1, 1, 1, 1, 0]}, "actuators.ratio", "out_of_range", "> 0"),
        ({"eds": "nowhere.eds"}, "actuators.eds", "eds_unreadable", "no such file"),
        ({"heartbeat_timeout_ms": 40}, "actuators.heartbeat_timeout_ms", "out_of_range", "not longer"),
        ({"sync_period_ms": 1}, "actuators.sync_period_ms", "unknown_key", "unknown key"),
    ],
)
def test_bad_canopen_keys_are_refused_naming_the_field(extra, field, code, words) -> None:
    with pytest.raises(ScenarioError) as refused:
        load_run_string(_run_text(**extra))
    assert (refused.value.field, refused.value.code) == (field, code), str(refused.value)
    assert words in str(refused.value)


def test_a_run_file_whose_eds_lacks_an_object_is_refused_before_anything_opens(tmp_path) -> None:
    text = _run_text(eds=str(_eds_without(tmp_path, "607A")))
    with pytest.raises(ScenarioError, match=r"0x607A \(target position\)") as refused:
        load_run_string(text)
    assert (refused.value.field, refused.value.code) == ("actuators.eds", "eds_object_missing")


def test_parapose_run_check_accepts_a_canopen_run_file_without_opening_the_bus(tmp_path, capsys) -> None:
    path = tmp_path / "run.toml"
    path.write_text(_run_text(), encoding="utf-8")
    assert main(["run", str(path), "--check", "--json"]) == 0, capsys.readouterr().err
    assert json.loads(capsys.readouterr().out)["feasible"]
