"""``parapose run`` with ``[actuators] kind = "dynamixel"``: the thesis experiment through the Dynamixel
emulator (six servos on a pty) and the tracker emulator, and every bad input refused before motion or
stopped under control — a servo that does not answer, a wrong model number, a mapping of the wrong
length, a hardware error and corrupt statuses during the run — with every servo's torque off after."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest

from parapose import ScenarioError
from parapose.emulate.dynamixel import DynamixelEmulator
from parapose.run import RunError, load_run_string, run_experiment
from parapose.run.disturbance import run_judged
from parapose.run.emulated import run_on_emulators
from runfiles import thesis_run

TORQUE_ENABLE = 64
_SIX_IDS = "ids = [1, 2, 3, 4, 5, 6]"
# Real I/O, not timing, is under test: a loaded machine may miss a reply now and then.
_TOLERANT = "[loop]\nrealtime = false\nexchange_timeout_ms = 0.9\n"


def _dynamixel(device: str, extra: str = "") -> str:
    return f'[actuators]\nkind = "dynamixel"\ndevice = "{device}"\n{_SIX_IDS}\n{extra}'


def _run_text(
    device: str, actuators: str = "", safety: str = "max_missed_replies = 50\n", duration_s: float = 1.0
) -> str:
    sections = (
        '[tracker]\nkind = "none"\n' + _dynamixel(device, actuators) + _TOLERANT + "[safety]\n" + safety
    )
    return thesis_run(duration_s, sections=sections)


@pytest.fixture
def emulator() -> Iterator[DynamixelEmulator]:
    with DynamixelEmulator() as running:
        yield running


def _torque(emulator: DynamixelEmulator) -> list[int]:
    emulator.stop()
    emulator.join()
    return [emulator.register(joint, TORQUE_ENABLE, 1) for joint in range(1, 7)]


def test_the_thesis_experiment_runs_through_the_dynamixel_and_tracker_emulators(tmp_path) -> None:
    # The tracker and actuators sections are replaced by the emulators' (a serial pty, the servos' pty).
    text = _run_text("/dev/null").replace('kind = "none"', 'kind = "serial"\ndevice = "/dev/null"')
    run = load_run_string(text, name="dxl")
    assert run.actuators.kind == "dynamixel"
    # Real I/O is under test: the run is judged only when the machine left its loop's timing sound (a
    # starved emulator process misses replies in a row); else once more, else "not judged".
    judged = run_judged(
        lambda number: run_on_emulators(run, tmp_path / f"out-{number}", protocol="dynamixel", figures=False)
    )
    result = judged.result
    report = result.report
    assert report["actuators"]["kind"] == "dynamixel" and report["actuators"]["refused_commands"] == 0
    if not judged.judged:
        pytest.skip(f"not judged: {judged.disturbance}")
    assert result.finished, report["stop"]
    actuators = report["actuators"]
    assert actuators["kind"] == "dynamixel"
    assert actuators["replies"] >= report["ticks_run"] - actuators["timeouts"]
    assert actuators["alerts"] == 0 and actuators["refused_commands"] == 0
    assert report["tracker"]["frames"] > 0
    # The true pose (the emulator's) followed the trajectory: the metrics were computed against it.
    assert result.log_path.is_file()


def _with_ids(text: str, ids: str) -> str:
    return text.replace(_SIX_IDS, ids)


@pytest.mark.parametrize(
    ("keys", "field", "code"),
    [
        ("ids = [1, 2, 3, 4, 5]", "actuators.ids", "wrong_length"),
        (_SIX_IDS + "\ndirections = [1, -1, 1]", "actuators.directions", "wrong_length"),
        (_SIX_IDS + "\nzero_ticks = [0]", "actuators.zero_ticks", "wrong_length"),
        (_SIX_IDS + "\nratios = [1, 1, 1, 1, 1, 1, 1]", "actuators.ratios", "wrong_length"),
        ("ids = [1, 2, 3, 4, 5, 1]", "actuators.ids", "out_of_range"),
        ("ids = [1, 2, 3, 4, 5, 253]", "actuators.ids", "out_of_range"),
        (_SIX_IDS + "\ndirections = [1, 1, 0, 1, 1, 1]", "actuators.directions", "out_of_range"),
        (_SIX_IDS + "\nbaud = 5000000", "actuators.baud", "out_of_range"),
    ],
)
def test_a_mapping_that_does_not_match_the_robot_is_refused_naming_the_key(keys, field, code) -> None:
    with pytest.raises(ScenarioError) as caught:
        load_run_string(_with_ids(_run_text("/dev/null"), keys))
    assert (caught.value.field, caught.value.code) == (field, code), caught.value


@pytest.mark.parametrize(
    ("actuators", "expected"),
    [
        ("model_number = 1060\n", "is model 1020, the run file expects 1060"),
        ("baud = 57600\n", None),
    ],
)
def test_a_wrong_model_number_is_refused_before_motion(tmp_path, emulator, actuators, expected) -> None:
    run = load_run_string(_run_text(emulator.device, actuators))
    if expected is None:  # a pty has no baud rate: any valid one opens
        result = run_experiment(run, tmp_path / "out", figures=False)
        assert result.finished, result.report["stop"]
    else:
        with pytest.raises(RunError) as caught:
            run_experiment(run, tmp_path / "out", figures=False)
        assert caught.value.code == "actuators_unavailable" and expected in str(caught.value)
    assert _torque(emulator) == [0] * 6


def test_a_servo_that_does_not_answer_is_refused_naming_it(tmp_path, emulator) -> None:
    run = load_run_string(_with_ids(_run_text(emulator.device), "ids = [1, 2, 3, 4, 5, 9]"))
    with pytest.raises(RunError) as caught:
        run_experiment(run, tmp_path / "out", figures=False)
    assert "servo 9 (joint 6) does not answer Ping" in str(caught.value)
    # Servos 1 … 5 were set up (torque on) before servo 9 was found missing: all off again.
    assert _torque(emulator) == [0] * 6


def test_a_latched_hardware_error_is_refused_before_motion(tmp_path, emulator) -> None:
    emulator.inject(2, hardware_error=0x20)
    with pytest.raises(RunError) as caught:
        run_experiment(load_run_string(_run_text(emulator.device)), tmp_path / "out", figures=False)
    assert "servo 2 (joint 2) has a hardware error latched (overload)" in str(caught.value)
    assert _torque(emulator) == [0] * 6


class _AtRunTime:
    """A status callback that runs ``action`` once when the run's time passes ``time_s`` (after the
    set-up and the move to the start, however long a loaded machine takes for them)."""

    def __init__(self, time_s: float, action: Callable[[], None]) -> None:
        self.time_s, self.action, self.fired = time_s, action, False

    def __call__(self, status: dict[str, Any], _tracker_rate_hz: float) -> None:
        if not self.fired and float(status["time_s"]) >= self.time_s:
            self.fired = True
            self.action()


@pytest.mark.parametrize(
    ("fault", "stop_name"),
    [
        ({"joint": 5, "hardware_error": 0x01}, "actuator_fault"),
        ({"corrupt_every": 1}, "actuator_missed_reply"),
        ({"joint": 3, "status_error": 4}, "actuator_missed_reply"),
    ],
)
def test_a_fault_during_the_run_stops_it_with_the_torque_off(tmp_path, emulator, fault, stop_name) -> None:
    run = load_run_string(_run_text(emulator.device, duration_s=3.0))
    fault_at = _AtRunTime(0.5, lambda: emulator.inject(**fault))
    result = run_experiment(run, tmp_path / "out", on_status=fault_at, figures=False)
    stop = result.report["stop"]
    assert fault_at.fired and not result.finished and stop["name"] == stop_name, stop
    assert stop["time_s"] >= 0.5, stop  # the injected fault, not the load
    assert _torque(emulator) == [0] * 6
