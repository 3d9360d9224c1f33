"""``read_run_log`` and ``parapose runlog`` on damaged logs the runtime wrote: cut at every byte, bytes
flipped anywhere (hypothesis), the summary and the footer garbled. The reader never raises anything but
``RunLogError`` ``not_mcap`` (a damaged magic: not an MCAP file any more), and what it returns is the
log's intact part — ticks of the original with the original's values — with its problems listed;
no problems means the original, whole."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from parapose import Robot, _core  # noqa: PLC2701 - the extension itself
from parapose.cli.main import main
from parapose.errors import RunLogError
from parapose.run.log import RunLog, read_run_log
from parapose.run.mcap_records import MCAP_MAGIC, log_is_finalised


class _RobotAtHome:
    """Actuators that stay at the thesis robot's home pose (a Python driver: no processes)."""

    def __init__(self, angles: tuple[float, ...]) -> None:
        self.angles = angles

    def read_state(self, _timeout_s: float) -> tuple[tuple[float, ...], None, int]:
        return self.angles, None, 0

    def exchange(
        self, _sequence: int, _mode: str, _values: object, _timeout_s: float
    ) -> tuple[tuple[float, ...], None, int]:
        return self.angles, None, 0


def runtime_log(path: Path, samples: int, rate_hz: float, stop_s: float) -> Path:
    """A log the runtime writes for a hold of the home pose: ``samples`` setpoints at ``rate_hz``, a
    controlled stop of ``stop_s`` hold and ``stop_s`` ramp."""
    robot = Robot.preset("thesis")
    angles = tuple(float(a) for a in robot.ik(robot.home))
    limits = {
        "tracker_degrade_after_s": float("inf"),
        "tracker_stop_after_s": float("inf"),
        "hold_s": stop_s,
        "ramp_s": stop_s,
    }
    handle = _core.start_run(
        robot._model,
        np.tile(np.asarray(robot.home), (samples, 1)),
        1.0 / rate_hz,
        actuators=_RobotAtHome(angles),
        controller="thesis-pi",
        realtime=False,
        exchange_timeout_s=0.4 / rate_hz,
        limits=limits,
        log_path=path,
    )
    report = handle.wait()
    assert report is not None and report["stop"]["name"] == "finished", report
    return path


@pytest.fixture(scope="module")
def small_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, RunLog]:
    """5 ticks at 100 Hz: ~17 kB, small enough to cut at every byte."""
    path = runtime_log(tmp_path_factory.mktemp("small") / "run.mcap", 2, 100.0, 0.01)
    return path.read_bytes(), read_run_log(path)


@pytest.fixture(scope="module")
def chunked_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, RunLog]:
    """0.6 s at 1 kHz: several chunks (the logger closes one every 250 ms)."""
    path = runtime_log(tmp_path_factory.mktemp("chunked") / "run.mcap", 501, 1000.0, 0.05)
    return path.read_bytes(), read_run_log(path)


def damaged_outcome(path: Path, original: RunLog) -> tuple[RunLog | None, str]:
    """The reader's contract on a damaged copy of ``original``, with one strict read (its error's ``log``
    is what ``strict=False`` returns), and the outcome: ``not_mcap`` (the magic was damaged; no log),
    ``harmless`` (no problem listed: the original, whole) or the code strict reading raised
    (``truncated_log``, ``corrupt_log``, ``no_stop``, ``bad_message``)."""
    try:
        log, outcome = read_run_log(path), "harmless"
    except RunLogError as error:
        if error.code == "not_mcap":
            assert path.read_bytes()[: len(MCAP_MAGIC)] != MCAP_MAGIC
            return None, "not_mcap"
        assert error.code in {"truncated_log", "corrupt_log", "no_stop", "bad_message"}, error
        log, outcome = error.log, error.code  # type: ignore[attr-defined]
        assert isinstance(log, RunLog) and log.problems, error
    rows = {int(tick): i for i, tick in enumerate(original.tick)}
    assert set(log.tick.tolist()) <= set(rows), "only ticks the runtime wrote"
    kept = np.array([rows[int(t)] for t in log.tick], dtype=np.int64)
    for name in ("joint_setpoints_rad", "joint_angles_rad", "pose_setpoint", "voltages_v"):
        np.testing.assert_array_equal(getattr(log, name), getattr(original, name)[kept], err_msg=name)
    np.testing.assert_array_equal(log.phase, original.phase[kept])
    if not log.problems:  # nothing said: then it is the original, whole
        assert len(log) == len(original) and log.stop == original.stop and log.metadata == original.metadata
    return log, outcome


def check_damaged(path: Path, original: RunLog) -> RunLog | None:
    """:func:`damaged_outcome`, and ``strict=False`` returning what the strict error carried (None: the
    magic was damaged)."""
    log = damaged_outcome(path, original)[0]
    if log is not None:
        lenient = read_run_log(path, strict=False)
        assert lenient.problems == log.problems and lenient.truncated == log.truncated
        np.testing.assert_array_equal(lenient.tick, log.tick)
    return log


