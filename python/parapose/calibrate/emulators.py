"""The calibration loop through the real runtime and the emulator processes (issue 6): what a user runs
before touching hardware.

:func:`drive_plan_through_run` writes the plan's tour (:func:`parapose.calibrate.drive.plan_tour`: a
jerk-limited move from home to each pose, a dwell, back) as a CSV trajectory and a run file, and runs it
with :func:`parapose.run.run_experiment` against an :class:`~parapose.emulate.session.EmulatorSession`
(the robot emulator's plant, the tracker emulator's serial frames, actuators over UDP). The
measurements are read back from the run's ``run.mcap`` as
:func:`parapose.calibrate.data.read_measurements` reads them (one per accepted tracker sample taken
while the robot holds still, :func:`parapose.calibrate.logdata.measurements_from_log`, on the log read
once), and grouped by dwell: a pose's measurement is
the mean of its still samples' angles and tracker poses (as the twin loop averages the end of each
dwell), so the potentiometer and tracker noise of one sample do not limit the fit. The true pose (the
tracker emulator's truth recording, read when the session has ended) is attached at each sample's
capture instant and averaged the same way, for validation.

:func:`experiment_through_run` runs a thesis trajectory through the runtime with a model robot and
scores it against the true pose (:func:`parapose.run.metrics.run_metrics`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..emulate.session import EmulatorSession, SessionSettings
from ..emulate.truth import TruthRecording, read_truth
from ..errors import CalibrationError
from ..robot.robot import Robot
from ..run import RunError, RunResult, load_run_file, print_status, run_experiment
from ..run.log import RunLog, read_run_log
from ..run.metrics import RunMetrics, run_metrics
from ..sim.result import SimulationResult
from ..sim.trajectory import Trajectory
from .drive import EMULATOR_DRIVE, DriveSettings, EmulatedCalibration, plan_tour
from .logdata import measurements_from_log
from .measurements import Measurements
from .plan import CalibrationPlan
from .solve import calibrate

__all__ = [
    "RATE_HZ",
    "PlanRun",
    "RuntimeSettings",
    "calibrate_on_emulators",
    "capture_ns",
    "drive_plan_through_run",
    "experiment_through_run",
    "measurements_per_dwell",
    "run_file_text",
    "score",
]

RATE_HZ = 1000.0
"""The runtime's loop rate of every run, Hz (the run file's default)."""

TOUR_CSV = "tour.csv"
"""The tour's CSV trajectory, in the run's folder."""
RUN_FILE = "run.toml"
"""The run file, in the run's folder."""


@dataclass(frozen=True)
class RuntimeSettings:
    """How the runtime runs a tour or an experiment on the emulators (file units where the run file has
    them).

    Attributes
    ----------
    controller : str
        The controller (preset or file) that drives the tour. ``open-loop`` (the ruler model's IK of
        each pose, held by the actuators' servo) by default: the pairs are valid wherever the platform
        is, since the angles are measured, and the joints come to rest; ``thesis-pi`` also holds the
        poses but, with its tracker feedback on a loaded machine (skipped ticks), was seen to oscillate
        and stop the run at a joint limit.
    tour_log_decimation : int
        ``[log] decimation`` of the tour: log every n-th tick (the tracker samples always), which
        keeps the log small and quick to read; the stillness window still has 0.4 s / n ticks.
    realtime : bool
        Ask for SCHED_FIFO and locked memory (``[loop] realtime``); False on a shared machine.
    max_missed_replies : int
        ``[safety] max_missed_replies``: consecutive ticks without the robot's reply before a stop. 500
        (0.5 s): a loaded machine delays the robot emulator's process (50 stopped a 145 s tour on a
        2-core machine shared with builds); on hardware the run file's default (2) applies.
    max_position_error_mm : float
        ``[safety] max_position_error_mm``: the estimate's largest distance from the setpoint, mm.
    """

    controller: str = "open-loop"
    tour_log_decimation: int = 10
    realtime: bool = False
    max_missed_replies: int = 500
    max_position_error_mm: float = 20.0


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    return json.dumps(os.fspath(value))  # a JSON string is a TOML basic string


