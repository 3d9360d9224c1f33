"""The identification experiments recorded on the robot, through any actuator driver of a run file.

:func:`record_on_robot` drives the thesis's three angle-setpoint experiments (the signals of
:func:`~parapose.identify.synthetic.synthetic_inputs`: ``pulse``, ``sine`` and the held-out
``validation`` chirp + step) about the actuators' angles when the recording starts, joint by joint
(one run per experiment and joint; the others hold) or all the chosen joints together (one run per
experiment), each a joint program of the runtime (:func:`parapose.run.run_joint_program`: a slow ramp
from where the robot stands, the program, a ramp back). Before anything moves, every sample of every
program is checked (:func:`plan_recording`):

- within the joint limits, less the run file's ``joint_limit_margin_deg`` on each side (the margin
  the supervisor allows the measured angles beyond the limits: the response's overshoot has it);
- the closed chain: the model robot's FK of every joint vector converges and is verified (a parallel
  robot moved one joint at a time moves its platform: it must stay assembled);
- a safe joint speed: the response of the run file's nominal actuator model to the program peaks at
  no more than the run file's ``max_joint_speed_deg_s``.

A program that fails is refused with an :class:`~parapose.errors.IdentificationError` naming the
experiment, the joint, the sample and the limit; with ``fit_amplitude`` its amplitude is reduced
instead (bisection, one scale per experiment: its CSV has one setpoint column) and the scale said.

Each experiment becomes one CSV of docs/experiment-file.md (``t_s,setpoint_deg,angle_deg_<j>…``),
relative to the start angles (the setpoint is the signal, each angle the joint's measured angle less
its start angle), row ``k`` the command of tick ``k`` and the actuators' reply to it (their state when
it arrived: the log's angles of tick ``k + 1``; a tick the loop skipped, or a missed reply, is
interpolated from its neighbours and counted). The run logs stay under ``runs/``.
:func:`record_on_emulator` does it all on a fresh robot emulator (``parapose emulate robot``) and
writes its hidden motor models beside the CSVs. An interrupted recording (Ctrl-C, SIGTERM, SIGHUP: a
controlled stop) keeps the CSVs of the experiments completed before it; the interrupted one is not
written.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from ..actuators import LinearMotor, NonlinearMotor, Servo, actuator_set_models, servo_response
from ..actuators.model_file import write_actuator_models
from ..emulate.session import EmulatorSession, SessionSettings
from ..errors import IdentificationError
from ..run import DriverSpec, RunFile, load_driver, run_joint_program
from ..run.log import read_run_log
from ..run.runner import read_start_state
from ..sim.scenario import load_scenario
from .experiment import Experiment, write_experiment
from .synthetic import synthetic_inputs

__all__ = [
    "PlannedExperiment",
    "RecordResult",
    "emulator_truth",
    "plan_recording",
    "record_on_emulator",
    "record_on_robot",
]

_SMALLEST_SCALE = 0.02
"""The smallest amplitude scale ``fit_amplitude`` goes down to (below it an experiment says nothing)."""
_BISECTIONS = 12
_AT_TICK = re.compile(r"\bat tick (\d+)\b")
"""Where an event's message (docs/run-log.md) says its tick."""


@dataclass(frozen=True)
class PlannedExperiment:
    """One experiment's runs, checked: ``name``, the ``groups`` of joints moved together (0-based;
    one group per run), the amplitude ``scale`` of the thesis's signal, ``time_s`` (N,) and the
    scaled ``signal_rad`` (N,)."""

    name: str
    groups: tuple[tuple[int, ...], ...]
    scale: float
    time_s: NDArray[np.float64]
    signal_rad: NDArray[np.float64]

    def program(self, start_rad: NDArray[np.float64], group: tuple[int, ...]) -> NDArray[np.float64]:
        """The joint setpoints (N, 6) of ``group``'s run, rad: the start angles, ``group`` plus the
        signal."""
        return _group_program(start_rad, group, self.signal_rad)


def _group_program(
    start_rad: NDArray[np.float64], group: tuple[int, ...], signal: NDArray[np.float64]
) -> NDArray[np.float64]:
    program = np.tile(start_rad, (signal.size, 1))
    program[:, list(group)] += signal[:, None]
    return program


