"""``parapose run`` under faults, end to end through real I/O (a serial pseudo-terminal, loopback UDP,
the emulator processes): each fault ends as documented — a stop code, the counts that show it — and
whatever happened, the actuators never got a NaN or an out-of-limit joint setpoint and the log reads
to its end with ``/stop`` last.

The machine is shared and slow: nothing here asserts timing, only codes and counts. Faults are
triggered from the run's status callback (about every 0.2 s) once the runtime's time has passed ~1 s.
"""

from __future__ import annotations

import json
import os
import random
import re
import select
import signal
import subprocess
import sys
import threading
import time
import tty
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from parapose.cli.main import main
from parapose.emulate.robot import RobotEmulator
from parapose.emulate.session import EmulatorSession, SessionSettings
from parapose.files.posecsv import write_pose_csv
from parapose.protocol import CtrackDecoder, CtrackEncoder
from parapose.robot.robot import Robot
from parapose.run import RunResult, load_run_file, run_experiment
from parapose.run.log import RunLog, read_run_log

HOME_POSE = np.array([0.0, 0.0, 0.1185, 0.0, 0.0, 0.0])
"""The home pose of the thesis robot (m, rad): where the emulated robot rests before a command."""
FRAME_PERIOD_S = 1.0 / 29.0
"""The C-Track's frame period."""
_TOLERANT = "max_missed_replies = 20"
"""Where missed replies are not the fault under test: a scheduling hiccup of the shared machine must
not stop the run."""


def faulty_run_file(
    tmp_path: Path,
    *,
    device: str,
    robot: str,
    trajectory: str,
    safety: str = _TOLERANT,
) -> Path:
    """A run file of the parapose-cascade controller (it closes on the tracker) on the thesis model.

    The loop runs at 100 Hz with an 8 ms exchange timeout (not the real robot's 1 kHz and 0.8 ms): on a
    loaded 2-core machine without SCHED_FIFO the emulator's thread missed 0.8 ms, and even 3 ms, twice
    in a row (a stop at tick 1), which is not the fault these tests are about.
    """
    text = f"""
[experiment]
name = "fault"
[robot]
model = "thesis"
[controller]
use = "parapose-cascade"
[trajectory]
{trajectory}
[tracker]
kind = "serial"
device = "{device}"
[actuators]
robot = "{robot}"
[loop]
realtime = false
rate_hz = 100
exchange_timeout_ms = 8.0
[safety]
{safety}
"""
    path = tmp_path / "run.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _hold_csv(tmp_path: Path, duration_s: float, pose: np.ndarray = HOME_POSE) -> str:
    """A trajectory that holds ``pose`` for ``duration_s``: the ``[trajectory]`` key naming its CSV."""
    write_pose_csv(tmp_path / "hold.csv", np.tile(pose, (2, 1)), [0.0, duration_s], "rad", "m")
    return 'csv = "hold.csv"'


class AtTime:
    """A status callback that runs ``action`` once, in a thread, when the run's time passes ``time_s``."""

    def __init__(self, time_s: float, action: Callable[[], None]) -> None:
        self.time_s = time_s
        self.thread = threading.Thread(target=action, name="fault", daemon=True)
        self.fired_at_s: float | None = None

    def __call__(self, status: dict[str, Any], _tracker_rate_hz: float) -> None:
        if self.fired_at_s is None and float(status["time_s"]) >= self.time_s:
            self.fired_at_s = float(status["time_s"])
            self.thread.start()

    def join(self, result: RunResult) -> None:
        """Wait for the action; the run must have lasted until it."""
        assert self.fired_at_s is not None, f"the run ended before the fault: {result.report['stop']}"
        self.thread.join(10.0)


def _topics_in_file_order(path: Path) -> list[str]:
    """The topic of every message, in the order the runtime wrote them."""
    topics: dict[int, str] = {}
    order = []
    with path.open("rb") as stream:
        for record in StreamReader(stream, validate_crcs=True).records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                order.append(topics[record.channel_id])
    return order


def _event_ticks(log: RunLog, name: str) -> list[int]:
    """The ticks of the ``/events`` named ``name`` (the tick is in the message: "NAME at tick N ...")."""
    ticks = []
    for event in log.events:
        if event["name"] == name:
            found = re.search(r"at tick (\d+)", event["message"])
            assert found, event
            ticks.append(int(found.group(1)))
    return ticks


