"""Calibration end to end through the runtime and the emulator processes (issue 6, deliverable 3): the
tour is a real run (serial pseudo-terminal tracker, actuators over UDP), the measurements come from its
MCAP log, the validation is against the tracker emulator's truth recording."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from parapose import InvalidInputError, Robot
from parapose.calibrate.drive import EMULATOR_DRIVE, EmulatedCalibration
from parapose.calibrate.emulate import emulate_calibration
from parapose.calibrate.emulators import RUN_FILE, RuntimeSettings
from parapose.cli.main import main
from parapose.run import load_run_file

N_PLAN, N_HELD_OUT = 12, 3
DWELL_S = 1.4
"""Shorter than the default 2 s to keep the test short: about 0.5 s of still samples per pose."""


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> EmulatedCalibration:
    out = tmp_path_factory.mktemp("cal-emulators")
    return emulate_calibration(
        n=N_PLAN,
        validation_n=N_HELD_OUT,
        seed=1,
        drive=dataclasses.replace(EMULATOR_DRIVE, dwell_s=DWELL_S, average_s=DWELL_S / 2),
        emulators=True,
        out_dir=out,
        # A loaded CI machine: no real-time scheduling, and a robot emulator process that may miss
        # many replies in a row without stopping the run.
        runtime=RuntimeSettings(realtime=False),
        experiment_s=0.0,
    )


def test_the_emulated_robot_is_calibrated_through_the_runtime(run: EmulatedCalibration) -> None:
    """thesis-as-built behind the actuator protocol, the ruler model in the runtime, σ = 0.03 mm: the
    calibrated model predicts the true pose of held-out poses far better than the ruler does."""
    validation = run.validation
    assert validation.reference == "true"
    assert validation.samples >= 2  # held-out poses that held still long enough to be measured
    before = np.array(validation.summary()["before"]["max_mm"])  # type: ignore[index]
    after = np.array(validation.summary()["after"]["max_mm"])  # type: ignore[index]
    # Ruler model: a few tenths of a mm (0.47/0.59/0.35 mm seen); calibrated: ~0.01 mm.
    assert before.max() > 0.2, before
    assert after.max() < 0.1, after
    assert np.all(after < before / 4), (before, after)


def test_the_measurements_are_the_logged_angles_with_the_true_pose(run: EmulatedCalibration) -> None:
    """One measurement per plan pose held still; its angles are the potentiometers' (offsets and the
    model error), not the ruler's IK, and its true pose is the emulator's, near the planned one."""
    assert run.data.samples >= N_PLAN - 2 and run.data.true_poses is not None
    ruler = Robot.preset("thesis-ruler")
    assert np.abs(run.data.angles - ruler.ik(run.plan.poses[: run.data.samples])).max() > 1e-3
    # The open-loop tour puts the as-built platform within a millimetre of each planned pose.
    assert run.data.times_s is not None and np.all(np.diff(run.data.times_s) > 0)
    assert np.abs(run.data.true_poses[:, :3] - run.data.poses[:, :3]).max() < 0.2e-3  # tracker noise
    assert run.experiment == {}


def test_the_tour_is_a_run_file_of_the_session(
    run: EmulatedCalibration, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """What ran is on disk: the run file (open-loop, the ruler model, the tour CSV, no real time) and
    its log."""
    folder = next(tmp_path_factory.getbasetemp().glob("cal-emulators*")) / "tour"
    tour = load_run_file(folder / RUN_FILE)
    assert tour.model_name == "thesis-ruler" and tour.controller.name == "open-loop" and not tour.realtime
    assert tour.tracker.kind == "serial" and tour.actuators.kind == "udp"
    assert tour.log_decimation == RuntimeSettings().tour_log_decimation
    assert (folder / "run.mcap").is_file() and (folder.parent / "truth.csv").is_file()


def test_cli_refuses_a_bad_experiment_length_before_starting_anything(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["calibrate", "emulate", "--experiment-s", "500"]) == 2
    assert "--experiment-s" in capsys.readouterr().err


def test_the_emulators_need_a_folder_for_the_runs() -> None:
    with pytest.raises(InvalidInputError, match="out_dir"):
        emulate_calibration(n=N_PLAN, validation_n=N_HELD_OUT, emulators=True)