def _violation(
    run: RunFile, program: NDArray[np.float64], time_s: NDArray[np.float64], signal: NDArray[np.float64]
) -> str | None:
    """What first makes ``program`` unsafe (limits, closed chain, speed), or None."""
    margin = float(run.limits["joint_limit_margin_rad"])
    limits = np.asarray(run.model.joint_limits, dtype=np.float64)
    low, high = limits[:, 0] + margin, limits[:, 1] - margin
    outside = (program < low) | (program > high)
    if outside.any():
        k, j = np.argwhere(outside)[0]
        bound = low[j] if program[k, j] < low[j] else high[j]
        return (
            f"sample {k} (t = {time_s[k]:.3f} s): joint {j + 1} setpoint "
            f"{math.degrees(program[k, j]):.2f} deg is beyond {math.degrees(bound):.2f} deg "
            f"(its joint limit less the {math.degrees(margin):g} deg safety margin)"
        )
    _, ok = run.model.fk(program, strict=False)
    if not np.all(ok):
        k = int(np.argmin(ok))
        return (
            f"sample {k} (t = {time_s[k]:.3f} s): the joint angles "
            f"{np.degrees(program[k]).round(2).tolist()} deg assemble no platform pose of the model robot "
            f"{run.model_name} (its FK fails: the closed chain would break)"
        )
    response = servo_response(_nominal_motor(run), Servo(), time_s, signal)
    speed = np.abs(np.gradient(response.angle, time_s))
    if speed.max() > run.max_joint_speed_rad_s:
        k = int(np.argmax(speed))
        return (
            f"sample {k} (t = {time_s[k]:.3f} s): the nominal actuator's response reaches "
            f"{math.degrees(speed[k]):.1f} deg/s, above max_joint_speed_deg_s = "
            f"{math.degrees(run.max_joint_speed_rad_s):g}"
        )
    return None


def _first_problem(
    run: RunFile,
    start_rad: NDArray[np.float64],
    groups: tuple[tuple[int, ...], ...],
    time_s: NDArray[np.float64],
    signal: NDArray[np.float64],
) -> str | None:
    """The first group's :func:`_violation` with the joints it moves, or None."""
    for group in groups:
        found = _violation(run, _group_program(start_rad, group, signal), time_s, signal)
        if found is not None:
            moved = ", ".join(str(j + 1) for j in group)
            return f"joint{'s' if len(group) > 1 else ''} {moved}: {found}"
    return None


def _nominal_motor(run: RunFile) -> str:
    """The run file's nominal actuator model's kind (the speed check's model)."""
    return str(run.actuator_models.get("kind", "nonlinear"))


def plan_recording(
    run: RunFile,
    start_rad: NDArray[np.float64],
    *,
    joints: Sequence[int] = (1, 2, 3, 4, 5, 6),
    together: bool = False,
    scale: float = 1.0,
    fit_amplitude: bool = False,
    experiments: Sequence[str] = ("pulse", "sine", "validation"),
) -> list[PlannedExperiment]:
    """The experiments' runs about ``start_rad`` ((6,) rad), every sample checked (module docs).

    ``joints`` are 1-based; ``scale`` multiplies the thesis's amplitudes (30° pulse, 20° sine, 15°
    chirp + 10° step).

    Raises
    ------
    IdentificationError
        ``invalid_joints`` (a joint outside 1 … 6, or none), ``invalid_scale``, or ``unsafe_program``
        naming the experiment, joint(s), sample and limit (with ``fit_amplitude``: when even a scale
        of 0.02 fails).
    """
    chosen = sorted(set(int(j) for j in joints))
    if not chosen or any(not 1 <= j <= 6 for j in chosen):
        raise IdentificationError(f"joints {list(joints)}: give joints among 1 … 6", code="invalid_joints")
    if not (math.isfinite(scale) and 0.0 < scale <= 3.0):
        raise IdentificationError(f"scale = {scale}: give a factor in (0, 3]", code="invalid_scale")
    indices = tuple(j - 1 for j in chosen)
    groups = (indices,) if together else tuple((j,) for j in indices)
    signals = synthetic_inputs(run.rate_hz)
    planned = []
    for name in experiments:
        time_s, signal = signals[name]
        found = _first_problem(run, start_rad, groups, time_s, scale * signal)
        chosen_scale = scale
        if found is not None and fit_amplitude:
            low, high = _SMALLEST_SCALE, scale
            if _first_problem(run, start_rad, groups, time_s, low * signal) is None:
                for _ in range(_BISECTIONS):
                    middle = 0.5 * (low + high)
                    fits = _first_problem(run, start_rad, groups, time_s, middle * signal) is None
                    low, high = (middle, high) if fits else (low, middle)
                chosen_scale, found = low, None
        if found is not None:
            hint = (
                "" if fit_amplitude else "; lower --scale, or pass --fit-amplitude to reduce it to what fits"
            )
            raise IdentificationError(
                f"experiment {name} at amplitude scale {scale:g}, {found}{hint}", code="unsafe_program"
            )
        planned.append(PlannedExperiment(name, groups, chosen_scale, time_s, chosen_scale * signal))
    return planned