def check_log(path: Path, model: Robot, stop_name: str) -> RunLog:
    """The log reads to its end, its last message is the stop ``stop_name``, and every joint setpoint
    sent (running and stopping phases) is finite and within the model's joint limits."""
    log = read_run_log(path)  # strict: a cut or stop-less log raises
    assert log.complete and log.stop is not None and log.stop["name"] == stop_name, log.stop
    assert _topics_in_file_order(path)[-1] == "/stop"
    setpoints = log.joint_setpoints_rad
    assert len(log) > 0 and np.isfinite(setpoints).all()
    limits = np.asarray(model.joint_limits)  # (6, 2): min, max per joint, rad
    assert (setpoints >= limits[:, 0]).all() and (setpoints <= limits[:, 1]).all()
    assert set(log.phase) <= {"running", "stopping"}
    running = log.running()
    assert np.isfinite(running.pose_setpoint).all() and np.isfinite(running.pose_estimate).all()
    return log


def run_with_status(
    path: Path, out: Path, on_status: Callable[[dict[str, Any], float], None] | None
) -> RunResult:
    return run_experiment(load_run_file(path), out, on_status=on_status, figures=False)


# --- 1, 4: the emulator processes die mid-run ---------------------------------------------------------


@pytest.fixture
def session() -> Iterator[EmulatorSession]:
    with EmulatorSession(SessionSettings(realtime=False)) as started:
        yield started


_THESIS_2S = 'thesis = "thesis-experiment"\nduration_s = 2.0'


def test_a_killed_tracker_degrades_to_angle_only_then_stops_stale(tmp_path, session) -> None:
    path = faulty_run_file(
        tmp_path, device=session.tracker_device or "", robot=session.robot_address, trajectory=_THESIS_2S
    )
    run = load_run_file(path)
    # The stop must come before the trajectory's end (move ~0.8 s + 2 s): killed at ~1 s, stale at +1 s.
    assert run.limits["tracker_stop_after_s"] == 1.0
    fault = AtTime(1.0, session.kill_tracker)
    result = run_with_status(path, tmp_path / "out", fault)
    fault.join(result)
    report = result.report
    assert (report["stop"]["name"], report["stop"]["code"]) == ("tracker_stale", 14), report["stop"]
    assert report["angle_only_ticks"] > 0 and report["tracker_samples_used"] > 0
    log = check_log(result.log_path, run.model, "tracker_stale")
    degraded = _event_ticks(log, "degraded_to_angle_only")
    assert degraded and max(degraded) < log.stop["tick"]
    # After the degradation the loop ran angle-only up to the stop, then held (a controlled stop).
    after = log.running().select(log.running().tick >= max(degraded))
    assert len(after) > 0 and (after.feedback == "angle_only").all()
    assert (log.phase == "stopping").sum() > 0 and log.stop["value"] > run.limits["tracker_stop_after_s"]


def test_a_robot_that_stops_answering_stops_the_run_on_the_second_missed_reply(tmp_path, session) -> None:
    path = faulty_run_file(
        tmp_path,
        device=session.tracker_device or "",
        robot=session.robot_address,
        trajectory=_THESIS_2S,
        safety="",  # the default: stop on the second missed reply in a row
    )
    run = load_run_file(path)
    assert run.limits["max_missed_replies"] == 2
    fault = AtTime(1.0, session.stop_robot)
    result = run_with_status(path, tmp_path / "out", fault)
    fault.join(result)
    stop = result.report["stop"]
    assert (stop["name"], stop["code"], stop["value"]) == ("actuator_missed_reply", 15, 2.0), stop
    log = check_log(result.log_path, run.model, "actuator_missed_reply")
    # A tick whose reply was missed has a missed_reply event (the stopping tick's miss ends the run
    # before its event and its record); the last tick with a reply is the last running tick without
    # one. From there to the stop, max_missed_replies exchanges, all missed. (Counted in exchanges, not
    # tick numbers: a tick is its deadline's index, and a loaded machine skips deadlines.)
    missed = set(_event_ticks(log, "missed_reply"))
    running_ticks = [int(t) for t in log.running().tick]
    replied = [t for t in running_ticks if t not in missed]
    assert replied and replied[-1] < log.stop["tick"]
    after = [t for t in running_ticks if t > replied[-1]]
    assert set(after) <= missed and len(after) + 1 == run.limits["max_missed_replies"], (after, log.stop)


# --- 2, 3: bad bytes on the serial line ---------------------------------------------------------------