def run_file_text(
    name: str,
    model: str,
    trajectory: dict[str, Any],
    session: EmulatorSession,
    settings: RuntimeSettings,
    controller: str | None = None,
    log_decimation: int = 1,
) -> str:
    """The run file of one run on ``session``'s emulators: ``model`` (a preset or a robot-file path),
    ``trajectory`` (the ``[trajectory]`` keys: ``csv`` or ``thesis``, ``duration_s``), ``controller``
    (default the settings' one)."""
    tracker = {
        **session.tracker_driver(),
        "latency_ms": session.settings.tracker_latency_s * 1e3,
        "rate_hz": session.settings.tracker_rate_hz,
    }
    tables: dict[str, dict[str, Any]] = {
        "experiment": {"name": name},
        "robot": {"model": model},
        "controller": {"use": controller or settings.controller},
        "trajectory": trajectory,
        "loop": {"rate_hz": RATE_HZ, "realtime": settings.realtime},
        "tracker": tracker,
        "actuators": session.actuators_driver(),
        "safety": {
            "max_missed_replies": settings.max_missed_replies,
            "max_position_error_mm": settings.max_position_error_mm,
        },
        "log": {"decimation": log_decimation},
    }
    return "".join(
        f"[{table}]\n" + "".join(f"{key} = {_toml_value(value)}\n" for key, value in keys.items())
        for table, keys in tables.items()
    )


def _run(out_dir: Path, text: str, must_finish: bool = True) -> RunResult:
    """Write ``out_dir/run.toml`` and run it; with ``must_finish`` a run that does not reach its end
    is a :class:`RunError` (``stopped_early``)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / RUN_FILE
    path.write_text(text, encoding="utf-8")
    run = load_run_file(path)
    result = run_experiment(run, out_dir, figures=False, on_status=print_status(run.trajectory.duration))
    if must_finish and not result.finished:
        stop = result.report["stop"]
        raise RunError(
            f"the run {path} stopped before its end: {stop.get('name')} ({stop.get('message')}); see "
            f"{result.log_path} (parapose runlog) — on a loaded machine raise max_missed_replies",
            code="stopped_early",
        )
    return result


@dataclass(frozen=True)
class PlanRun:
    """A tour driven through the runtime, before its truth is known.

    Attributes
    ----------
    result : RunResult
        The run (its ``log_path`` is the MCAP log).
    dwell_ends_s : ndarray, shape (P,)
        When each pose's dwell ends, s of the tour's trajectory time.
    dwell_s : float
        The dwell's length, s.
    """

    result: RunResult
    dwell_ends_s: NDArray[np.float64]
    dwell_s: float

    @cached_property
    def log(self) -> RunLog:
        """The run's MCAP log (read once; a log cut short is read as far as it goes)."""
        return read_run_log(self.result.log_path, strict=False)

    def samples(self) -> Measurements:
        """The run's measurements, one per still tracker sample (``times_s`` on the run's tick time,
        from the start of the move to the tour's start): what
        :func:`~parapose.calibrate.data.read_measurements` gives for the log, from the log read once."""
        return measurements_from_log(self.log)

    @property
    def trajectory_start_s(self) -> float:
        """Tick time of the tour's first sample (after the move to the start), s."""
        return self.result.plan.trajectory_start / self.result.run.rate_hz