@dataclass
class RecordResult:
    """What :func:`record_on_robot` did: the ``planned`` experiments, the CSVs ``written`` (name →
    path), the run folders ``runs`` (one per run), ``interpolated`` ticks per experiment (ticks the
    loop skipped), and the experiment ``interrupted`` (its CSV not written) with its ``stop`` and the
    stop ``signal``'s name (``"SIGINT"``…, None when the robot's side stopped it)."""

    out_dir: Path
    planned: list[PlannedExperiment]
    start_rad: NDArray[np.float64]
    written: dict[str, Path] = field(default_factory=dict)
    runs: list[Path] = field(default_factory=list)
    interpolated: dict[str, int] = field(default_factory=dict)
    interrupted: str | None = None
    stop: dict[str, object] | None = None
    signal: str | None = None


def _program_angles(log_path: Path, first: int, samples: int) -> tuple[NDArray[np.float64], int]:
    """The actuators' replies to the program's ``samples`` commands from tick ``first`` on ((samples,
    6) rad: the log's angles of ticks ``first + 1 …``); a reply that is not in the log (a tick the loop
    skipped, or a missed reply: the next tick logs the previous angles again) interpolated from its
    neighbours; and how many were."""
    log = read_run_log(log_path)
    missed = {
        int(found.group(1))
        for event in log.events
        if event.get("name") == "missed_reply" and (found := _AT_TICK.search(str(event.get("message"))))
    }
    replied = np.array([tick - 1 not in missed for tick in log.tick.tolist()], dtype=bool)
    ticks, angles = log.tick[replied], log.joint_angles_rad[replied]
    wanted = np.arange(first + 1, first + 1 + samples)
    columns = [np.interp(wanted, ticks, angles[:, j]) for j in range(6)]
    return np.column_stack(columns), int(samples - np.isin(wanted, ticks).sum())


