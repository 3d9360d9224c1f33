# Hand-written stub of the Rust extension `parapose._core`; `make lint` checks it with mypy stubtest.
# SI units throughout (m, rad, s). Shapes in comments. Use the `parapose` API, not this module.

from collections.abc import Sequence
from typing import Any, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ActuatorError",
    "KinematicsError",
    "ModelError",
    "RobotModel",
    "__version__",
    "actuator_defaults",
    "check_motor",
    "check_servo",
    "motor_error_norms",
    "motor_responses",
    "motor_servo_response",
    "motor_spread_six",
    "motor_voltage_response",
    "nonlinear_motor_limits",
    "thesis_trajectory",
    "thesis_trajectory_duration",
    "thesis_trajectory_names",
]

__version__: str

class ModelError(ValueError):
    """A robot description was refused. args: (code, leg (0-based) or None, field, message)."""

class KinematicsError(ValueError):
    """A pose-level quantity is undefined. args: (code, leg (0-based) or None, message)."""

_F64 = NDArray[np.float64]

@final
class RobotModel:
    """A validated, immutable 6-RSS robot (SI units)."""

    def __new__(
        cls,
        base_joints: _F64,  # (6, 3) m
        crank_axes: _F64,  # (6, 3)
        crank_references: _F64,  # (6, 3)
        theta0: _F64,  # (6,) rad
        l_z: _F64,  # (6,) m
        l_bt: _F64,  # (6,) m
        l_at: _F64,  # (6,) m
        platform_joints: _F64,  # (6, 3) m
        joint_limits: _F64,  # (6, 2) rad
        ik_branch: NDArray[np.int8],  # (6,) +1, -1, or 0 = pick at home
        home: _F64,  # (6,)
        tool: _F64 | None = None,  # (6,)
    ) -> RobotModel: ...
    @staticmethod
    def builtin_thesis() -> RobotModel: ...
    def ik(self, poses: _F64) -> tuple[_F64, _F64, NDArray[np.uint8]]: ...
    def fk(
        self,
        angles: _F64,
        guess: _F64,
        chained: bool = True,
        max_iterations: int = 50,
        tolerance_m: float = 1e-14,
        verify_tolerance_rad: float = 1e-9,
    ) -> tuple[_F64, NDArray[np.uint32], NDArray[np.uint8]]: ...
    def jacobians(self, pose: _F64) -> tuple[_F64, _F64, _F64]: ...
    def assess(self, poses: _F64) -> tuple[_F64, _F64, NDArray[np.uint8], _F64, _F64]: ...
    def singularity(
        self, pose: _F64, serial_margin: float = 1e-6, parallel_condition: float = 1e6
    ) -> tuple[int, list[bool], float, float]: ...
    def check_trajectory(
        self,
        poses: _F64,
        times: _F64 | None = None,
        min_margin: float = 0.0,
        max_condition: float = ...,
        max_joint_speed: float = ...,
    ) -> dict[str, Any]: ...
    def platform_points(self, pose: _F64) -> _F64: ...
    def crank_tips(self, theta: _F64) -> _F64: ...
    @property
    def base_joints(self) -> _F64: ...
    @property
    def platform_joints(self) -> _F64: ...
    @property
    def crank_axes(self) -> _F64: ...
    @property
    def crank_references(self) -> _F64: ...
    @property
    def crank_lengths(self) -> _F64: ...
    @property
    def coupler_lengths(self) -> _F64: ...
    @property
    def crank_offsets(self) -> _F64: ...
    @property
    def theta0(self) -> _F64: ...
    @property
    def joint_limits(self) -> _F64: ...
    @property
    def ik_branch(self) -> NDArray[np.int8]: ...
    @property
    def home(self) -> _F64: ...
    @property
    def tool(self) -> _F64 | None: ...
    @property
    def platform_radius(self) -> float: ...

