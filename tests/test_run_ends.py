"""How ``parapose run`` ends, end to end through real processes: SIGTERM and SIGHUP (a second signal
too) are controlled stops with ``termination_signal``, their report, metrics and a log that reads to
``/stop``; a ``kill -9`` leaves a log in the output folder readable to within 1 s of the kill, which the
next run finds; a log write that fails (a file-size limit: EFBIG) is the stop ``log_write_failed`` with
the OS error; a log path that cannot be written is refused before motion; a robot emulator killed
mid-run is ``actuator_missed_reply``.

Nothing here asserts timing but the 1 s of the kill -9; signals go once the run's own time (its status
line, on a pseudo-terminal) has passed the mark, however slowly the machine started it.
"""

from __future__ import annotations

import json
import logging
import os
import re
import resource
import select
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from parapose.cli.main import main
from parapose.emulate.robot import RobotEmulator
from parapose.emulate.session import EmulatorSession, SessionSettings
from parapose.run import load_run_file
from parapose.run.log import RunLog, read_run_log
from parapose.run.mcap_records import log_is_finalised
from parapose.run.runner import find_unfinished_logs
from runfiles import thesis_run
from test_run_faults import AtTime, check_log, faulty_run_file, run_with_status

_DRIVER = '''
from parapose import Robot


class AtHome:
    """Actuators that follow every setpoint exactly, from the thesis robot's home."""

    def __init__(self):
        robot = Robot.preset("thesis")
        self.angles = tuple(float(a) for a in robot.ik(robot.home))

    def read_state(self, timeout_s):
        return self.angles, None, 0

    def exchange(self, sequence, mode, values, timeout_s):
        self.angles = tuple(values)
        return self.angles, None, 0
'''


def _driver_run_file(tmp_path: Path, rate_hz: float, duration_s: float = 10.0) -> Path:
    """A run of ``duration_s`` on a Python driver (no emulators, no tracker) at ``rate_hz``."""
    (tmp_path / "athome.py").write_text(_DRIVER, encoding="utf-8")
    text = thesis_run(
        duration_s,
        name="ends",
        sections=f"""
[tracker]
kind = "none"
[actuators]
kind = "python"
driver = "athome.py:AtHome"
[loop]
realtime = false
rate_hz = {rate_hz}
exchange_timeout_ms = {0.5e3 / rate_hz}
""",
    )
    path = tmp_path / "run.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _status_times(chunk: bytes) -> list[float]:
    return [float(value) for value in re.findall(rb"t\s+(\d+\.\d+)/", chunk)]


class _Command:
    """``parapose run RUN --out OUT`` as a child process, stderr on a pseudo-terminal (so that it prints
    its status line, read here)."""

    def __init__(self, run_file: Path, out: Path, preexec: object = None) -> None:
        self.master, slave = os.openpty()
        command = [sys.executable, "-m", "parapose", "run", str(run_file), "--out", str(out), "--no-figures"]
        self.process = subprocess.Popen(
            command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave, preexec_fn=preexec
        )
        os.close(slave)
        self.printed = b""

    def read(self, timeout_s: float = 0.2) -> None:
        if self.master < 0:
            time.sleep(timeout_s)
            return
        ready, _, _ = select.select([self.master], [], [], timeout_s)
        if ready:
            try:
                self.printed += os.read(self.master, 4096)
            except OSError:  # EIO: the child closed its end
                self.close_terminal()

    def wait_for_run_time(self, time_s: float, limit_s: float = 120.0) -> None:
        """Until the status line shows the run's time past ``time_s``."""
        end = time.monotonic() + limit_s
        while not any(t >= time_s for t in _status_times(self.printed)):
            assert self.process.poll() is None, self.text()
            assert time.monotonic() < end, self.text()
            self.read()

    def close_terminal(self) -> None:
        if self.master >= 0:
            os.close(self.master)
            self.master = -1

    def finish(self, timeout_s: float = 120.0) -> tuple[int, bytes]:
        end = time.monotonic() + timeout_s
        while self.process.poll() is None and time.monotonic() < end:
            self.read()
        stdout, _ = self.process.communicate(timeout=max(1.0, end - time.monotonic()))
        self.close_terminal()
        return self.process.returncode, stdout

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self.close_terminal()

    def text(self) -> str:
        return self.printed.decode(errors="replace")[-3000:]


@pytest.fixture
def session() -> Iterator[EmulatorSession]:
    with EmulatorSession(SessionSettings(realtime=False)) as started:
        yield started


def _stopping_ticks(log: RunLog) -> int:
    return int((log.phase == "stopping").sum())


@pytest.mark.parametrize(
    ("sent", "second", "hang_up"),
    [
        (signal.SIGTERM, False, False),
        (signal.SIGHUP, False, True),  # and the terminal gone, as when a session drops
        (signal.SIGTERM, True, False),  # a second SIGTERM right after the first
    ],
    ids=["sigterm", "sighup-terminal-gone", "sigterm-twice"],
)
def test_a_termination_signal_is_a_controlled_stop_with_its_report(
    tmp_path, session, sent, second, hang_up
) -> None:
    path = faulty_run_file(
        tmp_path,
        device=session.tracker_device or "",
        robot=session.robot_address,
        trajectory='thesis = "thesis-experiment"\nduration_s = 20.0',
    )
    out = tmp_path / "out"
    command = _Command(path, out)
    try:
        command.wait_for_run_time(1.0)
        command.process.send_signal(sent)
        if second:
            time.sleep(0.02)
            command.process.send_signal(signal.SIGTERM)
        if hang_up:
            command.close_terminal()
        code, stdout = command.finish()
    finally:
        command.kill()
    # The exit code says which signal stopped the run (128 + its number, as a shell reports it): the
    # first one, a second SIGTERM notwithstanding.
    assert code == 128 + sent, command.text()
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    stop = report["report"]["stop"]
    assert (stop["name"], stop["code"]) == ("termination_signal", 22), stop
    assert report["interrupted"] and report["signal"] == signal.Signals(sent).name
    assert (out / "metrics.json").is_file()
    if not hang_up:
        assert b"termination_signal" in stdout
    run = load_run_file(path)
    log = check_log(out / "run.mcap", run.model, "termination_signal")
    # The whole controlled stop ran (hold 0.1 s, then the last command, at 100 Hz), the second signal
    # notwithstanding, and it held the last angles.
    assert _stopping_ticks(log) >= 10, _stopping_ticks(log)
    stopping = log.select(log.phase == "stopping").joint_setpoints_rad
    assert np.ptp(stopping, axis=0).max() == 0.0


