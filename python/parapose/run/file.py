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

import importlib
import importlib.util
import math
import os
import socket
import stat
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from .._core import ACTUATOR_DRIVER_KINDS, TRACKER_DRIVER_KINDS
from ..drives.settings import canopen_driver_settings
from ..errors import ScenarioError
from ..files.tables import Table, read_text
from ..files.units import DEG, DEG_S, DEG_S2, DEG_S3, HZ, MM, MM_S, MM_S2, MM_S3, MS, US, S, Unit, V
from ..ranges import (
    LATENCY_S,
    LOG_DECIMATION,
    LOOP_RATE_HZ,
    MAX_RUN_SAMPLES,
    MISSED_REPLIES,
    MOVE_ANGULAR_ACCELERATION,
    MOVE_ANGULAR_JERK,
    MOVE_ANGULAR_SPEED,
    MOVE_LINEAR_ACCELERATION,
    MOVE_LINEAR_JERK,
    MOVE_LINEAR_SPEED,
    STOP_PHASE_S,
    TRACKER_RATE_HZ,
    TRACKER_TIMEOUT_S,
)
from ..robot.robot import Robot
from ..sim.controller_file import ControllerConfig, load_controller
from ..sim.metrics import AXES
from ..sim.scenario import (
    Reference,
    read_actuator_models,
    read_reference,
    read_robot,
    read_steady_state_fraction,
    read_trajectory,
)
from ..sim.trajectory import Trajectory, thesis_trajectory
from .drives import dynamixel_settings
from .tracker_keys import mocap_settings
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


@dataclass(frozen=True)
class DriverSpec:
    """A driver as the runtime takes it.

    Attributes
    ----------
    kind : str
        Tracker: ``"serial"``, ``"udp"``, ``"qtm"`` or ``"none"``; actuators: ``"udp"`` or ``"python"``.
    settings : dict
        The core's keys (SI; ``device``, ``baud``, ``angle_unit``, ``bind``, ``robot``), or for a
        Python actuator driver ``{"driver": "path.py:Class" or "module:Class", "options": {...}}``.
    """

    kind: str
    settings: dict[str, Any]


@dataclass(frozen=True)
class MoveLimits:
    """The jerk-limited move to the trajectory's start: per-axis limits (x, y, z in m, angles in rad).

    Attributes
    ----------
    velocity, acceleration, jerk : tuple of 6 float
        m/s, m/s², m/s³ on x, y, z and rad/s, rad/s², rad/s³ on α, β, γ.
    tolerance_m, tolerance_rad : float
        A robot closer than this to the start pose (position, angle) needs no move.
    """

    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    jerk: tuple[float, ...]
    tolerance_m: float
    tolerance_rad: float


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


def _tracker(table: Table) -> tuple[DriverSpec, float, float]:
    kinds = [*TRACKER_DRIVER_KINDS, "none"]
    listed = ", ".join(f'"{k}"' for k in kinds[:-1]) + f' or "{kinds[-1]}"'
    kind = table.text("kind", fix=f"give {listed}", choices=kinds)
    latency = table.number("latency_ms", MS, 35.0e-3, within=LATENCY_S)
    rate = table.number("rate_hz", HZ, 29.0, within=TRACKER_RATE_HZ)
    settings: dict[str, Any] = mocap_settings(table, kind)
    if kind == "serial":
        settings["device"] = table.text("device", fix='give the port, e.g. device = "/dev/ttyUSB0"')
        if not settings["device"].strip():
            raise table.error("device", "wrong_type", 'empty; give the port, e.g. device = "/dev/ttyUSB0"')
        settings["baud"] = table.integer("baud", 115200)
        if settings["baud"] not in BAUD_RATES:
            rates = ", ".join(map(str, BAUD_RATES))
            raise table.error(
                "baud", "out_of_range", f"{settings['baud']} is not a baud rate; use one of {rates}"
            )
        settings["angle_unit"] = table.text("angle_unit", "rad", choices=["rad", "deg"])
    elif kind == "udp":
        settings["bind"] = _address(table, "bind", "0.0.0.0:47100", any_port=True)
    table.finish(None if kind != "none" else 'a tracker of kind "none" has no other key')
    return DriverSpec(kind, {"kind": kind, **settings} if kind != "none" else {}), latency, rate