def drive_plan_through_run(
    tour: Trajectory,
    dwell_ends_s: Sequence[float],
    dwell_s: float,
    model: str,
    session: EmulatorSession,
    out_dir: str | os.PathLike[str],
    settings: RuntimeSettings = RuntimeSettings(),
) -> PlanRun:
    """Write ``tour`` (the plan's moves and dwells) as ``out_dir/tour.csv`` and a run file with
    ``model`` as the controller's robot, and run it on ``session``'s emulators.

    Raises
    ------
    RunError
        ``stopped_early`` (the run did not reach the tour's end), or the runtime refused the run.
    UnreachablePoseError
        The tour is not feasible on ``model`` (nothing moved).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # Full precision (m, rad): the dwells must hold the planned pose exactly.
    tour.to_csv(out / TOUR_CSV, length_unit="m", angle_unit="rad")
    trajectory = {"csv": TOUR_CSV, "duration_s": tour.duration}
    text = run_file_text(
        "calibration-tour", model, trajectory, session, settings, log_decimation=settings.tour_log_decimation
    )
    return PlanRun(_run(out, text), np.asarray(dwell_ends_s, dtype=np.float64), dwell_s)


def capture_ns(log: RunLog, times_s: NDArray[np.float64]) -> NDArray[np.int64]:
    """The ``CLOCK_MONOTONIC`` instants (ns) of tick times ``times_s`` (s) of a run's log: the inverse
    of the interpolation :func:`parapose.calibrate.logdata.measurements_from_log` gives a sample's time
    with (both linear on the same running ticks)."""
    log = log.running()
    monotonic = log.require_monotonic()
    offset = np.interp(times_s, log.time_s, (monotonic - monotonic[0]).astype(np.float64))
    return monotonic[0] + np.round(offset).astype(np.int64)


def measurements_per_dwell(
    plan_run: PlanRun, truth: TruthRecording | None = None, min_samples: int = 3
) -> tuple[Measurements, NDArray[np.int64]]:
    """One measurement per pose whose dwell has ``min_samples`` still samples: the mean of their
    angles, tracker poses and (with ``truth``) true poses at their capture instants; and the poses'
    indices into the plan (P,).

    Raises
    ------
    CalibrationError
        ``no_still_samples``: no pose has enough still samples (dwell too short for the stillness
        window of :mod:`parapose.calibrate.logdata`).
    """
    samples = plan_run.samples()
    assert samples.times_s is not None
    tour_times = samples.times_s - plan_run.trajectory_start_s
    true = None if truth is None else truth.at(capture_ns(plan_run.log, samples.times_s))
    rows: list[tuple[int, NDArray[np.bool_]]] = []
    for index, end in enumerate(plan_run.dwell_ends_s):
        window = (tour_times > end - plan_run.dwell_s) & (tour_times <= end + 1e-9)
        if np.count_nonzero(window) >= min_samples:
            rows.append((index, window))
    if not rows:
        raise CalibrationError(
            f"{plan_run.result.log_path}: no pose has {min_samples} still tracker samples in its "
            f"{plan_run.dwell_s} s dwell ({samples.samples} still samples in all); lengthen the dwell",
            code="no_still_samples",
        )

    def mean(values: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.array([values[window].mean(axis=0) for _, window in rows])

    data = Measurements.from_arrays(
        mean(samples.angles),
        mean(samples.poses),
        np.array([plan_run.dwell_ends_s[index] for index, _ in rows]),
        None if true is None else mean(true),
        source=f"{plan_run.result.log_path} (mean of each dwell's still samples)",
    )
    return data, np.array([index for index, _ in rows], dtype=np.int64)


def experiment_through_run(
    model: str,
    session: EmulatorSession,
    out_dir: str | os.PathLike[str],
    trajectory: str = "thesis-experiment",
    duration_s: float = 15.0,
    settings: RuntimeSettings = RuntimeSettings(),
    controller: str | None = None,
) -> RunResult:
    """Run the thesis ``trajectory`` for ``duration_s`` with ``model`` (a preset or robot-file path)
    on ``session``'s emulators (``controller`` replaces the settings' one), every tick logged. A run
    that stops before its end is returned (its metrics cover what ran; ``report["stop"]`` says why)."""
    spec = {"thesis": trajectory, "duration_s": duration_s}
    text = run_file_text(trajectory, model, spec, session, settings, controller)
    return _run(Path(out_dir), text, must_finish=False)


def score(result: RunResult, truth: TruthRecording) -> RunMetrics:
    """The run's metrics against the true pose (its run file's steady-state fraction)."""
    return run_metrics(
        read_run_log(result.log_path), truth, steady_state_fraction=result.run.steady_state_fraction
    )


def _split(
    measured: tuple[Measurements, NDArray[np.int64]], n: int
) -> tuple[Measurements, Measurements, NDArray[np.int64]]:
    """The measurements of the tour's first ``n`` poses (the plan) and of the rest (held out), and the
    plan poses measured.

    Raises
    ------
    CalibrationError
        ``too_few_poses``: fewer than half the plan, or no held-out pose, was measured.
    """
    data, index = measured
    plan, held = index < n, index >= n

    def part(mask: NDArray[np.bool_], what: str) -> Measurements:
        return Measurements.from_arrays(
            data.angles[mask],
            data.poses[mask],
            None if data.times_s is None else data.times_s[mask],
            None if data.true_poses is None else data.true_poses[mask],
            source=f"{data.source}, {what}",
        )

    if np.count_nonzero(plan) < max(1, n // 2) or not held.any():
        raise CalibrationError(
            f"{data.source}: {np.count_nonzero(plan)} of {n} plan poses and {np.count_nonzero(held)} "
            "held-out poses held still long enough to be measured; lengthen the dwell (--dwell)",
            code="too_few_poses",
        )
    return part(plan, "plan poses"), part(held, "held-out poses"), index[plan]


def calibrate_on_emulators(
    ruler: Robot,
    model_name: str,
    plan: CalibrationPlan,
    validation_poses: NDArray[np.float64],
    out_dir: str | os.PathLike[str],
    *,
    scenario: str = "thesis-experiment",
    seed: int = 1,
    drive: DriveSettings = EMULATOR_DRIVE,
    runtime: RuntimeSettings = RuntimeSettings(),
    controllers: Sequence[str] = ("thesis-pi", "parapose-cascade"),
    trajectory: str = "thesis-experiment",
    experiment_s: float = 15.0,
    say: Callable[[str], None] = lambda _: None,
) -> EmulatedCalibration:
    """Drive ``scenario``'s robot emulator (its plant) through the plan poses and then the held-out
    ones in one tour with ``model_name`` (``ruler``: a preset or a robot file) as the controller's model,
    calibrate on the plan's measurements, run the thesis ``trajectory`` for ``experiment_s`` with the
    ruler and the calibrated model per controller (none when ``experiment_s`` is 0), and once the
    emulators have stopped (the truth recording is complete) validate against the true pose and score
    the experiment runs. Writes each run into a folder of ``out_dir`` and ``out_dir/truth.csv``.

    Raises
    ------
    CalibrationError
        ``no_still_samples``, ``too_few_poses`` (too few poses held still to be measured).
    RunError
        ``stopped_early``: a run did not reach its end.
    EmulatorSessionError
        An emulator process did not start.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    truth_path = out / "truth.csv"
    n = plan.poses.shape[0]
    poses = np.vstack([plan.poses, validation_poses])
    tour, dwell_ends = plan_tour(ruler.home, poses, RATE_HZ, drive)
    session_settings = SessionSettings(
        scenario=scenario, tracker_seed=seed, record_truth=truth_path, realtime=runtime.realtime
    )
    runs: dict[str, dict[str, RunResult]] = {}
    say(f"starting the robot emulator ({scenario}) and the tracker emulator")
    with EmulatorSession(session_settings) as session:
        say(
            f"running the calibration tour: {poses.shape[0]} poses, {tour.duration:.1f} s, "
            f"model {model_name}, controller {runtime.controller}"
        )
        plan_run = drive_plan_through_run(
            tour, dwell_ends, drive.dwell_s, model_name, session, out / "tour", runtime
        )
        data, held_out, _ = _split(measurements_per_dwell(plan_run), n)
        say(f"calibrating from {data.samples} poses ({plan_run.result.log_path})")
        result = calibrate(ruler, data.angles, data.poses, source=data.source)
        calibrated_path = out / "calibrated.toml"
        calibrated_path.write_text(result.to_toml(), encoding="utf-8")
        for controller in controllers if experiment_s > 0 else ():
            runs[controller] = {}
            for label, model in (("ruler", model_name), ("calibrated", os.fspath(calibrated_path))):
                say(f"{scenario} for {experiment_s:g} s with {controller}, {label} model")
                folder = out / f"experiment-{controller}-{label}"
                runs[controller][label] = experiment_through_run(
                    model, session, folder, trajectory, experiment_s, runtime, controller
                )
    say(f"validating against the true pose ({truth_path})")
    truth = read_truth(truth_path)
    data, held_out, _ = _split(measurements_per_dwell(plan_run, truth), n)
    validation = result.validate(held_out, reference="true")
    experiment: dict[str, dict[str, SimulationResult | RunMetrics]] = {
        controller: {label: score(run, truth) for label, run in by_model.items()}
        for controller, by_model in runs.items()
    }
    return EmulatedCalibration(plan, validation_poses, data, held_out, result, validation, experiment)