def record_on_robot(
    run: RunFile,
    out_dir: str | os.PathLike[str],
    *,
    joints: Sequence[int] = (1, 2, 3, 4, 5, 6),
    together: bool = False,
    scale: float = 1.0,
    fit_amplitude: bool = False,
    retries: int = 2,
    max_interpolated: float = 0.002,
    actuators: object = None,
    on_progress: Callable[[str], None] | None = None,
) -> RecordResult:
    """Plan, check and record the experiments on the robot of ``run`` (module docs); write
    ``pulse.csv``, ``sine.csv``, ``validation.csv`` into ``out_dir`` and the runs under
    ``out_dir/runs/<experiment>-<joints>/take-<n>/``. A take whose replies had to be interpolated for
    more than ``max_interpolated`` of its samples (ticks the loop skipped, missed replies: a disturbed
    link or machine) is taken again, up to ``retries`` times; the take with the fewest is kept.

    Raises
    ------
    IdentificationError
        A program is unsafe (nothing moved; see :func:`plan_recording`).
    RunError
        The robot does not answer, reports a fault, or the runtime refused a program.
    """
    if isinstance(retries, bool) or not isinstance(retries, int) or not 0 <= retries <= 10:
        raise IdentificationError(f"retries = {retries!r}: give an integer in 0 … 10", code="invalid_retries")
    say = on_progress or (lambda _line: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    driver = load_driver(run.actuators) if actuators is None else actuators
    start = read_start_state(driver)
    planned = plan_recording(
        run, start, joints=joints, together=together, scale=scale, fit_amplitude=fit_amplitude
    )
    result = RecordResult(out, planned, start)
    for experiment in planned:
        say(
            f"{experiment.name}: amplitude scale {experiment.scale:.3g}, "
            f"{len(experiment.groups)} run(s) of {experiment.time_s[-1]:.1f} s"
        )
        columns: dict[int, NDArray[np.float64]] = {}
        skipped = 0
        for group in experiment.groups:
            label = "-".join(str(j + 1) for j in group)
            fewest, kept = math.inf, np.empty((0, 6))
            for attempt in range(retries + 1):
                folder = out / "runs" / f"{experiment.name}-{label}" / f"take-{attempt + 1}"
                ran = run_joint_program(
                    run,
                    experiment.program(start, group),
                    folder,
                    name=f"{experiment.name} joints {label}",
                    actuators=driver,
                )
                result.runs.append(folder)
                stop = ran.report["stop"]
                if not ran.completed:
                    result.interrupted, result.stop, result.signal = experiment.name, dict(stop), ran.signal
                    say(
                        f"  joints {label}: stopped ({stop['name']}: {stop['message']}); "
                        f"{experiment.name}.csv not written"
                    )
                    return result
                angles, missing = _program_angles(ran.log_path, ran.program_start, experiment.time_s.size)
                if missing < fewest:
                    fewest, kept = missing, angles
                say(
                    f"  joints {label}: take {attempt + 1} done, {missing} replies interpolated, "
                    f"log {ran.log_path}"
                )
                if missing <= max_interpolated * experiment.time_s.size:
                    break
            skipped += int(fewest)
            for j in group:
                columns[j] = kept[:, j] - start[j]
        labels = tuple(str(j + 1) for j in sorted(columns))
        measured = np.column_stack([columns[j] for j in sorted(columns)])
        recorded = Experiment(
            experiment.name,
            experiment.time_s,
            "setpoint",
            experiment.signal_rad,
            labels,
            measured,
            source=os.fspath(run.source),
        )
        notes = (
            f"recorded on the robot: parapose identify record {run.source}, {run.mode} mode, "
            f"{'together' if len(experiment.groups) == 1 and len(labels) > 1 else 'joint by joint'}, "
            f"amplitude scale {experiment.scale:.4g}",
            "angles relative to the start angles (deg): "
            + ", ".join(f"{j + 1}: {math.degrees(start[j]):.4f}" for j in sorted(columns)),
            f"replies interpolated (ticks the loop skipped, missed replies): {skipped}",
        )
        path = out / f"{experiment.name}.csv"
        write_experiment(recorded, path, comments=notes)
        result.written[experiment.name] = path
        result.interpolated[experiment.name] = skipped
    return result


def emulator_truth(scenario: str | os.PathLike[str]) -> tuple[LinearMotor, ...] | tuple[NonlinearMotor, ...]:
    """The six motor models hidden in the robot emulator of ``scenario`` (its ``[actuators]``: the
    given models, or the spread of its seed, as the emulator builds them)."""
    loaded = load_scenario(scenario)
    if loaded.motor_models is not None:
        return cast("tuple[LinearMotor, ...] | tuple[NonlinearMotor, ...]", tuple(loaded.motor_models.motors))
    return actuator_set_models(loaded.motor_kind, loaded.spread, loaded.actuator_seed)


def record_on_emulator(
    run: RunFile,
    out_dir: str | os.PathLike[str],
    scenario: str | os.PathLike[str],
    *,
    python_driver: str | None = None,
    **options: Any,
) -> RecordResult:
    """:func:`record_on_robot` on a fresh robot emulator of ``scenario`` (``parapose emulate robot``, its
    own process; ``run``'s ``[actuators]`` replaced by the UDP link to it, or with ``python_driver``
    (``"FILE.py:Class"``, e.g. ``examples/python_actuator_driver.py:UdpActuatorDriver``) by that
    Python driver built with ``robot=`` the emulator's address), and the emulator's hidden motor
    models written beside the CSVs as ``truth.toml`` (which ``parapose identify`` compares its fit
    with). ``options`` are :func:`record_on_robot`'s."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    truth = emulator_truth(scenario)
    labels = [str(i + 1) for i in range(len(truth))]
    note = f"the hidden motor models of the robot emulator of scenario {os.fspath(scenario)}"
    write_actuator_models(out / "truth.toml", labels, truth, [Servo()] * len(truth), comments=[note])
    settings = SessionSettings(scenario=os.fspath(scenario), tracker="udp", realtime=run.realtime)
    with EmulatorSession(settings) as session:
        link = session.actuators_driver()
        if python_driver is None:
            actuators = DriverSpec("udp", link)
        else:
            actuators = DriverSpec("python", {"driver": python_driver, "options": {"robot": link["robot"]}})
        wired = dataclasses.replace(run, actuators=actuators)
        return record_on_robot(wired, out, **options)