_MEGABAUD_RATES = (1000000, 1500000, 2000000, 3000000)
BAUD_RATES = (38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, *_MEGABAUD_RATES)
"""The serial tracker's baud rates (the standard ones from 38400 on: the 77-byte frames need that)."""


def split_address(text: str) -> tuple[str, int] | None:
    """``"host:port"`` or ``"[v6 address]:port"`` as ``(host, port)``; None when it is not one."""
    host, colon, port = text.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif ":" in host:  # an IPv6 address needs its brackets
        return None
    if not colon or not host.strip() or not port.isdigit():
        return None
    return host, int(port)


def _address(table: Table, key: str, default: str, *, any_port: bool) -> str:
    """A ``host:port`` address; port 1-65535 (0 too, where it means any free port: a ``bind``)."""
    text = table.text(key, default)
    parsed = split_address(text)
    if parsed is None:
        raise table.error(key, "bad_address", f'{text!r} is not HOST:PORT; write e.g. "{default}"')
    low = 0 if any_port else 1
    if not low <= parsed[1] <= 65535:
        raise table.error(key, "bad_address", f"port {parsed[1]} of {text!r} is not in {low}-65535")
    return text


def _actuators(table: Table, base_dir: Path, step_s: float) -> DriverSpec:
    kind = table.text("kind", "udp", choices=[*ACTUATOR_DRIVER_KINDS, "python", "canopen"])
    if kind == "canopen":  # a Python driver, parapose.drives's (docs/canopen.md)
        return DriverSpec("python", canopen_driver_settings(table, base_dir, step_s))
    if kind == "udp":
        settings = {
            "kind": "udp",
            "robot": _address(table, "robot", "127.0.0.1:9100", any_port=False),
            "bind": _address(table, "bind", "0.0.0.0:0", any_port=True),
        }
        return table.finished(DriverSpec("udp", settings))
    if kind == "dynamixel":
        return table.finished(DriverSpec(kind, dynamixel_settings(table)))
    driver = table.text("driver", fix='give "path/to/driver.py:ClassName" or "package.module:ClassName"')
    where, _, cls = driver.rpartition(":")
    if not cls.isidentifier() or not where:
        raise table.error("driver", "wrong_type", f"{driver!r}: write it as FILE.py:Class or module:Class")
    if where.endswith(".py"):
        where = os.fspath(base_dir / where)
    options = table.table("options").raw()
    return table.finished(DriverSpec("python", {"driver": f"{where}:{cls}", "options": options}))


def _safety(table: Table) -> tuple[dict[str, Any], float]:
    limits = {
        "joint_limit_margin_rad": table.number("joint_limit_margin_deg", DEG, math.radians(2.0), minimum=0.0),
        "max_position_error_m": table.number("max_position_error_mm", MM, 0.02, positive=True),
        "max_angle_error_rad": table.number("max_angle_error_deg", DEG, 0.2, positive=True),
        "tracker_degrade_after_s": table.number("tracker_degrade_after_s", S, 0.2, within=TRACKER_TIMEOUT_S),
        "tracker_stop_after_s": table.number("tracker_stop_after_s", S, 1.0, within=TRACKER_TIMEOUT_S),
        "max_missed_replies": table.integer("max_missed_replies", 2, within=MISSED_REPLIES),
        "voltage_limit_v": table.number("voltage_limit_v", V, 10.0, positive=True, maximum=10.0),
        "hold_s": table.number("hold_s", S, 0.1, within=STOP_PHASE_S),
        "ramp_s": table.number("ramp_s", S, 0.1, within=STOP_PHASE_S),
    }
    if limits["tracker_stop_after_s"] < limits["tracker_degrade_after_s"]:
        raise table.error(
            "tracker_stop_after_s",
            "out_of_range",
            "must be >= tracker_degrade_after_s (degrade first, then stop)",
        )
    limits.update(_motion_limits(table))
    speed = table.number("max_joint_speed_deg_s", DEG_S, math.radians(120.0), positive=True)
    return table.finished(limits), speed


