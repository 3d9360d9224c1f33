"""The drives watch the master (``docs/canopen.md``, "When Parapose dies"): a master that stops —
``kill -9``, a hang, a cable pulled — leaves no drive enabled for longer than the heartbeat timeout.

The emulated drives' consumer heartbeat is checked first with canopen's own master tools (SDO writes,
a heartbeat from python-can's periodic sender, canopen's EMCY consumer decoding the drive's EMCY);
then Parapose's driver configures it, and its death is all of its CAN traffic stopping at once: its
``canopen.Network`` disconnected under it, what the kernel does to a killed process's socket. The
drives run in this process on python-can's ``virtual`` bus (a separate process needs SocketCAN).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path

import canopen
import pytest

from canopen_setup import NODE_IDS, SCALING, actuators_section, channel, open_driver
from parapose.drives import EMULATED_EDS, DriveError
from parapose.emulate.canopen import HEARTBEAT_ERROR, EmulatedDrives
from parapose.emulate.robot import RobotEmulator
from parapose.errors import ScenarioError
from parapose.run import load_run_string
from runfiles import thesis_run


@pytest.fixture(scope="module")
def robot() -> Iterator[RobotEmulator]:
    with RobotEmulator(bind="127.0.0.1:0") as emulator:
        yield emulator


def _until(condition: Callable[[], bool], timeout_s: float = 2.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.005)
    return condition()


def test_an_emulated_drive_reacts_to_a_lost_master_heartbeat_as_canopens_own_master_sets_it(robot) -> None:
    bus = channel()
    with EmulatedDrives(robot.address, NODE_IDS, SCALING, channel=bus) as drives:
        network = canopen.Network()
        network.connect(interface="virtual", channel=bus, bitrate=1_000_000)
        try:
            node = canopen.RemoteNode(NODE_IDS[0], str(EMULATED_EDS))
            network.add_node(node)
            node.sdo[0x6007].raw = 1  # abort connection: fault
            node.sdo[0x1016][1].raw = 100 << 16 | 50  # watch node 100, 50 ms
            heartbeat = network.send_periodic(0x700 + 100, b"\x05", 0.01)
            time.sleep(0.3)  # 30 heartbeats in time: nothing happens
            assert drives.drives[0].heartbeat_events == 0 and drives.states[0] == "SWITCH ON DISABLED"
            heartbeat.stop()
            # canopen's EMCY consumer decodes the drive's: heartbeat error, then the fault's own.
            assert _until(lambda: HEARTBEAT_ERROR in [emcy.code for emcy in node.emcy.log]), node.emcy.log
            assert node.emcy.log[0].register & 0x10  # error register: communication error
            assert drives.states[0] in ("FAULT REACTION ACTIVE", "FAULT")
            assert drives.states[1:] == ["SWITCH ON DISABLED"] * 5  # they were not told to watch
            assert drives.drives[0].heartbeat_events == 1
        finally:
            network.disconnect()


def test_a_master_that_dies_leaves_every_drive_quick_stopped(robot) -> None:
    bus = channel()
    with (
        EmulatedDrives(robot.address, NODE_IDS, SCALING, channel=bus) as drives,
        open_driver(bus, heartbeat_period_s=0.02, heartbeat_timeout_s=0.06) as driver,
    ):
        for drive in drives.drives:  # set by the driver: watch node 127 for 60 ms, then quick stop
            assert drive.node.sdo[0x1016][1].raw == 127 << 16 | 60 and drive.node.sdo[0x6007].raw == 3
        reply = driver.read_state(0.5)
        assert reply is not None and drives.states == ["OPERATION ENABLED"] * 6
        time.sleep(0.3)
        assert [drive.heartbeat_events for drive in drives.drives] == [0] * 6
        driver.drives.network.disconnect()  # the master's death: its SYNCs, PDOs and heartbeat stop
        assert _until(lambda: drives.states == ["QUICK STOP ACTIVE"] * 6), drives.states
        assert [drive.heartbeat_events for drive in drives.drives] == [1] * 6


def test_a_clean_close_stops_watching_before_the_heartbeat_ends(robot) -> None:
    bus = channel()
    with EmulatedDrives(robot.address, NODE_IDS, SCALING, channel=bus) as drives:
        driver = open_driver(bus, heartbeat_period_s=0.02, heartbeat_timeout_s=0.06)
        driver.close()
        assert driver.drives.shutdown_error is None
        time.sleep(0.3)  # five timeouts without the master's heartbeat
        assert [drive.node.sdo[0x1016][1].raw for drive in drives.drives] == [0] * 6
        assert [drive.heartbeat_events for drive in drives.drives] == [0] * 6
        assert drives.states == ["SWITCH ON DISABLED"] * 6


def _eds_without_1016(tmp_path: Path) -> Path:
    sections = EMULATED_EDS.read_text(encoding="utf-8").split("\n[")
    kept = [s for s in sections if not s.upper().startswith(("1016]", "1016SUB"))]
    path = tmp_path / "without-1016.eds"
    path.write_text("\n[".join(kept).replace("=0x1016\n", "=0x1000\n"), encoding="utf-8")
    return path


def test_drives_that_cannot_watch_the_master_are_refused_unless_the_run_file_says_so(robot, tmp_path) -> None:
    eds = _eds_without_1016(tmp_path)
    with pytest.raises(DriveError, match=r"no object 0x1016 .*watch_master = false") as refused:
        open_driver(channel(), eds=eds)  # type: ignore[arg-type]
    assert refused.value.code == "eds_object_missing"
    run_head = '[tracker]\nkind = "none"\n[loop]\nrate_hz = 200\nexchange_timeout_ms = 4\n'
    with pytest.raises(ScenarioError) as in_file:
        load_run_string(thesis_run(0.5, sections=run_head + actuators_section("x", eds=str(eds))))
    assert (in_file.value.field, in_file.value.code) == ("actuators.eds", "eds_object_missing")
    section = actuators_section("x", eds=str(eds), watch_master=False, master_node_id=1)
    options = load_run_string(thesis_run(0.5, sections=run_head + section)).actuators.settings["options"]
    assert (options["watch_master"], options["master_node_id"]) == (False, 1)
    bus = channel()
    with (
        EmulatedDrives(robot.address, NODE_IDS, SCALING, channel=bus, eds=eds) as drives,
        open_driver(bus, eds=eds, watch_master=False),  # type: ignore[arg-type]
    ):
        assert drives.states == ["OPERATION ENABLED"] * 6
    with pytest.raises(ScenarioError) as taken:
        load_run_string(thesis_run(0.5, sections=run_head + actuators_section("x", master_node_id=11)))
    assert (taken.value.field, taken.value.code) == ("actuators.master_node_id", "out_of_range")
    assert "no drive has" in str(taken.value)