class _SerialFeed:
    """A pseudo-terminal (raw mode, as the tracker emulator makes it) whose master side a thread writes
    ``frames`` valid frames of ``pose`` to at ~29 Hz, each followed by what ``fault(rng)`` gives
    (bytes to write after it, counted as ``bad_frames`` when ``fault`` says so)."""

    def __init__(self, frames: int, pose: np.ndarray, fault: Callable[[random.Random], tuple[bytes, int]]):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.device = os.ttyname(self.slave)
        self.frames, self.pose, self.fault = frames, pose, fault
        self.written = bytearray()
        self.valid_frames = 0
        self.bad_frames = 0
        self.go = threading.Event()
        self.thread = threading.Thread(target=self._write, name="serial-feed", daemon=True)
        self.thread.start()

    def _write_all(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            _, ready, _ = select.select([], [self.master], [], 5.0)
            assert ready, "the runtime stopped reading the pseudo-terminal"
            view = view[os.write(self.master, view) :]
        self.written += data

    def _write(self) -> None:
        rng = random.Random(5)
        frame = CtrackEncoder().encode(self.pose)
        self.go.wait(60.0)
        for _ in range(self.frames):
            self._write_all(frame)
            self.valid_frames += 1
            extra, bad = self.fault(rng)
            self._write_all(extra)
            self.bad_frames += bad
            time.sleep(FRAME_PERIOD_S)

    def start(self, _status: dict[str, Any], _rate: float) -> None:
        """A status callback: the first status (the runtime has opened the port) starts the writes."""
        self.go.set()

    def close(self) -> None:
        self.go.set()
        self.thread.join(10.0)
        os.close(self.master)
        os.close(self.slave)


def _corrupt(frame: bytes, rng: random.Random) -> tuple[bytes, int]:
    """One of: random garbage, a frame cut short, a frame with one field byte replaced by a character no
    number has (not "+", "e": "  118.5e00" is a number)."""
    kind = rng.choice(("garbage", "truncated", "flipped", "none"))
    if kind == "garbage":
        return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 60))), 0
    if kind == "truncated":
        return frame[: rng.randrange(1, 76)], 0
    if kind == "flipped":
        line = rng.randrange(1, 7)  # a field line, not the header: the frame is refused, not skipped
        broken = bytearray(frame)
        broken[11 * line + rng.randrange(10)] = ord(rng.choice("xX#?"))
        return bytes(broken), 1
    return b"", 0


def _hold_run(
    tmp_path: Path, fault: Callable[[bytes, random.Random], tuple[bytes, int]], duration_s: float = 3.0
) -> tuple[RunResult, _SerialFeed, RunLog]:
    """A run holding home on the robot emulator, its tracker a serial feed of 30 home frames each followed
    by ``fault(frame, rng)``: the run finishes, and its log's tracker samples (``/tracker/pose``, when the
    runtime logs it) are only the valid frames, finite, the pose they carry."""
    frame = CtrackEncoder().encode(HOME_POSE)
    feed = _SerialFeed(30, HOME_POSE, lambda rng: fault(frame, rng))
    with RobotEmulator(bind="127.0.0.1:0") as robot:
        # The feed stops after its frames (~1 s, well before the run ends, so that the runtime reads every
        # byte written): the stale stop is put beyond the run so that it finishes.
        path = faulty_run_file(
            tmp_path,
            device=feed.device,
            robot=robot.address,
            trajectory=_hold_csv(tmp_path, duration_s),
            safety=f"{_TOLERANT}\ntracker_stop_after_s = 30.0",
        )
        run = load_run_file(path)
        try:
            result = run_with_status(path, tmp_path / "out", feed.start)
        finally:
            feed.close()
    assert result.finished, result.report["stop"]
    log = check_log(result.log_path, run.model, "finished")
    assert len(log.tracker) <= feed.valid_frames
    assert np.isfinite(log.tracker.pose).all()
    np.testing.assert_allclose(log.tracker.pose, np.tile(HOME_POSE, (len(log.tracker), 1)), atol=1e-6)
    return result, feed, log


def _oracle(feed: _SerialFeed) -> CtrackDecoder:
    """The Python decoder over every byte written: the generator's own frames are what it meant."""
    decoder = CtrackDecoder()
    assert len(decoder.feed(bytes(feed.written))) == feed.valid_frames
    return decoder


def test_garbled_and_truncated_bytes_are_dropped_and_every_valid_frame_is_read(tmp_path) -> None:
    result, feed, _ = _hold_run(tmp_path, _corrupt)
    oracle = _oracle(feed).stats
    assert feed.bad_frames > 0 and oracle.rejected_frames >= feed.bad_frames
    tracker = result.report["tracker"]
    assert tracker["rejected_frames"] > 0 and tracker["dropped_bytes"] > 0 and tracker["resyncs"] > 0
    # Every valid frame written was decoded (the runtime read the whole stream: the feed ended well
    # before the run), and the decoder's counts are the Python decoder's over the same bytes.
    assert tracker["frames"] == feed.valid_frames
    assert (tracker["rejected_frames"], tracker["dropped_bytes"], tracker["resyncs"]) == (
        oracle.rejected_frames,
        oracle.dropped_bytes,
        oracle.resyncs,
    )
    assert 0 < result.report["tracker_samples_used"] <= feed.valid_frames