def _motion_limits(table: Table) -> dict[str, Any]:
    """The joint setpoints' rate and oscillation limits: a number, derived from the trajectory when
    absent (None for the core), off (inf) when its ``check_`` key is false."""

    def limit(key: str, unit: Unit, check: str) -> float | None:
        value = table.number(key, unit, math.nan, positive=True)
        if not table.boolean(check, True):
            return math.inf
        return None if math.isnan(value) else value

    return {
        "max_setpoint_rate_rad_s": limit("max_setpoint_rate_deg_s", DEG_S, "check_setpoint_rate"),
        "max_oscillation_rad": limit("max_setpoint_oscillation_deg", DEG, "check_setpoint_oscillation"),
        "oscillation_cutoff_hz": table.number(
            "oscillation_cutoff_hz", HZ, 10.0, positive=True, maximum=1000.0
        ),
        "oscillation_window_s": table.number("oscillation_window_s", S, 0.5, positive=True, maximum=10.0),
    }


def _check_handover(table: Table, limits: MoveLimits, trajectory: Trajectory) -> None:
    """The move arrives with the trajectory's initial velocity and acceleration (no jump at the
    hand-over): refused, naming the key, when they are beyond the move's limits."""
    velocity, acceleration = trajectory.start_rates()
    deg = math.degrees(1.0)
    checks = (
        (
            velocity,
            limits.velocity,
            ("max_speed_mm_s", "mm/s", 1e3),
            ("max_angular_speed_deg_s", "deg/s", deg),
        ),
        (
            acceleration,
            limits.acceleration,
            ("max_acceleration_mm_s2", "mm/s²", 1e3),
            ("max_angular_acceleration_deg_s2", "deg/s²", deg),
        ),
    )
    for rates, bounds, linear, angular in checks:
        over = np.flatnonzero(np.abs(rates) > np.asarray(bounds))
        if over.size:
            axis = int(over[0])
            key, unit, scale = linear if axis < 3 else angular
            raise table.error(
                key,
                "out_of_range",
                f"the trajectory starts at {abs(rates[axis]) * scale:.4g} {unit} on {AXES[axis]}, above "
                f"this limit ({bounds[axis] * scale:.4g} {unit}); the move to the start arrives with the "
                "trajectory's rates, so raise it",
            )


def _move(table: Table, trajectory: Trajectory) -> MoveLimits:
    """The move's limits, refused when the trajectory starts faster than the move may arrive."""

    def six(linear: float, angular: float) -> tuple[float, ...]:
        return (linear,) * 3 + (angular,) * 3

    limits = table.finished(
        MoveLimits(
            velocity=six(
                table.number("max_speed_mm_s", MM_S, 0.02, within=MOVE_LINEAR_SPEED),
                table.number("max_angular_speed_deg_s", DEG_S, math.radians(5.0), within=MOVE_ANGULAR_SPEED),
            ),
            acceleration=six(
                table.number("max_acceleration_mm_s2", MM_S2, 0.1, within=MOVE_LINEAR_ACCELERATION),
                table.number(
                    "max_angular_acceleration_deg_s2",
                    DEG_S2,
                    math.radians(25.0),
                    within=MOVE_ANGULAR_ACCELERATION,
                ),
            ),
            jerk=six(
                table.number("max_jerk_mm_s3", MM_S3, 1.0, within=MOVE_LINEAR_JERK),
                table.number(
                    "max_angular_jerk_deg_s3", DEG_S3, math.radians(250.0), within=MOVE_ANGULAR_JERK
                ),
            ),
            tolerance_m=table.number("tolerance_mm", MM, 0.05e-3, positive=True),
            tolerance_rad=table.number("tolerance_deg", DEG, math.radians(0.005), positive=True),
        ),
    )
    _check_handover(table, limits, trajectory)
    return limits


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
    tracker, latency_s, tracker_rate = _tracker(root.table("tracker", required=True))
    actuators = _actuators(root.table("actuators"), base_dir, step_s)
    limits, max_joint_speed = _safety(root.table("safety"))
    move = _move(root.table("move_to_start"), trajectory)
    log = root.table("log")
    decimation = log.integer("decimation", 1, within=LOG_DECIMATION)
    log.finish()
    metrics = root.table("metrics")
    fraction = metrics.finished(read_steady_state_fraction(metrics))
    references = tuple(t.finished(read_reference(t)) for t in root.tables("reference"))
    view = read_view(root.table("view"))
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


