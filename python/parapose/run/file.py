"""The run file of ``parapose run`` (``docs/run-file.md``): one experiment on a real (or emulated) robot.

It names the controller's model robot, the controller, the trajectory, the loop, the tracker source,
the actuator I/O, the safety limits, the move to the start and the log, in file units (``_ms``, ``_mm``,
``_deg`` in the key). :func:`load_run_file` validates the whole file — every key, every value, the
robot and controller files it names, the trajectory — before anything is opened or moved, and gives a
:class:`RunFile` in SI units. It reads TOML with :class:`parapose.files.tables.Table`, and the
sections it shares with a scenario file ([robot], [trajectory], the actuator models, [metrics],
[[reference]]) with the scenario's own readers, so a refusal is a
:class:`~parapose.errors.ScenarioError` with the same stable codes, the ``field`` as written in the
file (``"tracker.device"``) and a message that says what to change.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..files.tables import Table, read_text
from ..files.units import HZ, MS, US
from ..ranges import LOG_DECIMATION, LOOP_RATE_HZ, MAX_RUN_SAMPLES
from ..robot.robot import Robot
from ..sim.controller_file import ControllerConfig, load_controller
from ..sim.scenario import (
    Reference,
    read_actuator_models,
    read_reference,
    read_robot,
    read_steady_state_fraction,
    read_trajectory,
)
from ..sim.trajectory import Trajectory, thesis_trajectory
from .driver_check import check_drivers, import_driver_module
from .driver_keys import BAUD_RATES, DriverSpec, read_actuators, read_tracker, split_address
from .safety_keys import MoveLimits, read_move, read_safety
from .setpoint_keys import SetpointSettings, read_setpoint
from .view_keys import ViewSettings, read_view

__all__ = [
    "BAUD_RATES",
    "DriverSpec",
    "MoveLimits",
    "RunFile",
    "check_drivers",
    "import_driver_module",
    "load_run_file",
    "load_run_string",
    "split_address",
]

WAKE_SPIN_US_DEFAULT = 200.0
"""``[loop] wake_spin_us`` when the file does not give it, µs: the loop wakes this long before each
deadline and spins to it. On the reference VM the timer's wake-up lateness had a p99 of ~230 µs (a
halted vCPU's wake-up); 200 µs took the period error's p99 from 44–280 µs to ~5 µs for ~14 % of one
CPU (``benches/bench_run_emulated.py --wake-spin-us``; ``docs/run-file.md``)."""


@dataclass(frozen=True, eq=False)
class RunFile:
    """A validated run file, SI units (see ``docs/run-file.md`` for every key).

    Attributes
    ----------
    name, description, source : str
        The experiment's name (default the file's stem), its description and the file.
    model_name : str
        The model robot as named in the file.
    model : Robot
        The controller's robot (IK, the estimator's FK, the joint limits).
    controller : ControllerConfig
        The controller (and its pose estimator, if it has one).
    actuator_models : dict
        The nominal actuators a model-based controller inverts (the core's ``actuators`` dict).
    trajectory : Trajectory
        The trajectory at the loop rate.
    rate_hz, exchange_timeout_s : float
        The loop's rate and how long an exchange may wait for the actuators' reply.
    mode : {"setpoint", "voltage"}
        What the runtime sends: joint setpoints (the actuators' own servo) or motor voltages.
    realtime : bool
        Ask for SCHED_FIFO and locked memory.
    wake_spin_s : float
        How long before each deadline the loop wakes and spins to it, s (0: it sleeps to the deadline).
    tracker : DriverSpec
        The pose tracker.
    tracker_latency_s, tracker_rate_hz : float
        The tracker's capture-to-arrival latency and its rate (the estimator compensates them).
    actuators : DriverSpec
        The actuator I/O.
    limits : dict
        The supervisor's limits (the core's keys, SI).
    max_joint_speed_rad_s : float
        The trajectory (and the move to the start) is refused before motion above this.
    move : MoveLimits
        The move to the start.
    log_decimation : int
        Log every n-th tick (events and the stop always).
    steady_state_fraction : float
        The last fraction of the trajectory whose mean error is the steady-state error.
    references : tuple of Reference
        Published figures to print beside the run (as in a scenario file).
    view : ViewSettings or None
        The live view (``[view]``, ``run/view_keys.py``), when enabled.
    setpoint : SetpointSettings or None
        A setpoint stream to follow (``[setpoint] source = "stream"``, ``run/setpoint_keys.py``);
        None: the trajectory is played.
    """

    name: str
    description: str
    source: str
    model_name: str
    model: Robot
    controller: ControllerConfig
    actuator_models: dict[str, Any]
    trajectory: Trajectory
    rate_hz: float
    exchange_timeout_s: float
    mode: str
    realtime: bool
    wake_spin_s: float
    tracker: DriverSpec
    tracker_latency_s: float
    tracker_rate_hz: float
    actuators: DriverSpec
    limits: dict[str, Any]
    max_joint_speed_rad_s: float
    move: MoveLimits
    log_decimation: int
    steady_state_fraction: float
    references: tuple[Reference, ...]
    view: ViewSettings | None = None
    setpoint: SetpointSettings | None = None


def _controller(table: Table, base_dir: Path) -> tuple[ControllerConfig, dict[str, Any]]:
    """``[controller]``: ``use`` (a preset or a controller file) and the nominal actuator models."""
    name = table.text("use", fix='give a preset such as "thesis-pi" or a controller .toml file')
    target = name if not name.endswith(".toml") else os.fspath(base_dir / name)
    try:
        config = load_controller(target)
    except ScenarioError as error:
        raise table.error("use", error.code, str(error)) from None
    models = read_actuator_models(table, base_dir)
    if models is None:
        kind = table.text("actuators", "nonlinear", choices=["linear", "nonlinear"])
        nominal: dict[str, Any] = {"kind": kind, "spread": 0.0}
    else:
        nominal = {
            "kind": models.kind,
            "models": [motor.to_array().tolist() for motor in models.motors],
            "sign_epsilon": getattr(models.motors[0], "sign_epsilon", 1e-3),
        }
    return table.finished(config), nominal


def _parse(root: Table, base_dir: Path, default_name: str) -> RunFile:
    head = root.table("experiment")
    name, description = head.text("name", default_name), head.text("description", "")
    head.finish()
    robot = root.table("robot", required=True)
    model_name, model = robot.finished(read_robot(robot, "model", base_dir))
    controller, nominal = _controller(root.table("controller", required=True), base_dir)
    loop = root.table("loop")
    rate_hz = loop.number("rate_hz", HZ, 1000.0, within=LOOP_RATE_HZ)
    step_s = 1.0 / rate_hz
    exchange_timeout_s = loop.number("exchange_timeout_ms", MS, 0.8e-3, positive=True)
    if exchange_timeout_s >= step_s:
        raise loop.error(
            "exchange_timeout_ms",
            "out_of_range",
            f"{exchange_timeout_s * 1e3:g} ms is not shorter than the period ({step_s * 1e3:g} ms)",
        )
    mode = loop.text("mode", "setpoint", choices=["setpoint", "voltage"])
    realtime = loop.boolean("realtime", True)
    wake_spin_s = loop.number("wake_spin_us", US, WAKE_SPIN_US_DEFAULT * 1e-6, minimum=0.0)
    if wake_spin_s >= step_s:
        raise loop.error(
            "wake_spin_us",
            "out_of_range",
            f"{wake_spin_s * 1e6:g} µs is not shorter than the period ({step_s * 1e6:g} µs)",
        )
    loop.finish()
    table = root.table("trajectory", required=True)
    trajectory_name, duration_s, csv = table.finished(
        read_trajectory(table, base_dir, step_s, MAX_RUN_SAMPLES)
    )
    if csv is None:
        trajectory = thesis_trajectory(trajectory_name, duration_s, rate_hz=rate_hz)
    else:
        count = round(duration_s * rate_hz) + 1
        trajectory = Trajectory(csv.name, csv.times[:count], csv.poses[:count])
    tracker, latency_s, tracker_rate = read_tracker(root.table("tracker", required=True))
    actuators = read_actuators(root.table("actuators"), base_dir, step_s)
    limits, max_joint_speed = read_safety(root.table("safety"))
    move = read_move(root.table("move_to_start"), trajectory)
    log = root.table("log")
    decimation = log.integer("decimation", 1, within=LOG_DECIMATION)
    log.finish()
    metrics = root.table("metrics")
    fraction = metrics.finished(read_steady_state_fraction(metrics))
    references = tuple(t.finished(read_reference(t)) for t in root.tables("reference"))
    view = read_view(root.table("view"))
    setpoint = read_setpoint(root.table("setpoint"))
    root.finish()
    return RunFile(
        name=name,
        description=description,
        source=root.source,
        model_name=model_name,
        model=model,
        controller=controller,
        actuator_models=nominal,
        trajectory=trajectory,
        rate_hz=rate_hz,
        exchange_timeout_s=exchange_timeout_s,
        mode=mode,
        realtime=realtime,
        wake_spin_s=wake_spin_s,
        tracker=tracker,
        tracker_latency_s=latency_s,
        tracker_rate_hz=tracker_rate,
        actuators=actuators,
        limits=limits,
        max_joint_speed_rad_s=max_joint_speed,
        move=move,
        log_decimation=decimation,
        steady_state_fraction=fraction,
        references=references,
        view=view,
        setpoint=setpoint,
    )


def load_run_file(path: str | os.PathLike[str]) -> RunFile:
    """Read and validate a run file (paths in it are relative to its folder).

    Raises
    ------
    ScenarioError
        Any refusal: a syntax error, an unknown or missing key, a value out of range, an unknown robot
        or controller, a bad trajectory — with the ``field`` and what to change.
    """
    source = os.fspath(path)
    text = read_text(path, "run", lambda code, message: ScenarioError(message, source=source, code=code))
    return _parse(Table.document(text, source, ScenarioError), Path(path).parent, Path(path).stem)


def load_run_string(text: str, base_dir: str | os.PathLike[str] = ".", name: str = "run") -> RunFile:
    """:func:`load_run_file` of a TOML text (paths relative to ``base_dir``)."""
    return _parse(Table.document(text, "<string>", ScenarioError), Path(base_dir), name)