def thesis_trajectory_names() -> list[str]: ...
def thesis_trajectory_duration(name: str) -> float: ...
def thesis_trajectory(name: str, times: _F64) -> _F64: ...

# --- actuators (crates/parapose-py/src/actuator.rs) ----------------------------------------------
# A motor is (kind, params, sign_epsilon): "linear" with [K, J, b, L, R] or "nonlinear" with
# [K1, ..., K8] and sign_epsilon rad/s (unused by the linear model). A servo is
# (kp V/rad, kd V s/rad, voltage_limit V, derivative_filter_tau s).

class ActuatorError(ValueError):
    """An actuator model, servo or response was refused.

    args: (code, parameter or None, sample index or None, message).
    """

def actuator_defaults() -> dict[str, Any]: ...
def check_motor(kind: str, params: list[float], sign_epsilon: float) -> None: ...
def check_servo(servo: tuple[float, float, float, float]) -> None: ...
def nonlinear_motor_limits(params: list[float], sign_epsilon: float, kp: float) -> tuple[float, float]: ...
def motor_spread_six(
    kind: str, params: list[float], sign_epsilon: float, fraction: float, seed: int
) -> _F64: ...  # (6, P)
def motor_voltage_response(
    kind: str,
    params: list[float],
    sign_epsilon: float,
    initial_state: tuple[float, float, float],  # (rad, rad/s, A)
    dt_s: float,
    substeps: int,
    voltages: _F64,  # (N,) V
) -> _F64: ...  # (N,) rad
def motor_servo_response(
    kind: str,
    params: list[float],
    sign_epsilon: float,
    servo: tuple[float, float, float, float],
    initial_angle: float,
    dt_s: float,
    substeps: int,
    setpoints: _F64,  # (N,) rad
) -> tuple[_F64, _F64]: ...  # angles (N,) rad, voltages (N,) V

# Batches of candidate actuators over one experiment (identification populations), all cores:
#   params (K, 5) linear [K, J, b, L, R] or (K, 8) nonlinear [K1..K8], C-contiguous, unvalidated (a
#   refused or diverging row gets `penalty`); servos (K, 4) or (1, 4) (kp, kd, voltage_limit, tau) or
#   None for input_kind "voltage"; input (N,) V or rad ("setpoint"), measured (N,) rad.
def motor_error_norms(
    kind: str,
    params: _F64,
    sign_epsilon: float,
    servos: _F64 | None,
    input_kind: str,
    initial_angle: float,
    dt_s: float,
    substeps: int,
    input: _F64,
    measured: _F64,
    penalty: float,
) -> _F64: ...  # (K,) rad
def motor_responses(
    kind: str,
    params: _F64,
    sign_epsilon: float,
    servos: _F64 | None,
    input_kind: str,
    initial_angle: float,
    dt_s: float,
    substeps: int,
    input: _F64,
) -> tuple[_F64, list[str | None]]: ...  # (K, N) rad (NaN rows where refused), per row None or a code

