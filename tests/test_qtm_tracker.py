"""Parapose's QTM RT driver against the QTM emulator (itself proven against Qualisys's ``qtm-rt`` SDK
in ``test_emulate_qtm.py``): the run file's ``kind = "qtm"`` keys, a clear refusal before motion,
``_core.probe_tracker``'s report, and the thesis experiment with ``parapose-cascade`` through the
emulated Qualisys at 120 Hz in a tracker frame away from the robot's base (``base_body = "Base"``
recovers the true pose): its true steady state."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from parapose import Robot, _core  # noqa: PLC2701 (the probe binding itself is under test)
from parapose.cli.main import main
from parapose.emulate import TrackerEmulator, TrackerEmulatorConfig
from parapose.errors import RunError, ScenarioError
from parapose.protocol import PoseDatagram
from parapose.run import load_run_string, run_experiment
from parapose.run.compare import QTM_LATENCY_S, QTM_RATE_HZ, experiment_run_file
from parapose.run.emulated import run_on_emulators
from parapose.run.probe import parse_tracker_url
from runfiles import thesis_run

HOME = np.array([0.0, 0.0, 0.1185, 0.0, 0.0, 0.0])
FRAME = (0.8, -0.3, 0.1, 0.05, -0.1, 1.2)
"""A tracker frame well away from the robot's base: 0.86 m off, turned 1.2 rad about z."""
STEADY_BOUND_MM = 0.2
"""The bound on the true steady state, as test_vrpn's. The target is 0.05 mm: measured 0.042-0.049 mm
on x and y, 0.064-0.070 on z, beside 0.041, 0.043, 0.060 mm through the UDP tracker at the same rate
in the same sweep, on the shared 2-core machine (load average 9-11); CI's 2-core machine gave 0.09,
0.09, 0.12 mm once (the loop without SCHED_FIFO under the test suite's load); under a load spike both
reach ~1 mm (docs/trackers-qtm.md). The bound checks that QTM and the base body deliver the true
pose, not the machine's load."""


class FedQtm:
    """The tracker emulator serving QTM RT in this process, fed the home pose as the robot would."""

    def __init__(self, **config: object) -> None:
        self.emulator = TrackerEmulator(TrackerEmulatorConfig(output="qtm", rate_hz=100.0, **config))  # type: ignore[arg-type]
        assert self.emulator.qtm is not None
        self.address = "{}:{}".format(*self.emulator.qtm.address)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        feed = __import__("socket").socket(2, 2)  # AF_INET, SOCK_DGRAM
        k = 0
        while not self.stop.is_set():
            datagram = PoseDatagram(k, time.monotonic_ns(), HOME)
            feed.sendto(datagram.encode(), self.emulator.source_address)
            self.emulator.run(0.002)
            k += 1
        feed.close()

    def close(self) -> None:
        self.stop.set()
        self.thread.join()
        self.emulator.close()


@pytest.fixture
def qtm() -> Iterator[FedQtm]:
    served = FedQtm(dropout=0.2, latency_s=0.0, frame_transform=FRAME)
    yield served
    served.close()


def _tracker_section(body: str) -> str:
    return f'[tracker]\nkind = "qtm"\naddress = "127.0.0.1:22223"\nrate_hz = 120\n{body}\n'


def test_the_run_file_reads_the_qtm_keys_and_refuses_what_is_wrong() -> None:
    run = load_run_string(thesis_run(1.0, sections=_tracker_section('body = "Platform"\nbase_body_id = 2')))
    assert run.tracker.settings == {
        "kind": "qtm",
        "address": "127.0.0.1:22223",
        "protocol_version": "1.22",
        "reconnect": True,
        "body": "Platform",
        "base_body_id": 2,
    }
    cases = [
        ("", "tracker.body", "missing_key"),
        ('body = "P"\nbody_id = 1', "tracker.body_id", "conflicting_keys"),
        ('body = "P"\nprotocol_version = "1.7"', "tracker.protocol_version", "out_of_range"),
        ('body = "P"\nframe_rate = 3', "tracker.frame_rate", "unknown_key"),
    ]
    for body, field, code in cases:
        with pytest.raises(ScenarioError) as caught:
            load_run_string(thesis_run(1.0, sections=_tracker_section(body)))
        assert (caught.value.field, caught.value.code) == (field, code), caught.value
    with pytest.raises(ScenarioError) as caught:
        load_run_string(thesis_run(1.0, sections='[tracker]\nkind = "qtm"\naddress = "qtm-pc"\nbody = "P"\n'))
    assert caught.value.code == "bad_address"