def test_a_log_cut_at_any_byte_reads_its_whole_records_and_says_it_was_cut(small_log, tmp_path) -> None:
    data, original = small_log
    assert original.complete and len(original) == 5 and original.stop is not None
    path = tmp_path / "cut.mcap"
    path.write_bytes(data)
    lengths = []
    # From the whole file down to nothing, truncating one copy in place (a kill -9 at any byte): every
    # byte of the first and last kilobyte (header, schemas; stop, summary, footer), every 5th between
    # (benches/fuzz_runlog.py cuts at every byte).
    edge = 1024
    sizes = sorted({*range(edge), *range(edge, len(data) - edge, 5), *range(len(data) - edge, len(data) + 1)})
    for size in reversed(sizes):
        os.truncate(path, size)
        log = damaged_outcome(path, original)[0]  # one strict read (the other tests read both ways)
        if log is None:
            assert size < len(MCAP_MAGIC)
            continue
        lengths.append(len(log))
        # A cut keeps a prefix: the ticks in order from the first.
        np.testing.assert_array_equal(log.tick, original.tick[: len(log)])
        assert bool(log.problems) == (size < len(data)), (size, log.problems)
        assert log_is_finalised(path) == (size == len(data))
    assert lengths[0] == 5 and lengths[-1] == 0 and lengths == sorted(lengths, reverse=True)


def test_a_cut_inside_the_summary_keeps_every_message(chunked_log, tmp_path) -> None:
    data, original = chunked_log
    summary_start = int.from_bytes(data[-len(MCAP_MAGIC) - 20 : -len(MCAP_MAGIC) - 12], "little")
    path = tmp_path / "cut.mcap"
    for size in np.linspace(summary_start + 1, len(data) - 1, 12).astype(int):
        path.write_bytes(data[:size])
        log = check_damaged(path, original)
        assert log is not None and len(log) == len(original) and log.stop == original.stop
        assert log.problems  # the footer is missing: said


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_flipped_bytes_anywhere_give_the_intact_part_and_its_problems(chunked_log, tmp_path, data) -> None:
    raw, original = chunked_log
    damaged = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 4), label="flips")):
        at = data.draw(st.integers(0, len(raw) - 1), label="at")
        damaged[at] ^= data.draw(st.integers(1, 255), label="mask")
    if data.draw(st.booleans(), label="also cut"):
        damaged = damaged[: data.draw(st.integers(0, len(raw)), label="cut")]
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(damaged))
    log = check_damaged(path, original)
    if log is not None and bytes(damaged) != raw:
        # Whatever changed is either said or harmless (the same ticks, values and stop).
        assert log.problems or (len(log) == len(original) and log.stop == original.stop)


@pytest.mark.parametrize("region", ["summary", "footer"])
def test_a_garbled_summary_or_footer_is_listed_and_every_message_read(chunked_log, tmp_path, region) -> None:
    data, original = chunked_log
    footer_at = len(data) - len(MCAP_MAGIC) - 29
    summary_start = int.from_bytes(data[footer_at + 9 : footer_at + 17], "little")
    start, end = (summary_start, footer_at) if region == "summary" else (footer_at, len(data))
    rng = np.random.default_rng(3)
    for _ in range(10):
        damaged = bytearray(data)
        at = int(rng.integers(start, end))
        span = min(int(rng.integers(1, 40)), end - at)
        damaged[at : at + span] = rng.integers(0, 256, span, dtype=np.uint8).tobytes()
        if bytes(damaged) == data:
            continue
        path = tmp_path / "garbled.mcap"
        path.write_bytes(bytes(damaged))
        log = check_damaged(path, original)
        assert log is not None and len(log) == len(original) and log.stop == original.stop
        assert log.problems, (region, at, span)


def test_the_runlog_command_lists_the_problems_of_a_cut_log(chunked_log, tmp_path, capsys) -> None:
    data, _ = chunked_log
    for fraction in (0.02, 0.4, 0.7, 0.999):
        path = tmp_path / "cut.mcap"
        path.write_bytes(data[: int(len(data) * fraction)])
        code = main(["runlog", str(path)])
        captured = capsys.readouterr()
        assert "internal error" not in captured.err and "Traceback" not in captured.err, captured.err
        assert code in (0, 1), captured
        if code == 0:
            assert "problem: the file ends inside" in captured.out, captured.out
        else:
            assert "error" in captured.err


def test_a_length_damaged_beyond_2_to_63_reads_as_a_cut_file(chunked_log, tmp_path) -> None:
    """A chunk's records length set to 2**64 - 1 reads the rest of the file, as a cut there would."""
    data, original = chunked_log
    at = len(MCAP_MAGIC)
    while data[at] != 0x06:  # the first chunk: opcode, length, then its fields
        at += 9 + int.from_bytes(data[at + 1 : at + 9], "little")
    compression = int.from_bytes(data[at + 9 + 28 : at + 9 + 32], "little")
    records_length_at = at + 9 + 32 + compression
    damaged = bytearray(data)
    damaged[records_length_at : records_length_at + 8] = b"\xff" * 8
    path = tmp_path / "huge.mcap"
    path.write_bytes(bytes(damaged))
    log, outcome = damaged_outcome(path, original)
    assert outcome == "truncated_log" and log is not None and len(log) == 0, log and log.problems