# --- simulator and metrics (crates/parapose-py/src/sim.rs) -----------------------------------------
# One closed-loop run per step dt (s): IK_model(setpoint) -> controller -> servo -> motor (RK4) ->
# FK_plant -> (+ disturbance) -> estimate (ideal or tracker, + measurement noise). Plain inputs:
#   setpoints             (N + 1, 6) float64, one pose (x, y, z m, alpha, beta, gamma rad) per step.
#   model                 the controller's robot (default: the plant).
#   controller            a preset name ("open-loop", "thesis-pid", "thesis-ga-pid", "thesis-pi"), or
#                         {"kind": "open-loop"} | {"kind": "pid", "kp", "ki" 1/s, "kd" s,
#                         "derivative_filter_s"} | {"kind": "filtered-pi", "kp", "ki" (number or 6),
#                         "filter_time_constant_s", "filter_target": "measurement" | "error"}, each
#                         also with "output_limits" (min, max) rad, "max_rate" rad/s,
#                         "anti_windup" ("clamping" | "none" | tracking time s), "start"
#                         ("bumpless" | "cold"). Default open loop.
#   actuators             {"kind": "linear" | "nonlinear", "params" ([K, J, b, L, R] or [K1..K8],
#                         default nominal), "sign_epsilon" rad/s, "spread" (relative, default 0),
#                         "models" ((6, P): one parameter row per actuator, instead of a spread),
#                         "seed", "servo" (kp V/rad, kd V s/rad, voltage_limit V, tau s),
#                         "sensor" (quantisation_step rad, noise_sigma rad), "zero_offset_bound"
#                         (rad: potentiometer zero offsets drawn uniformly in +-bound, seeded)}.
#                         Default six nominal linear motors, nominal servo, ideal sensor.
#   feedback              None | "ideal" | "tracker" (29 Hz, 35 ms, sigma 0.03 mm / 0.05 mrad,
#                         1e-7 quantisation) | {"rate_hz", "latency_s", "phase_s",
#                         "position_sigma_m", "angle_sigma_rad", "dropout", "position_step_m",
#                         "angle_step_rad"} over those defaults.
#   measurement_noise     None | "thesis" (variance 0.5 mm^2, 0.5 mrad^2) | {"position_sigma_m",
#                         "angle_sigma_rad"} | {"position_variance_m2", "angle_variance_rad2"}.
#   disturbances          None | "thesis" (+2 mm on x, y, z at 6 s and again at 8 s) |
#                         [(time_s, (dx, dy, dz m, dalpha, dbeta, dgamma rad)), ...].
#   seed                  tracker and measurement noise (the actuators have their own "seed").
#   stop                  {"joint_limit_margin_rad" (0.1), "max_joint_setpoint_rad" (pi),
#                         "max_position_error_m" (0.05), "max_angle_error_rad" (0.5)}.
#   metrics               {"steady_state_fraction" (0.25), "max_lag_s" (1.5)}.
#   initial_joint_angles  (6,) rad at t = 0 (default IK_model(setpoints[0])).
# Metrics arrays are (6 axes AXIS_NAMES, 6 metrics METRIC_NAMES): itae (m s^2 | rad s^2), nitae,
# rms, max_abs, steady_state (m | rad), lag_s (s; NaN unless signals were recorded). "metrics" is
# against the true pose, "metrics_measured" against the estimate. A run that stops early covers the
# samples run; its status names the sample (the first one not run).

__all__ += [
    "AXIS_NAMES",
    "CONTROLLER_PRESET_NAMES",
    "METRIC_NAMES",
    "STATUS_NAMES",
    "SimulationError",
    "pose_metrics",
    "simulate",
    "simulate_batch",
]

AXIS_NAMES: list[str]  # ["x", "y", "z", "alpha", "beta", "gamma"]
CONTROLLER_PRESET_NAMES: list[str]  # the core's controller presets: open-loop, thesis-pid, ...
METRIC_NAMES: list[str]  # ["itae", "nitae", "rms", "max_abs", "steady_state", "lag_s"]
STATUS_NAMES: list[str]  # index = status code: completed, diverged, fk_failed, actuator_fault, ...

class SimulationError(ValueError):
    """A simulation was refused before it ran.

    args: (code, sample (0-based) or None, leg (0-based) or None, message).
    """