class StillRobot:
    """Actuators at the thesis robot's home that count the commands (none may come)."""

    def __init__(self) -> None:
        robot = Robot.preset("thesis")
        self.state = (tuple(map(float, robot.ik(robot.home))), None, 0)
        self.commanded = 0

    def read_state(self, timeout_s: float) -> tuple[tuple[float, ...], None, int]:
        return self.state

    def exchange(self, *_: object) -> tuple[tuple[float, ...], None, int]:
        self.commanded += 1
        return self.state


def test_an_unknown_body_is_refused_before_motion_naming_the_bodies(tmp_path) -> None:
    # The emulator in its own process: the run opens its tracker holding the interpreter's lock.
    command = [
        sys.executable,
        "-m",
        "parapose",
        "emulate",
        "tracker",
        "--protocol",
        "qtm",
        "--duration",
        "30",
    ]
    emulator = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
    try:
        assert emulator.stdout is not None
        address = emulator.stdout.readline().split()[1]
        section = _tracker_section('body = "Plat"').replace("127.0.0.1:22223", address)
        _refused_before_motion(section, tmp_path)
    finally:
        emulator.terminate()
        emulator.wait(10)


def _refused_before_motion(section: str, tmp_path: Path) -> None:
    robot = StillRobot()
    with pytest.raises(RunError) as caught:
        run_experiment(load_run_string(thesis_run(1.0, sections=section)), tmp_path, actuators=robot)
    assert (caught.value.code, robot.commanded) == ("tracker_unavailable", 0)
    assert "no rigid body \"Plat\" (platform); it streams: 'Platform' (1), 'Base' (2)" in str(caught.value)


def test_the_probe_reports_both_bodies_their_rate_and_the_untracked_frames(qtm: FedQtm) -> None:
    report = _core.probe_tracker({"kind": "qtm", "address": qtm.address}, 1.0)
    assert report["protocol"] == "qtm" and report["version"].startswith("RT 1.22, QTM Version is")
    platform, base = report["bodies"]
    assert (platform["name"], base["name"]) == ("Platform", "Base")
    assert 80 < base["rate_hz"] < 120, base
    # 20 % of the frames have the platform untracked (NaN), none the base.
    assert 0.1 < 1 - platform["frames_tracked"] / platform["frames_seen"] < 0.3, platform
    assert base["frames_tracked"] == base["frames_seen"] > 50
    np.testing.assert_allclose(base["last_pose"], FRAME, atol=1e-6)
    assert report["refused"] == 0 and report["diagnoses"] == []


def test_the_thesis_experiment_through_qtm_at_120_hz_reaches_the_true_steady_state(tmp_path) -> None:
    import dataclasses

    run = experiment_run_file("parapose-cascade", duration_s=20.0)
    run = dataclasses.replace(run, tracker_rate_hz=QTM_RATE_HZ, tracker_latency_s=QTM_LATENCY_S)
    result = run_on_emulators(run, tmp_path, tracker="qtm", frame_transform=FRAME, figures=False)
    report = result.report
    assert result.finished, report["stop"]
    tracker = report["tracker"]
    # 120 Hz over the move and the trajectory, each frame published (the emulator has no dropouts).
    assert tracker["refused"] == 0 and tracker["published"] >= 0.95 * tracker["frames"] > 500, tracker
    assert result.metrics is not None
    steady_mm = [result.metrics["metrics"][axis]["steady_state"] for axis in ("x", "y", "z")]
    print(f"QTM RT 120 Hz, parapose-cascade, true steady state x, y, z: {steady_mm} mm")
    assert all(math.isfinite(v) and v <= STEADY_BOUND_MM for v in steady_mm), steady_mm


def test_parapose_tracker_probe_reads_a_qtm_url(qtm: FedQtm, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tracker", "probe", f"qtm://{qtm.address}", "--seconds", "0.5", "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["protocol"] == "qtm" and document["usable"] is True
    assert [b["name"] for b in document["bodies"]] == ["Platform", "Base"]
    assert parse_tracker_url("qtm://qtm-pc") == {"kind": "qtm", "address": "qtm-pc:22223"}
    assert parse_tracker_url("qtm://[::1]:4000")["address"] == "[::1]:4000"