def _absurd(frame: bytes, rng: random.Random) -> tuple[bytes, int]:
    """A frame with a field "nan" or "inf", or a position of 1e6 mm (1000 m), every other frame."""
    if rng.random() < 0.5:
        return b"", 0
    line = rng.randrange(1, 7)
    value = rng.choice((b"       nan", b"      -inf", b"       NaN", b" 1000000.0"))
    if value == b" 1000000.0":
        line = rng.randrange(1, 4)
    broken = bytearray(frame)
    broken[11 * line : 11 * line + 10] = value
    return bytes(broken), 1


def test_nan_and_absurd_frames_are_refused_and_never_used(tmp_path) -> None:
    result, feed, log = _hold_run(tmp_path, _absurd)
    _oracle(feed)
    tracker = result.report["tracker"]
    assert feed.bad_frames > 0
    assert (tracker["frames"], tracker["rejected_frames"]) == (feed.valid_frames, feed.bad_frames)
    assert 0 < result.report["tracker_samples_used"] <= feed.valid_frames
    # Nothing absurd steered the estimate: at the end it is the pose the valid frames gave (the first
    # estimates, before any frame, are the FK of the emulated robot's offset potentiometers, mm and
    # ~10 mrad away; the frames' offset corrects that).
    final = log.running().pose_estimate[-1]
    assert np.abs(final[:3] - HOME_POSE[:3]).max() < 1e-3 and np.abs(final[3:] - HOME_POSE[3:]).max() < 5e-3


# --- 5: Ctrl-C on the command -------------------------------------------------------------------------


def _status_times(chunk: bytes) -> list[float]:
    """The run times of the status lines ("t   1.23/2.80 s | ...") in what ``parapose run`` printed."""
    return [float(value) for value in re.findall(rb"t\s+(\d+\.\d+)/", chunk)]


def test_ctrl_c_stops_the_run_under_control_and_exits_1(tmp_path, session) -> None:
    path = faulty_run_file(
        tmp_path, device=session.tracker_device or "", robot=session.robot_address, trajectory=_THESIS_2S
    )
    out = tmp_path / "out"
    # stderr on a terminal, so that the command prints its status line: the SIGINT goes once the run's
    # own time has passed 1 s, however slowly the process started.
    master, slave = os.openpty()
    command = [sys.executable, "-m", "parapose", "run", str(path), "--out", str(out), "--no-figures"]
    process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    printed = b""
    sent = False
    try:
        while process.poll() is None:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    printed += os.read(master, 4096)
                except OSError:  # EIO: the child closed its end
                    break
            if not sent and any(t >= 1.0 for t in _status_times(printed)):
                process.send_signal(signal.SIGINT)
                sent = True
        stdout, _ = process.communicate(timeout=60)
    finally:
        os.close(master)
        if process.poll() is None:
            process.kill()
            process.wait()
    assert sent, printed.decode(errors="replace")[-2000:]
    assert process.returncode == 130, printed.decode(errors="replace")[-2000:]  # 128 + SIGINT
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert report["interrupted"] and report["report"]["stop"]["name"] == "stop_requested"
    assert report["report"]["stop"]["code"] == 1
    assert b"stop_requested" in stdout, printed.decode(errors="replace")[-3000:]
    log = check_log(out / "run.mcap", load_run_file(path).model, "stop_requested")
    assert (log.phase == "stopping").sum() > 0


# --- 6: refused before motion -------------------------------------------------------------------------


def test_an_unreachable_sample_is_refused_before_anything_moves(tmp_path, capsys) -> None:
    rate_hz = 100  # the run file's loop rate: the CSV's samples are the run's
    poses = np.tile(HOME_POSE, (rate_hz + 1, 1))
    first_bad = 60
    poses[first_bad : first_bad + 5, 2] = 0.40  # z = 400 mm: out of reach of the thesis robot
    write_pose_csv(tmp_path / "reach.csv", poses, np.arange(len(poses)) / rate_hz, "rad", "m")
    with RobotEmulator(bind="127.0.0.1:0") as robot:
        path = faulty_run_file(
            tmp_path,
            device="/dev/null",
            robot=robot.address,
            trajectory='csv = "reach.csv"',
            safety="max_joint_speed_deg_s = 1e6",  # only the reach fails, not the jump's speed
        )
        code = main(["run", str(path), "--out", str(tmp_path / "out"), "--no-figures"])
    error = capsys.readouterr().err
    assert code == 1
    assert f"sample {first_bad}" in error, error
    assert robot.stats["commands"] == 0 and robot.stats["replies"] == 0, robot.stats
    assert not (tmp_path / "out" / "run.mcap").exists()