def simulate(
    plant: RobotModel,
    setpoints: _F64,  # (N + 1, 6)
    dt: float = 1e-3,
    *,
    model: RobotModel | None = None,
    controller: str | dict[str, Any] | None = None,
    actuators: dict[str, Any] | None = None,
    feedback: str | dict[str, Any] | None = None,
    measurement_noise: str | dict[str, Any] | None = None,
    disturbances: str | list[tuple[float, Any]] | None = None,
    seed: int = 0,
    stop: dict[str, Any] | None = None,
    metrics: dict[str, Any] | None = None,
    initial_joint_angles: _F64 | None = None,
    estimator: bool | dict[str, Any] | None = None,
    record: bool = True,
) -> dict[str, Any]:
    """One run. Keys: status (str), status_code (int), detail (str), stop_sample (int | None),
    message, samples_run, duration (s), metrics (6, 6), metrics_measured (6, 6), tracker
    ({captured, dropped, delivered} | None), max_fk_iterations, signals (None unless record: time
    (n,), pose_setpoint, pose_true, pose_estimate (n, 6), joint_setpoints, joint_angles,
    joint_measured (n, 6) rad, voltages (n, 6) V; n = samples_run)."""

def simulate_batch(
    plant: RobotModel,
    setpoints: _F64,  # (N + 1, 6)
    variants: list[dict[str, Any]],  # each {"controller", "actuators" (merged over actuators), "seed"}
    dt: float = 1e-3,
    *,
    model: RobotModel | None = None,
    controller: str | dict[str, Any] | None = None,
    actuators: dict[str, Any] | None = None,
    feedback: str | dict[str, Any] | None = None,
    measurement_noise: str | dict[str, Any] | None = None,
    disturbances: str | list[tuple[float, Any]] | None = None,
    seed: int = 0,
    stop: dict[str, Any] | None = None,
    metrics: dict[str, Any] | None = None,
    initial_joint_angles: _F64 | None = None,
    estimator: bool | dict[str, Any] | None = None,
) -> dict[str, Any]:
    """K runs on all cores, no signals (lag NaN). Keys: metrics, metrics_measured (K, 6, 6),
    status_code (K,) uint8 (5 = refused: the variant's configuration was invalid, metrics NaN),
    stop_sample (K,) int64 (-1 = none), samples_run (K,) int64, messages, details (K strings)."""

def pose_metrics(
    times: _F64,  # (N,) s
    reference: _F64,  # (N, 6)
    response: _F64,  # (N, 6)
    steady_state_fraction: float = 0.25,
    max_lag_s: float = 1.5,
) -> _F64:  # (6, 6): AXIS_NAMES x METRIC_NAMES
    """The metrics of recorded signals (lag needs uniform times)."""

# ---- wire-format codecs (crates/parapose-py/src/protocol.rs; docs/wire-formats.md) ----
# Values in SI (m, rad, V); status bytes 0 ok / 1 degraded / 2 lost; mode bytes 0 voltage /
# 1 setpoint; state flags bits 1 fault, 2 at_limit, 4 stopped. bounds =
# (position_min_m (3,), position_max_m (3,), max_abs_angle_rad); None = the defaults.

__all__ += [
    "CtrackDecoder",
    "CtrackEncoder",
    "ProtocolError",
    "decode_actuator_command",
    "decode_actuator_state",
    "decode_pose_datagram",
    "encode_actuator_command",
    "encode_actuator_state",
    "encode_pose_datagram",
    "protocol_constants",
]

_Six = Sequence[float]
_Bounds = tuple[Sequence[float], Sequence[float], float]

class ProtocolError(ValueError):
    """A value, frame or datagram was refused. args: (code, component index or None, message)."""

@final
class CtrackEncoder:
    """Writes poses (m, rad) as 77-byte ASCII frames; angle_unit "rad" or "deg"."""

    def __new__(cls, angle_unit: str = "rad") -> CtrackEncoder: ...
    @property
    def angle_unit(self) -> str: ...
    def encode(self, pose: _Six) -> bytes: ...

@final
class CtrackDecoder:
    """Streaming decoder of ASCII frames with resynchronisation and counts."""

    def __new__(cls, angle_unit: str = "rad", bounds: _Bounds | None = None) -> CtrackDecoder: ...
    @property
    def angle_unit(self) -> str: ...
    @property
    def bounds(self) -> tuple[list[float], list[float], float]: ...
    def feed(self, data: bytes) -> _F64: ...  # (N, 6) m, rad
    @property
    def stats(self) -> tuple[int, int, int, int]: ...  # frames, dropped_bytes, rejected_frames, resyncs
    @property
    def buffered(self) -> int: ...
    @property
    def last_error(self) -> tuple[str, int | None, str] | None: ...
    def clear(self) -> None: ...

