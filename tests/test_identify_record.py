"""``parapose identify record RUN.toml``: the identification experiments played on the robot emulator
(``parapose emulate robot``, its own process) through the UDP driver and through a Python actuator
driver, identified, and compared with the emulator's hidden motor models; the refusals before motion
and the interrupted recording.

The figures (held-out RMS per actuator beside the hidden truth's own RMS on the same data) are printed
(``pytest -s``) and measured on all six actuators by ``benches/bench_identify_record.py``."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from parapose import Robot
from parapose.actuators import Servo, servo_response
from parapose.cli.main import main
from parapose.errors import IdentificationError
from parapose.identify import load_experiment
from parapose.identify.record import emulator_truth, plan_recording, record_on_emulator
from parapose.run import load_run_string
from runfiles import thesis_run

EXAMPLE_DRIVER = Path(__file__).resolve().parents[1] / "examples" / "python_actuator_driver.py"

# The loop at the emulator's servo rate (1 kHz: the identified model runs its servo once a sample),
# and the safety settings of a loaded test machine (other builds and tests share its cores): a reply
# may come late (0.9 ms) and many may be missed in a row when a process is not scheduled (the CSVs
# interpolate them); the thesis pulse's response reaches 130 deg/s, so the speed limit is 200 deg/s.
SECTIONS = """
[loop]
rate_hz = 1000.0
exchange_timeout_ms = 0.9
realtime = false
[tracker]
kind = "none"
[actuators]
kind = "udp"
robot = "127.0.0.1:9"
[safety]
max_joint_speed_deg_s = 200.0
max_missed_replies = 1000
"""


def scenario_text(kind: str, seed: int) -> str:
    """An emulated robot whose six actuators are spread 5 % about the nominal ``kind`` model."""
    return f"""