# --- what `parapose run --check` checks beyond the file, without opening a driver ------------------

DRIVER_METHODS = ("read_state", "exchange")
"""The methods a Python actuator driver must have (``docs/actuator-driver.md``)."""


def _refusal(run: RunFile, field: str, code: str, problem: str) -> ScenarioError:
    return ScenarioError(f"{field}: {problem}", field=field, source=run.source, code=code)


def _check_address(run: RunFile, field: str, text: str) -> None:
    """The address's host resolves (numeric addresses and names from the hosts file or DNS)."""
    parsed = split_address(text)
    if parsed is None:  # the reader refused it already; a RunFile built in code may still have one
        raise _refusal(run, field, "bad_address", f"{text!r} is not HOST:PORT")
    host, port = parsed
    try:
        socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as error:
        raise _refusal(
            run, field, "bad_address", f"host {host!r} of {text!r} does not resolve ({error})"
        ) from None


def _check_device(run: RunFile, device: str, field: str, code: str) -> None:
    """The serial device exists and is a character device (a tty, a pty's slave)."""
    try:
        mode = os.stat(device).st_mode
    except OSError as error:
        raise _refusal(run, field, code, f"{device}: {error.strerror}; check the port's name") from None
    if not stat.S_ISCHR(mode):
        raise _refusal(run, field, code, f"{device} is not a character device (a serial port)")


def import_driver_module(where: str) -> ModuleType:
    """The module of a Python actuator driver: ``where`` is a file (``path/to/file.py``) or a module
    (``package.module``) name. Whatever the user's module raises while it imports propagates."""
    if not where.endswith(".py"):
        return importlib.import_module(where)
    spec = importlib.util.spec_from_file_location(Path(where).stem, where)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {where}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _check_driver(run: RunFile, driver: str) -> None:
    """The Python driver's file exists, its module imports and its class has the driver's methods."""
    where, _, name = driver.rpartition(":")
    field = "actuators.driver"
    if where.endswith(".py") and not Path(where).is_file():
        raise _refusal(run, field, "driver_unavailable", f"{where}: no such file")
    try:
        module = import_driver_module(where)
    except Exception as error:  # the user's module: any failure while importing it is a refusal
        raise _refusal(
            run, field, "driver_unavailable", f"{where} does not import ({type(error).__name__}: {error})"
        ) from None
    driver_class = getattr(module, name, None)
    if not isinstance(driver_class, type):
        raise _refusal(run, field, "driver_unavailable", f"{where} has no class {name}")
    missing = [method for method in DRIVER_METHODS if not callable(getattr(driver_class, method, None))]
    if missing:
        raise _refusal(
            run,
            field,
            "driver_unavailable",
            f"class {name} has no method {', '.join(missing)}(); a driver needs read_state(timeout_s) and "
            "exchange(sequence, mode, values, timeout_s) (docs/actuator-driver.md)",
        )


def check_drivers(run: RunFile) -> None:
    """What ``parapose run --check`` checks of the drivers without opening them or moving anything:
    the addresses resolve, the serial device exists and is a character device, a Python driver's file
    exists, imports, and its class has ``read_state`` and ``exchange``.

    Raises
    ------
    ScenarioError
        ``bad_address`` (``tracker.bind``, ``actuators.robot``, ``actuators.bind``),
        ``tracker_unavailable`` (``tracker.device``), ``actuators_unavailable`` (``actuators.device``),
        ``driver_unavailable`` (``actuators.driver``).
    """
    if run.tracker.kind == "serial":
        _check_device(run, run.tracker.settings["device"], "tracker.device", "tracker_unavailable")
    elif run.tracker.kind in ("udp", "natnet", "vrpn", "qtm"):
        key = "bind" if run.tracker.kind == "udp" else "address"
        _check_address(run, f"tracker.{key}", run.tracker.settings[key])
    if run.actuators.kind == "udp":
        _check_address(run, "actuators.robot", run.actuators.settings["robot"])
        _check_address(run, "actuators.bind", run.actuators.settings["bind"])
    elif run.actuators.kind == "dynamixel":
        _check_device(run, run.actuators.settings["device"], "actuators.device", "actuators_unavailable")
    else:
        _check_driver(run, run.actuators.settings["driver"])