def encode_pose_datagram(sequence: int, capture_time_ns: int, status: int, pose: _Six) -> bytes: ...
def decode_pose_datagram(
    data: bytes, bounds: _Bounds | None = None
) -> tuple[int, int, int, list[float]]: ...  # sequence, capture_time_ns, status, pose
def encode_actuator_command(sequence: int, mode: int, values: _Six) -> bytes: ...
def decode_actuator_command(data: bytes) -> tuple[int, int, list[float]]: ...  # sequence, mode, values
def encode_actuator_state(sequence: int, joint_angles: _Six, flags: int) -> bytes: ...
def decode_actuator_state(data: bytes) -> tuple[int, list[float], int]: ...  # sequence, angles, flags
def protocol_constants() -> dict[str, Any]: ...

# --- robot emulator (emulator.rs) ----------------------------------------------------------------
# RobotEmulator(plant, actuators, bind, rate_hz, pose_to, seed, watchdog_s): the plant robot with its
# actuators (the dict of simulate's "actuators"; seed, if given, replaces its "seed") at rest at its
# home pose, stepped at rate_hz on absolute deadlines behind the actuator UDP protocol on `bind`
# ("HOST:PORT", port 0 = any free one). Every valid command datagram is answered at once with the
# state of the latest tick (sequence echoed); others are counted in "bad_datagrams". pose_to
# ("HOST:PORT") receives the true pose as a pose datagram each tick. The watchdog (s, inf = none)
# holds the robot at 0 V (flag STOPPED) when commands stop coming. run() releases the GIL and
# returns the stats dict: ticks, commands, replies, bad_datagrams, reply_errors, pose_datagrams,
# pose_errors, watchdog_stops, clamped_commands, faulted, overruns, max_overrun_s,
# skipped_deadlines, period_s, period_error / lateness / compute as {p50_s, p99_s, max_s, mean_s}, and
# sched_fifo / memory_lock: what the OS gave the run's thread when realtime=True (SCHED_FIFO 80,
# mlockall): "granted", "refused (errno N: ...)" or "not_requested".

__all__ += ["EmulatorError", "RobotEmulator"]

class EmulatorError(ValueError):
    """The robot emulator was refused its settings. args: (code, message)."""

@final
class RobotEmulator:
    """The plant in real time behind the actuator UDP protocol (see the comment above)."""

    def __new__(
        cls,
        plant: RobotModel,
        actuators: dict[str, Any] | None = None,
        bind: str = "127.0.0.1:9100",
        rate_hz: float = 1000.0,
        pose_to: str | None = None,
        seed: int | None = None,
        watchdog_s: float = 0.1,
        realtime: bool = False,
    ) -> RobotEmulator: ...
    @property
    def address(self) -> str: ...
    @property
    def rate_hz(self) -> float: ...
    def run(self, duration_s: float | None = None) -> dict[str, Any]: ...
    def stop(self) -> None: ...