@pytest.mark.parametrize("rate_hz", [100.0, 1000.0])
def test_a_kill_9_leaves_a_log_readable_to_within_1_s_which_the_next_run_finds(
    tmp_path, rate_hz, caplog
) -> None:
    path = _driver_run_file(tmp_path, rate_hz)
    out = tmp_path / "out"
    command = _Command(path, out)
    try:
        command.wait_for_run_time(2.0)
        killed_ns = time.time_ns()
        command.process.send_signal(signal.SIGKILL)
        command.process.wait(30)
    finally:
        command.kill()
    log_path = out / "run.mcap"
    assert log_path.is_file() and not log_is_finalised(log_path)
    log = read_run_log(log_path, strict=False)
    assert log.problems and log.stop is None
    behind_s = (killed_ns - int(log.log_time_ns[-1])) * 1e-9
    assert len(log) > 0 and behind_s <= 1.0, behind_s
    assert np.isfinite(log.joint_setpoints_rad).all()
    np.testing.assert_array_equal(log.tick, np.sort(log.tick))
    # The next run into the folder keeps it (renamed, not overwritten) and says where it is (a log
    # written to in the last 5 s may be another run's in progress: left alone).
    assert find_unfinished_logs(out) == [] and log_path.is_file()
    past = time.time() - 60.0
    os.utime(log_path, (past, past))
    with caplog.at_level(logging.WARNING, logger="parapose.run"):
        found = find_unfinished_logs(out)
    assert len(found) == 1 and found[0].name.startswith("run-killed-") and found[0].is_file()
    assert not log_path.exists() and str(found[0]) in caplog.text
    assert len(read_run_log(found[0], strict=False)) == len(log)
    print(f"{rate_hz:g} Hz: the log ends {behind_s:.3f} s before the kill")


def _file_size_limit(limit_bytes: int):  # type: ignore[no-untyped-def]
    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails (EFBIG)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return apply


def test_a_log_write_that_fails_mid_run_stops_with_log_write_failed(tmp_path) -> None:
    path = _driver_run_file(tmp_path, 100.0)
    out = tmp_path / "out"
    command = _Command(path, out, preexec=_file_size_limit(300_000))
    try:
        code, stdout = command.finish()
    finally:
        command.kill()
    assert code == 1, command.text()
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    stop = report["report"]["stop"]
    assert (stop["name"], stop["code"]) == ("log_write_failed", 23), stop
    assert "File too large" in stop["message"] and "File too large" in stop["detail"], stop
    assert "File too large" in report["report"]["log"]["error"]
    assert stop["time_s"] < 10.0 and b"log_write_failed" in stdout
    log = read_run_log(out / "run.mcap", strict=False)
    assert len(log) > 0 and log.problems and np.isfinite(log.joint_setpoints_rad).all()


def test_a_log_path_that_cannot_be_written_is_refused_before_motion(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.mcap").symlink_to("/dev/full")  # every write: ENOSPC, as a full disk
    with RobotEmulator(bind="127.0.0.1:0") as robot:
        path = faulty_run_file(
            tmp_path, device="/dev/null", robot=robot.address, trajectory='thesis = "thesis-experiment"'
        )
        text = path.read_text(encoding="utf-8").replace(
            'kind = "serial"\ndevice = "/dev/null"', 'kind = "none"'
        )
        path.write_text(text, encoding="utf-8")
        code = main(["run", str(path), "--out", str(out), "--no-figures"])
    error = capsys.readouterr().err
    assert code == 1 and "No space left on device" in error, error
    assert "internal error" not in error and "Traceback" not in error
    assert robot.stats["commands"] == 0, robot.stats


def test_an_output_folder_that_cannot_take_the_report_says_so(tmp_path, capsys) -> None:
    path = _driver_run_file(tmp_path, 100.0, duration_s=0.2)
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").mkdir()  # report.json cannot be written as a file
    code = main(["run", str(path), "--out", str(out), "--no-figures"])
    error = capsys.readouterr().err
    assert code == 1 and "report.json" in error and "The run ended: finished" in error, error
    assert "Traceback" not in error


def test_a_killed_robot_emulator_stops_the_run_on_missed_replies(tmp_path, session) -> None:
    path = faulty_run_file(
        tmp_path,
        device=session.tracker_device or "",
        robot=session.robot_address,
        trajectory='thesis = "thesis-experiment"\nduration_s = 2.0',
        safety="",  # the default: stop on the second missed reply in a row
    )
    run = load_run_file(path)
    fault = AtTime(1.0, session.kill_robot)
    result = run_with_status(path, tmp_path / "out", fault)
    fault.join(result)
    stop = result.report["stop"]
    assert (stop["name"], stop["code"]) == ("actuator_missed_reply", 15), stop
    check_log(result.log_path, run.model, "actuator_missed_reply")