[scenario]
name = "record-{kind}"
description = "identification on the emulator: {kind} actuators spread 5 %, seed {seed}"
[robots]
plant = "thesis"
model = "thesis"
[trajectory]
thesis = "thesis-nonlinear"
duration_s = 1.0
[actuators]
kind = "{kind}"
spread_percent = 5.0
seed = {seed}
[feedback]
kind = "ideal"
[simulation]
step_ms = 1.0
"""


def run_file(tmp_path: Path, sections: str = SECTIONS) -> Path:
    path = tmp_path / "run.toml"
    path.write_text(thesis_run(1.0, name="record", sections=sections))
    return path


def scenario(tmp_path: Path, kind: str, seed: int = 11) -> Path:
    path = tmp_path / f"scenario-{kind}.toml"
    path.write_text(scenario_text(kind, seed))
    return path


def truth_rms_deg(data: Path, scenario_path: Path, name: str) -> dict[str, float]:
    """The hidden truth's own RMS on the recorded ``name`` experiment, deg per actuator: what the
    emulator's timing (its ticks and the loop's, on a shared machine) leaves in the data whatever
    model is fitted."""
    truth = emulator_truth(scenario_path)
    experiment = load_experiment(data / f"{name}.csv")
    out = {}
    for column, label in enumerate(experiment.actuators):
        motor = truth[int(label) - 1]
        response = servo_response(motor, Servo(), experiment.time_s, experiment.input, substeps=10)
        error = response.angle - experiment.angles_rad[:, column]
        out[label] = math.degrees(float(np.sqrt(np.mean(error**2))))
    return out


def identify(capsys: pytest.CaptureFixture[str], kind: str, data: Path, out: Path) -> dict:
    """``parapose identify KIND`` of the recording (a small GA, then least squares: ``--polish`` for
    the linear model, the nonlinear one polishes its trade-off point by default)."""
    argv = ["identify", kind, str(data), "--out", str(out), "--pop", "60", "--generations", "30"]
    if kind == "linear":
        argv.append("--polish")
    assert main([*argv, "--no-progress", "--no-figures", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def check_fit(
    document: dict, data: Path, scenario_path: Path, fitted: tuple[str, ...], *, tolerance: float
) -> None:
    """Print the held-out RMS per actuator beside the hidden truth's own RMS on the same data, and the
    relative errors of the identifiable combinations; when the fitted experiments are clean (the
    truth's own RMS on them at most 0.02 deg: the emulator and the loop kept time), assert the
    held-out RMS within twice the truth's + 0.05 deg and the combinations within ``tolerance``. On a
    machine so loaded that they are not, the figures are printed and the comparison skipped: it
    would measure the machine, not the identification."""
    held_out = {fit["actuator"]: fit["errors"]["validation"]["rms_deg"] for fit in document["actuators"]}
    truth = truth_rms_deg(data, scenario_path, "validation")
    noise = {name: truth_rms_deg(data, scenario_path, name) for name in fitted}
    print("\nheld-out RMS per actuator, deg (fitted model | hidden truth on the same data):")
    for label in truth:
        print(f"  actuator {label}: {held_out[label]:.4f} | {truth[label]:.4f}")
    errors = document["truth_relative_error"]
    for label, relative in errors.items():
        print(
            f"  actuator {label}: relative errors {json.dumps({k: round(v, 4) for k, v in relative.items()})}"
        )
    worst_noise = max(value for per in noise.values() for value in per.values())
    if worst_noise > 0.02:
        pytest.skip(
            f"the recording was disturbed (the truth's own RMS {worst_noise:.3f} deg on {fitted}): load"
        )
    for label in truth:
        assert held_out[label] <= 2.0 * truth[label] + 0.05, (label, held_out[label], truth[label])
    for label, relative in errors.items():
        assert max(relative.values()) < tolerance, (label, relative)


@pytest.fixture(scope="module")
def linear_recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Joints 1 and 4 one at a time through the UDP driver, on linear actuators."""
    tmp = tmp_path_factory.mktemp("record-linear")
    run = load_run_string(run_file(tmp).read_text(), str(tmp / "run.toml"))
    where = scenario(tmp, "linear")
    result = record_on_emulator(run, tmp / "data", where, joints=(1, 4), retries=1)
    assert sorted(result.written) == ["pulse", "sine", "validation"], result
    assert len(result.runs) >= 6  # one take per experiment and joint, more when one was disturbed
    return tmp / "data", where


def test_recorded_experiments_are_the_thesis_signals_about_the_start(
    linear_recording: tuple[Path, Path],
) -> None:
    data, _ = linear_recording
    pulse = load_experiment(data / "pulse.csv")
    assert pulse.actuators == ("1", "4")
    assert pulse.input_kind == "setpoint" and pulse.samples == 4001
    assert math.degrees(pulse.input.max()) == pytest.approx(30.0)
    # The servo holds the pulse at 30 deg: the response's plateau (1.5 s in) is there.
    plateau = pulse.angles_rad[(pulse.time_s > 1.5) & (pulse.time_s < 2.5)]
    assert np.degrees(plateau).mean(axis=0) == pytest.approx([30.0, 30.0], abs=1.0)
    assert (data / "runs" / "pulse-1" / "take-1" / "run.mcap").is_file()
    report = json.loads((data / "runs" / "sine-4" / "take-1" / "report.json").read_text())
    assert report["completed"] and report["report"]["stop"]["name"] == "finished"


def test_linear_identification_of_the_recording_finds_the_hidden_actuators(
    linear_recording: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data, where = linear_recording
    document = identify(capsys, "linear", data, tmp_path / "fit")
    check_fit(document, data, where, ("pulse",), tolerance=0.1)


def test_together_through_a_python_driver_and_the_nonlinear_identification(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """All six joints together, through examples/python_actuator_driver.py: "any driver"."""
    run = load_run_string(run_file(tmp_path).read_text(), str(tmp_path / "run.toml"))
    where = scenario(tmp_path, "nonlinear", seed=5)
    driver = f"{EXAMPLE_DRIVER}:UdpActuatorDriver"
    result = record_on_emulator(run, tmp_path / "data", where, together=True, python_driver=driver, retries=1)
    assert len(result.runs) >= 3 and sorted(result.written) == ["pulse", "sine", "validation"]
    assert load_experiment(tmp_path / "data" / "sine.csv").actuators == tuple("123456")
    document = identify(capsys, "nonlinear", tmp_path / "data", tmp_path / "fit")
    check_fit(document, tmp_path / "data", where, ("pulse", "sine"), tolerance=0.5)


# --- refused before motion ----------------------------------------------------------------------------


def home_plan(tmp_path: Path, **options: object) -> list:
    run = load_run_string(run_file(tmp_path).read_text(), str(tmp_path / "run.toml"))
    start = np.asarray(Robot.preset("thesis").ik(Robot.preset("thesis").home))
    return plan_recording(run, start, **options)  # type: ignore[arg-type]


def test_a_program_past_a_joint_limit_is_refused_naming_experiment_joint_sample_and_limit(
    tmp_path: Path,
) -> None:
    with pytest.raises(IdentificationError) as caught:
        home_plan(tmp_path, joints=(3,), scale=3.0)
    message = str(caught.value)
    assert caught.value.code == "unsafe_program"
    assert "experiment pulse" in message and "joint 3" in message and "sample 500" in message, message
    assert "88.00 deg" in message and "safety margin" in message and "--fit-amplitude" in message


def test_an_amplitude_that_disassembles_the_platform_is_refused(tmp_path: Path) -> None:
    # 85.5 deg on joint 1 alone: within its limits, but no platform pose closes the chain.
    with pytest.raises(IdentificationError, match=r"joint 1: sample 500 .* assemble no platform pose"):
        home_plan(tmp_path, joints=(1,), scale=2.85)


def test_fit_amplitude_reduces_each_experiment_to_what_fits(tmp_path: Path) -> None:
    planned = home_plan(tmp_path, joints=(1,), scale=2.85, fit_amplitude=True)
    scales = {p.name: p.scale for p in planned}
    # The pulse (30 deg) stops short of the chain's break (~85 deg) and of 200 deg/s.
    assert 1.0 < scales["pulse"] < 2.85
    assert all(0.02 <= s <= 2.85 for s in scales.values())  # the others are left as given when they fit
    home_plan(tmp_path, joints=(1,), scale=scales["pulse"], experiments=("pulse",))  # passes as given


def test_a_joint_speed_above_the_limit_is_refused(tmp_path: Path) -> None:
    text = SECTIONS.replace("max_joint_speed_deg_s = 200.0", "max_joint_speed_deg_s = 120.0")
    run = load_run_string(run_file(tmp_path, text).read_text(), str(tmp_path / "run.toml"))
    with pytest.raises(
        IdentificationError, match=r"pulse .* reaches 1[0-9]{2}\.\d deg/s, above max_joint_speed"
    ):
        plan_recording(run, np.zeros(6))


def test_bad_joints_and_scales_are_usage_errors(tmp_path: Path) -> None:
    for options in ({"joints": (0,)}, {"joints": (7,)}, {"joints": ()}, {"scale": 0.0}, {"scale": math.nan}):
        with pytest.raises(IdentificationError):
            home_plan(tmp_path, **options)


def test_a_run_file_without_actuators_is_refused_before_motion(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Without ``[actuators]`` the run file's default (UDP to 127.0.0.1:9100) is used: nothing answers
    there, so the recording is refused before any program is planned or run."""
    text = SECTIONS.split("[actuators]")[0] + "[safety]\nmax_missed_replies = 50\n"
    path = run_file(tmp_path, text)
    assert main(["identify", "record", str(path), "--out", str(tmp_path / "data")]) == 1
    assert "the actuators did not report their initial state" in capsys.readouterr().err
    assert not (tmp_path / "data" / "pulse.csv").exists() and not (tmp_path / "data" / "runs").exists()
    assert main(["identify", "record", "--out", str(tmp_path / "data")]) == 2
    assert "RUN.toml" in capsys.readouterr().err


# --- interrupted --------------------------------------------------------------------------------------


def test_an_interrupted_recording_keeps_the_completed_experiments(tmp_path: Path) -> None:
    """SIGINT while the second experiment runs: a controlled stop, exit 130, pulse.csv kept, sine.csv
    not written, the sine run's log finalised with the stop."""
    where = scenario(tmp_path, "linear")
    from parapose.emulate.session import EmulatorSession, SessionSettings

    with EmulatorSession(SessionSettings(scenario=str(where), tracker="udp", realtime=False)) as session:
        sections = SECTIONS.replace('robot = "127.0.0.1:9"', f'robot = "{session.robot_address}"')
        path = run_file(tmp_path, sections)
        out = tmp_path / "data"
        command = [
            sys.executable,
            "-m",
            "parapose",
            "identify",
            "record",
            str(path),
            "--out",
            str(out),
            "--joints",
            "2",
        ]
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120.0
        while not (out / "pulse.csv").exists() and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.05)
        time.sleep(1.0)  # into the sine's run
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stdout + stderr
    assert (out / "pulse.csv").is_file() and not (out / "sine.csv").exists()
    assert "sine stopped (stop_requested)" in stderr
    report = json.loads((out / "runs" / "sine-2" / "take-1" / "report.json").read_text())
    assert report["report"]["stop"]["name"] == "stop_requested" and not report["completed"]
    assert os.path.getsize(out / "runs" / "sine-2" / "take-1" / "run.mcap") > 0