# --- runtime (runtime.rs) ------------------------------------------------------------------------
# start_run(...) validates the experiment (every setpoint reachable, the controller, the limits), opens the
# tracker driver (None; {"kind": "serial", "device", "baud", "angle_unit"}; {"kind": "udp", "bind"}) and the
# actuators ({"kind": "udp", "robot", "bind"} or a Python object with read_state(timeout_s) and
# exchange(sequence, mode, values, timeout_s), each returning (angles_rad, voltages_v | None, flags) or None
# for no reply), reads the robot's state, and starts the loop on its own thread. With an estimator (the
# controller preset's, e.g. parapose-cascade, or `estimator`) the loop runs the cascade structure, otherwise
# the thesis's (IK of the tracker pose). limits: the supervisor's keys (SI; the motion limits
# max_setpoint_rate_rad_s, max_oscillation_rad: absent/None derived from the trajectory, inf off). wait()
# returns the report dict: stop {code, name, message, detail (a failed log write's OS error, else None),
# tick, time_s, index, value, finished}, timing {ticks, overruns, max_overrun_s, skipped_deadlines,
# period_s, period_error / lateness / compute as {p50_s, p99_s, max_s, mean_s}}, sched_fifo, memory_lock,
# ticks_run, angle_only_ticks, tracker_samples_used, commands_sent, missed_replies, telemetry_dropped,
# final_estimate (6), motion {max_setpoint_rate_rad_s, max_oscillation_rad (None: off),
# peak_setpoint_rate_rad_s, peak_setpoint_rate_joint, peak_oscillation_rad, peak_oscillation_joint
# (0-based)}, overruns_explained {threshold_s, count, by_cause {steal, page_fault, preempted, compute,
# logger_backlog, unknown}, run_delay_available, histogram_edges_s, histogram (every overrun by size),
# largest [{tick, overrun_s, lateness_s, compute_s, cpu_s, exchange_s, run_delay_s, host_s, vm_steal_s,
# minor_faults, major_faults, voluntary_switches, involuntary_switches, logger_backlog, cause}]}, log
# {path, messages, ticks_received, error} | None, tracker {kind, counts}, actuators {kind, counts,
# driver_error}. stop(code) asks for the controlled stop with "stop_requested" (default) or
# "termination_signal" (the first request wins; True when this one was first); wait() runs Python's
# signal handlers every 5 ms.
# STOP_CODES: (number, name, message) of every stop code. TRACKER_DRIVER_KINDS, ACTUATOR_DRIVER_KINDS: the
# "kind"s of the driver registry (crates/parapose-rt/src/drivers/registry.rs), besides no tracker and a
# Python actuator driver.

__all__ += [
    "ACTUATOR_DRIVER_KINDS",
    "STOP_CODES",
    "TRACKER_DRIVER_KINDS",
    "RunError",
    "RuntimeRun",
    "read_actuator_state",
    "start_run",
]

STOP_CODES: list[tuple[int, str, str]]
TRACKER_DRIVER_KINDS: list[str]
ACTUATOR_DRIVER_KINDS: list[str]

class RunError(ValueError):
    """A run was refused before any motion. args: (code, message)."""

@final
class RuntimeRun:
    """A run in progress (see the comment above)."""

    def stop(self, code: str = "stop_requested") -> bool: ...
    @property
    def running(self) -> bool: ...
    @property
    def tracker_address(self) -> str | None: ...
    def status(self) -> dict[str, Any]: ...
    def wait(self, timeout_s: float | None = None) -> dict[str, Any] | None: ...

def read_actuator_state(
    actuators: Any, timeout_s: float = 0.2
) -> tuple[list[float], list[float] | None, int]: ...
def start_run(
    model: RobotModel,
    setpoints: _F64,  # (N, 6) m, rad: one per period
    dt: float = 1e-3,
    *,
    actuators: Any,
    tracker: dict[str, Any] | None = None,
    controller: str | dict[str, Any] | None = None,
    actuators_model: dict[str, Any] | None = None,
    estimator: dict[str, Any] | bool | None = None,
    mode: str = "setpoint",
    limits: dict[str, Any] | None = None,
    tracker_latency_s: float = 0.035,
    tracker_interval_s: float = ...,
    exchange_timeout_s: float = 5e-4,
    realtime: bool = True,
    wake_spin_s: float = 0.0,  # s, >= 0 and < dt: wake this early and spin to each deadline
    log_path: str | Any | None = None,
    log_decimation: int = 1,
    metadata: dict[str, Any] | None = None,
) -> RuntimeRun: ...
