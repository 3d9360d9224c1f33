"""Calibration end to end on the digital twin (issue 6's emulated loop, in process; `--twin`)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from parapose import Robot
from parapose.calibrate.emulate import emulate_calibration
from parapose.cli.main import main


@pytest.fixture(scope="module")
def run():  # type: ignore[no-untyped-def]
    return emulate_calibration(n=60, validation_n=20, seed=1, controllers=("parapose-cascade",))


def test_the_twin_is_calibrated_to_the_target(run) -> None:  # type: ignore[no-untyped-def]
    """thesis-as-built with zero offsets, driven through the plan, seen by the 29 Hz tracker with
    σ = 0.03 mm: from the ruler model's fraction of a millimetre to ≤ 0.05 mm on held-out poses."""
    validation = run.validation
    assert validation.reference == "true" and validation.samples == 20
    before = validation.summary()["before"]["max_mm"]
    after = validation.summary()["after"]["max_mm"]
    assert min(before) > 0.3, before
    assert max(after) <= 0.05, after


def test_the_calibrated_model_beats_the_ruler_on_the_experiment(run) -> None:  # type: ignore[no-untyped-def]
    """The cascade's estimator learns the model's error along the trajectory (its offset's slopes),
    so both models end within 0.1 mm; the calibrated one is right before anything is learnt, which
    the time-weighted error shows (ITAE: 0.71 / 0.70 / 0.70 of the ruler's when measured)."""
    results = run.experiment["parapose-cascade"]
    for axis in ("x", "y", "z"):
        calibrated, ruler = results["calibrated"].metrics[axis], results["ruler"].metrics[axis]
        assert calibrated["itae"] < 0.85 * ruler["itae"], (axis, calibrated, ruler)
        assert calibrated["steady_state"] <= 0.1 and ruler["steady_state"] <= 0.1, (axis, calibrated, ruler)


def test_the_measurements_come_from_the_loop_not_the_plan(run) -> None:  # type: ignore[no-untyped-def]
    """The angles are the potentiometers' (zero offsets included), not the plan's IK."""
    ruler = Robot.preset("thesis-ruler")
    planned = ruler.ik(run.plan.poses)
    assert abs(run.data.angles - planned).max() > 1e-3  # offsets of up to 0.5 deg and the model error
    assert run.data.true_poses is not None


def test_cli_emulate_writes_a_robot_file_and_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cal"
    code = main(
        ["calibrate", "emulate", "--twin", "--n", "40", "--validation-n", "10", "--out", str(out), "--json"]
    )
    assert code == 0, capsys.readouterr().err
    report = json.loads(capsys.readouterr().out)
    assert report["validation"]["samples"] == 10
    assert len(report["experiment_steady_state_mm"]) == 4
    robot = Robot.from_toml(out / "calibrated.toml")
    assert robot.ik(robot.home).shape == (6,)
    assert (out / "data.csv").is_file() and (out / "residuals.png").is_file()


def test_cli_emulate_refuses_a_bad_dwell(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["calibrate", "emulate", "--dwell", "0"]) == 2
    assert "--dwell" in capsys.readouterr().err
