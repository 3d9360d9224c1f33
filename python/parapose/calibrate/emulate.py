"""The whole calibration loop on the digital twin: plan, drive the emulated as-built robot through the
plan, record, calibrate, validate, and run the experiment with the model before and after.

The robot is the twin of a scenario (default ``thesis-experiment``: plant ``thesis-as-built`` with
seeded potentiometer zero offsets, nonlinear motors, the 29 Hz C-Track model with its noise) whose
controller believes the nominal robot (default the ruler model, ``thesis-ruler``). The plan is driven
with jerk-limited moves and a dwell at each pose; a measurement is the mean, over the end of the
dwell, of the potentiometer angles and of the tracker's pose — what a calibration routine on the real
robot records. The twin also knows the true pose, so the calibrated model is validated against it on
held-out poses (the thesis's table 5.5 measured against the tracker instead).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from ..errors import CalibrationError, InvalidInputError
from ..robot.robot import Robot
from ..sim.result import SimulationResult
from ..sim.scenario import Scenario, load_scenario
from ..sim.simulation import simulate
from .drive import EMULATOR_DRIVE, TWIN_DRIVE, DriveSettings, EmulatedCalibration, plan_tour
from .emulators import RuntimeSettings, calibrate_on_emulators
from .measurements import Measurements
from .plan import CalibrationPlan, PlanLimits, plan_poses, sample_candidates
from .solve import calibrate

if TYPE_CHECKING:
    from ..run.metrics import RunMetrics

EMULATION_PLAN_LIMITS = PlanLimits(min_margin=0.4, limit_margin_rad=math.radians(20.0))
"""The plan's feasibility margins when the robot is not its model: IK margin 0.4 and 20° inside the
joint limits, since a ruler model's millimetres of link error move an angle near its limit by several
degrees and can put a pose the model reaches out of the robot's reach (with the defaults, 0.1 and 5°,
the as-built twin cannot reach some poses planned on the ruler model)."""

__all__ = [
    "EMULATION_PLAN_LIMITS",
    "drive_plan",
    "emulate_calibration",
]


def drive_plan(
    scenario: Scenario,
    poses: NDArray[np.float64],
    drive: DriveSettings = TWIN_DRIVE,
    seed: int | None = None,
) -> tuple[Measurements, SimulationResult]:
    """Drive the scenario's twin through ``poses`` (N, 6) and record one measurement per pose.

    Returns the measurements (angles from the potentiometers, poses from the tracker, the twin's true
    poses) and the run itself.
    """
    rate_hz = 1.0 / scenario.step_s
    trajectory, dwell_ends = plan_tour(
        scenario.model.home, np.asarray(poses, dtype=np.float64), rate_hz, drive
    )
    tour = dataclasses.replace(
        scenario, csv_trajectory=trajectory, duration_s=trajectory.duration, disturbances=()
    )
    result = simulate(tour, controller=drive.controller, seed=seed)
    if result.status != "completed":
        raise RuntimeError(f"driving the calibration plan stopped: {result.message}")
    assert result.time is not None and result.joint_measured is not None
    assert result.pose_measured is not None and result.pose_true is not None
    windows = [(result.time > end - drive.average_s) & (result.time <= end + 1e-9) for end in dwell_ends]
    mean = lambda signal: np.array([signal[window].mean(axis=0) for window in windows])  # noqa: E731
    data = Measurements.from_arrays(
        mean(result.joint_measured),
        mean(result.pose_measured),
        np.array(dwell_ends),
        mean(result.pose_true),
        source=f"twin of {scenario.name}",
    )
    return data, result


def _plan_poses(
    ruler: Robot, n: int, validation_n: int, seed: int, limits: PlanLimits, say: Callable[[str], None]
) -> tuple[CalibrationPlan, NDArray[np.float64]]:
    """The calibration plan and the held-out poses (feasible random poses of the plan's box)."""
    say(f"planning {n} calibration and {validation_n} held-out poses on {ruler.name}")
    plan = plan_poses(ruler, n, seed=seed, limits=limits)
    validation_poses = sample_candidates(ruler, 50 * validation_n, seed + 1, limits)[0][:validation_n]
    if validation_poses.shape[0] < validation_n:
        raise CalibrationError(
            f"only {validation_poses.shape[0]} feasible held-out poses found for the {validation_n} asked; "
            "ask for fewer (--validation-n)",
            code="infeasible_plan",
        )
    return plan, validation_poses


def emulate_calibration(
    scenario: str | Scenario = "thesis-experiment",
    nominal: str | Robot = "thesis-ruler",
    *,
    n: int = 60,
    validation_n: int = 30,
    seed: int = 1,
    drive: DriveSettings | None = None,
    limits: PlanLimits = EMULATION_PLAN_LIMITS,
    controllers: tuple[str, ...] = ("thesis-pi", "parapose-cascade"),
    progress: Callable[[str], None] | None = None,
    emulators: bool = False,
    out_dir: str | os.PathLike[str] | None = None,
    runtime: RuntimeSettings | None = None,
    experiment_s: float = 15.0,
) -> EmulatedCalibration:
    """Plan on ``nominal``, drive the twin of ``scenario`` (its plant, actuators and tracker, with
    ``nominal`` as the controller's model), calibrate, validate on held-out poses, and run the
    scenario's own trajectory with the ruler and the calibrated model for each of ``controllers``.

    With ``emulators``, the robot and tracker emulator processes with the runtime take the twin's
    place (:func:`parapose.calibrate.emulators.calibrate_on_emulators`: the runs go into ``out_dir``,
    with ``runtime``'s settings; the experiment runs ``experiment_s`` of the trajectory, none for 0).
    ``drive`` defaults to :class:`DriveSettings` on the twin and to :data:`EMULATOR_DRIVE` on the
    emulators.
    """
    if emulators and out_dir is None:
        raise InvalidInputError(
            "emulate_calibration(emulators=True) needs out_dir: the folder the runs and the truth "
            "recording are written to"
        )
    say = progress or (lambda _: None)
    base = load_scenario(scenario)
    ruler = nominal if isinstance(nominal, Robot) else Robot.preset(nominal)
    plan, validation_poses = _plan_poses(ruler, n, validation_n, seed, limits, say)
    if emulators:
        assert out_dir is not None
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        if isinstance(nominal, str):
            model_name = nominal
        else:  # the runtime reads its model from a robot file
            model_name = os.fspath(out / "nominal.toml")
            Path(model_name).write_text(ruler.to_toml(), encoding="utf-8")
        return calibrate_on_emulators(
            ruler,
            model_name,
            plan,
            validation_poses,
            out,
            scenario=scenario if isinstance(scenario, str) else base.name,
            seed=seed,
            drive=drive or EMULATOR_DRIVE,
            runtime=runtime or RuntimeSettings(),
            controllers=controllers,
            trajectory=base.trajectory_name,
            experiment_s=experiment_s,
            say=say,
        )
    twin = dataclasses.replace(base, model=ruler)
    say(f"driving the twin of {base.name} through the plan")
    data, _ = drive_plan(twin, plan.poses, drive or DriveSettings(), seed=seed)
    held_out, _ = drive_plan(twin, validation_poses, drive or DriveSettings(), seed=seed + 1)
    say("calibrating")
    result = calibrate(ruler, data.angles, data.poses, source=data.source)
    validation = result.validate(held_out, reference="true")
    calibrated = cast(Robot, result.robot)  # the calibration of a 6-RSS nominal is a 6-RSS robot
    experiment: dict[str, dict[str, SimulationResult | RunMetrics]] = {}
    for controller in controllers:
        say(f"{base.name} with {controller}: ruler and calibrated model")
        experiment[controller] = {
            label: simulate(dataclasses.replace(base, model=robot), controller=controller, record=False)
            for label, robot in (("ruler", ruler), ("calibrated", calibrated))
        }
    return EmulatedCalibration(plan, validation_poses, data, held_out, result, validation, experiment)


def experiment_rows(run: EmulatedCalibration) -> list[list[Any]]:
    """Rows (controller, model, steady state x, y, z mm) of the experiment comparison."""
    rows = []
    for controller, results in run.experiment.items():
        for label, result in results.items():
            metrics = result.metrics
            if metrics is None:  # a RunMetrics without a truth recording; never built here
                raise InvalidInputError(
                    f"the {controller} run with the {label} model has no true-pose metrics (score it with "
                    "the truth recording)"
                )
            rows.append([controller, label, *(metrics[axis]["steady_state"] for axis in ("x", "y", "z"))])
    return rows
