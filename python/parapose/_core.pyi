# Hand-written stub of the Rust extension `parapose._core`; `make lint` checks it with mypy stubtest.
# SI units throughout (m, rad, s). Shapes in comments. Use the `parapose` API, not this module.
#
# Every dict that crosses the boundary is a TypedDict here, each key with its unit. They exist for
# the type checker only (`@type_check_only`: not in the extension); Python modules import them
# under `if TYPE_CHECKING:`. Name lists exported from the Rust enums are typed as Literals
# (`tests/test_core_types.py` checks that the Literals, the exports and `parapose.robot` agree).

from collections.abc import Sequence
from os import PathLike
from typing import Literal, Protocol, TypedDict, final, type_check_only

import numpy as np
from numpy.typing import NDArray
from typing_extensions import NotRequired, Required

__all__ = [
    "ActuatorError",
    "KinematicsError",
    "ModelError",
    "RobotModel",
    "UpsModel",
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
    @staticmethod
    def simd_level() -> str: ...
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
    # The per-call fast paths: None whenever the checked call must decide (parapose.robot.Robot).
    def ik_strict(self, poses: object, max_abs: float) -> _F64 | None: ...
    def fk_one(self, theta: object, guess: object | None, max_abs: float) -> _F64 | None: ...
    def jacobian_one(self, pose: object, max_abs: float) -> _F64 | None: ...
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
    ) -> TrajectoryCheck: ...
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

@final
class UpsModel:
    """A validated, immutable 6-UPS (Stewart) robot (SI units); joint values are strut readings, m."""

    def __new__(
        cls,
        base_joints: _F64,  # (6, 3) m
        platform_joints: _F64,  # (6, 3) m
        strut_offsets: _F64,  # (6,) m
        strokes: _F64,  # (6, 2) m
        base_cone_limits: _F64,  # (6,) rad
        platform_cone_limits: _F64,  # (6,) rad
        base_neutral_axes: _F64,  # (6, 3), a row of NaN = the strut direction at home
        platform_neutral_axes: _F64,  # (6, 3), a row of NaN = the strut direction at home
        home: _F64,  # (6,)
        tool: _F64 | None = None,  # (6,)
    ) -> UpsModel: ...
    @staticmethod
    def builtin_linuxcnc_hexapod() -> UpsModel: ...
    # (joints (N, 6) m, base_cone (N, 6) rad, platform_cone (N, 6) rad, status (N, 6) UPS_LEG_STATUS_NAMES)
    def ik(self, poses: _F64) -> tuple[_F64, _F64, _F64, NDArray[np.uint8]]: ...
    def ik_strict(self, poses: object, max_abs: float) -> _F64 | None: ...
    def fk(
        self,
        joints: _F64,  # (N, 6) m
        guess: _F64,  # (6,)
        chained: bool = True,
        max_iterations: int = 30,
        tolerance_m: float = 1e-14,
        verify_tolerance_m: float = 1e-11,
    ) -> tuple[_F64, NDArray[np.uint32], NDArray[np.uint8]]: ...
    def jacobians(self, pose: _F64) -> tuple[_F64, _F64]: ...  # (dq/dpose (6, 6), line (6, 6))
    def assess(self, poses: _F64) -> tuple[_F64, _F64, _F64, NDArray[np.uint8], _F64, _F64]: ...
    def singularity(self, pose: _F64, parallel_condition: float = 1e6) -> tuple[int, float]: ...
    def check_trajectory(
        self,
        poses: _F64,
        times: _F64 | None = None,
        max_condition: float = ...,
        max_joint_speed: float = ...,  # m/s
    ) -> UpsTrajectoryCheck: ...
    def platform_points(self, pose: _F64) -> _F64: ...
    @property
    def base_joints(self) -> _F64: ...
    @property
    def platform_joints(self) -> _F64: ...
    @property
    def base_neutral_axes(self) -> _F64: ...
    @property
    def platform_neutral_axes(self) -> _F64: ...
    @property
    def strut_offsets(self) -> _F64: ...
    @property
    def strokes(self) -> _F64: ...
    @property
    def base_cone_limits(self) -> _F64: ...
    @property
    def platform_cone_limits(self) -> _F64: ...
    @property
    def home(self) -> _F64: ...
    @property
    def tool(self) -> _F64 | None: ...
    @property
    def platform_radius(self) -> float: ...

# --- kinematic status names (crates/parapose-py/src/names.rs): index = the code ik / fk /
# singularity return; from the core enums LegStatus, FkStatus, SingularityKind.

__all__ += ["FK_STATUS_NAMES", "LEG_STATUS_NAMES", "SINGULARITY_NAMES", "UPS_LEG_STATUS_NAMES"]

_LegStatusName = Literal["ok", "outside_limits", "unreachable", "non_finite", "other_assembly"]
_FkStatusName = Literal[
    "converged", "non_finite_input", "not_converged", "singular", "verification_failed", "stalled"
]
_UpsLegStatusName = Literal["ok", "outside_stroke", "base_cone", "platform_cone", "non_finite"]
_SingularityName = Literal["none", "serial", "parallel", "both"]
_TrajectoryFailureReason = Literal[
    "non_finite",
    "unreachable",
    "outside_limits",
    "near_serial_singularity",
    "ill_conditioned",
    "joint_speed",
    "time_not_increasing",
    "other_assembly",
]

LEG_STATUS_NAMES: list[_LegStatusName]
FK_STATUS_NAMES: list[_FkStatusName]
SINGULARITY_NAMES: list[_SingularityName]
UPS_LEG_STATUS_NAMES: list[_UpsLegStatusName]

@type_check_only
class TrajectoryCheck(TypedDict):
    """`RobotModel.check_trajectory`: the feasibility of a whole trajectory."""

    # (sample 0-based, leg 0-based or None, reason, value: angle rad | margin | condition number |
    # speed rad/s | time s), None when every sample passes
    first_failure: tuple[int, int | None, _TrajectoryFailureReason, float] | None
    failing_samples: int  # samples that fail any check
    worst_margin: tuple[float, int]  # (smallest leg margin (1) over the reachable samples, its sample)
    worst_condition: tuple[float, int]  # (largest platform-Jacobian condition number (1), its sample)
    max_joint_speed: tuple[float, int]  # (largest actuator speed rad/s, its sample); (0, 0) without times

_UpsTrajectoryFailureReason = Literal[
    "non_finite",
    "outside_stroke",
    "base_cone",
    "platform_cone",
    "ill_conditioned",
    "joint_speed",
    "time_not_increasing",
]

@type_check_only
class UpsTrajectoryCheck(TypedDict):
    """`UpsModel.check_trajectory`: the feasibility of a whole trajectory on a 6-UPS robot."""

    # (sample 0-based, leg 0-based or None, reason, value, limit: joint m | cone rad | condition
    # number | speed m/s | time s), None when every sample passes
    first_failure: tuple[int, int | None, _UpsTrajectoryFailureReason, float, float] | None
    failing_samples: int  # samples that fail any check
    worst_stroke_margin: tuple[float, int]  # (smallest distance of a joint to a stroke end m, its sample)
    worst_base_cone: tuple[float, int]  # (largest base joint cone angle rad, its sample)
    worst_platform_cone: tuple[float, int]  # (largest platform joint cone angle rad, its sample)
    worst_condition: tuple[float, int]  # (largest dq/dpose condition number (1), its sample)
    max_joint_speed: tuple[float, int]  # (largest strut speed m/s, its sample); (0, 0) without times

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

@type_check_only
class ActuatorDefaults(TypedDict):
    """`actuator_defaults()`: the core models' nominal parameters and numerical constants."""

    linear: list[float]  # [K N m/A (= V s/rad), J kg m^2, b N m s/rad, L H, R ohm]
    linear_names: list[str]  # the 5 names of `linear`
    # [K1 1/s, K2 rad/s^2, K3 rad/s^2, K4 s/rad, K5 rad/(s^2 A), K6 A/(V s), K7 A/rad, K8 1/s]
    nonlinear: list[float]
    nonlinear_names: list[str]  # the 8 names of `nonlinear`
    sign_epsilon: float  # rad/s, the smoothing of sign(omega) in the nonlinear friction
    servo: tuple[float, float, float, float]  # (kp V/rad, kd V s/rad, voltage_limit V, tau s)
    voltage_limit: float  # V
    derivative_filter_tau: float  # s
    max_spread_fraction: float  # largest relative spread of a parameter (1)
    spread_clip_sigma: float  # a spread draw is clipped at this many sigma (1)
    rk4_stability_limit: float  # the largest |lambda| dt (1) of a stable RK4 substep

def actuator_defaults() -> ActuatorDefaults: ...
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
#                         "joint_limit_margin_m" (0.005), "max_joint_setpoint_m" (10; a strut
#                         robot's), "max_position_error_m" (0.05), "max_angle_error_rad" (0.5)}.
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

_AxisName = Literal["x", "y", "z", "alpha", "beta", "gamma"]
_MetricName = Literal["itae", "nitae", "rms", "max_abs", "steady_state", "lag_s"]
# index = status code (StatusCode::VARIANTS)
_SimStatusName = Literal[
    "completed", "diverged", "fk_failed", "actuator_fault", "controller_fault", "refused"
]

AXIS_NAMES: list[_AxisName]
CONTROLLER_PRESET_NAMES: list[str]  # the core's controller presets: open-loop, thesis-pid, ...
METRIC_NAMES: list[_MetricName]
STATUS_NAMES: list[_SimStatusName]

# Configuration dicts (inputs): every key optional unless marked Required; an unknown key is refused.

@type_check_only
class ControllerSpec(TypedDict, total=False):
    """`controller=` as a dict (else a preset name); the keys each kind reads."""

    kind: Required[Literal["open-loop", "pid", "filtered-pi", "feedforward"]]
    kp: float | Sequence[float]  # 1 (rad/rad); filtered-pi and feedforward: one number or 6
    ki: float | Sequence[float]  # 1/s; filtered-pi and feedforward: one number or 6
    kd: float  # s (pid)
    derivative_filter_s: float  # s (pid)
    filter_time_constant_s: float | Sequence[float]  # s (filtered-pi): one number or 6
    filter_target: Literal["measurement", "error"]  # filtered-pi
    feedback_filter_s: float  # s (feedforward)
    sign_epsilon: float  # rad/s (feedforward: the model's sign smoothing)
    adaptation_time_constant_s: float  # s (feedforward)
    adaptation_bound: float  # relative (1) (feedforward)
    adaptation_error_limit_v: float  # V (feedforward)
    output_limits: tuple[float, float]  # (min, max) rad, every kind but open-loop
    max_rate: float  # rad/s
    anti_windup: Literal["clamping", "none"] | float  # or a back-calculation tracking time, s
    start: Literal["bumpless", "cold"]

@type_check_only
class ActuatorsConfig(TypedDict, total=False):
    """`actuators=`: the plant's six actuators (default six nominal linear motors)."""

    kind: Literal["linear", "nonlinear"]
    params: Sequence[float]  # [K, J, b, L, R] or [K1..K8] (ActuatorDefaults), default nominal
    sign_epsilon: float  # rad/s
    spread: float  # relative standard deviation of every parameter (1), default 0
    models: Sequence[Sequence[float]]  # (6, P): one parameter row per actuator, instead of a spread
    seed: int  # the spread and zero offsets
    servo: tuple[float, float, float, float]  # (kp V/rad, kd V s/rad, voltage_limit V, tau s)
    sensor: tuple[float, float]  # (quantisation_step rad, noise_sigma rad)
    zero_offset_bound: float  # rad: potentiometer zero offsets drawn uniformly in +-bound
    lead_mm_per_rev: float  # a screw: mm of joint travel per motor turn (not with ratio)
    ratio: float  # a gearbox: motor turns per joint turn (not with lead_mm_per_rev); neither: direct

@type_check_only
class FeedbackConfig(TypedDict, total=False):
    """`feedback=` as a dict: the tracker over the thesis's (29 Hz, 35 ms, ...)."""

    rate_hz: float  # Hz
    latency_s: float  # s
    phase_s: float  # s, first capture time
    position_sigma_m: float  # m
    angle_sigma_rad: float  # rad
    dropout: float  # probability (1) that a sample is lost
    position_step_m: float  # m, quantisation
    angle_step_rad: float  # rad, quantisation

@type_check_only
class MeasurementNoiseConfig(TypedDict, total=False):
    """`measurement_noise=` as a dict: sigmas or variances (not both)."""

    position_sigma_m: float  # m
    angle_sigma_rad: float  # rad
    position_variance_m2: float  # m^2
    angle_variance_rad2: float  # rad^2

@type_check_only
class StopConfig(TypedDict, total=False):
    """`stop=`: when a simulated run counts as diverged."""

    joint_limit_margin_rad: float  # rad beyond the plant's joint limits (0.1)
    max_joint_setpoint_rad: float  # rad (pi)
    joint_limit_margin_m: float  # m beyond a strut's stroke (0.005)
    max_joint_setpoint_m: float  # m, a strut setpoint's magnitude (10)
    max_position_error_m: float  # m (0.05)
    max_angle_error_rad: float  # rad (0.5)

@type_check_only
class MetricsConfig(TypedDict, total=False):
    """`metrics=`: the metrics' options."""

    steady_state_fraction: float  # the last fraction (1) of the run that is steady state (0.25)
    max_lag_s: float  # s, the largest lag searched (1.5)

@type_check_only
class EstimatorConfig(TypedDict, total=False):
    """`estimator=` as a dict: the cascade's pose estimator over its defaults (True = defaults)."""

    window_s: float  # s, memory of the offset's running mean
    slope_memory_s: float  # s, memory of the offset's regression on the pose (inf = never forget)
    drift_sigma: float  # CUSUM drift of the step detector, in tracker noise sigmas
    threshold_sigma: float  # CUSUM threshold, in tracker noise sigmas
    position_rate_m_s: float  # m/s, largest rate of the applied offset on x, y, z
    angle_rate_rad_s: float  # rad/s, on the angles
    smoothing_s: float  # s, time constant of each of the 3 low-pass stages of the offset
    position_sigma_floor_m: float  # m, floor of the estimated tracker noise
    angle_sigma_floor_rad: float  # rad

@type_check_only
class BatchVariant(TypedDict, total=False):
    """One variant of `simulate_batch`: overrides of the common arguments."""

    controller: str | ControllerSpec  # replaces the common controller
    actuators: ActuatorsConfig  # merged over the common actuators
    seed: int  # replaces the common seed (tracker and measurement noise)

_Disturbances = Sequence[tuple[float, Sequence[float]]]  # (time_s, (dx, dy, dz m, da, db, dg rad))

# Results.

@type_check_only
class TrackerCounts(TypedDict):
    """The simulated tracker's samples."""

    captured: int
    dropped: int
    delivered: int

@type_check_only
class SimulationSignals(TypedDict):
    """The recorded signals, n = samples_run."""

    time: _F64  # (n,) s
    pose_setpoint: _F64  # (n, 6) m, rad
    pose_true: _F64  # (n, 6) m, rad
    pose_estimate: _F64  # (n, 6) m, rad
    joint_setpoints: _F64  # (n, 6) rad
    joint_angles: _F64  # (n, 6) rad
    joint_measured: _F64  # (n, 6) rad
    voltages: _F64  # (n, 6) V

@type_check_only
class SimulationSummary(TypedDict):
    """`simulate`: one run."""

    status: _SimStatusName
    status_code: int  # index into STATUS_NAMES
    detail: str  # what stopped the run ("" when completed)
    stop_sample: int | None  # 0-based: the first sample not run; None when completed
    message: str  # one line
    samples_run: int
    duration: float  # s, simulated
    metrics: _F64  # (6, 6) AXIS_NAMES x METRIC_NAMES against the true pose
    metrics_measured: _F64  # (6, 6) against the estimate
    tracker: TrackerCounts | None  # None without a tracker
    max_fk_iterations: int  # the plant's largest FK solve
    signals: SimulationSignals | None  # None unless record

@type_check_only
class BatchSummary(TypedDict):
    """`simulate_batch`: K runs, no signals."""

    metrics: _F64  # (K, 6, 6) against the true pose (lag NaN)
    metrics_measured: _F64  # (K, 6, 6) against the estimate
    status_code: NDArray[np.uint8]  # (K,) index into STATUS_NAMES (5 = refused, metrics NaN)
    stop_sample: NDArray[np.int64]  # (K,) 0-based, -1 = none
    samples_run: NDArray[np.int64]  # (K,)
    messages: list[str]  # K one-line messages
    details: list[str]  # K details ("" when completed)

class SimulationError(ValueError):
    """A simulation was refused before it ran.

    args: (code, sample (0-based) or None, leg (0-based) or None, message).
    """

def simulate(
    plant: RobotModel | UpsModel,
    setpoints: _F64,  # (N + 1, 6)
    dt: float = 1e-3,
    *,
    model: RobotModel | UpsModel | None = None,
    controller: str | ControllerSpec | None = None,
    actuators: ActuatorsConfig | None = None,
    feedback: Literal["ideal", "tracker"] | FeedbackConfig | None = None,
    measurement_noise: Literal["thesis"] | MeasurementNoiseConfig | None = None,
    disturbances: Literal["thesis"] | _Disturbances | None = None,
    seed: int = 0,
    stop: StopConfig | None = None,
    metrics: MetricsConfig | None = None,
    initial_joint_angles: _F64 | None = None,  # (6,) rad
    estimator: bool | EstimatorConfig | None = None,
    record: bool = True,
) -> SimulationSummary:
    """One run (see SimulationSummary)."""

def simulate_batch(
    plant: RobotModel | UpsModel,
    setpoints: _F64,  # (N + 1, 6)
    variants: Sequence[BatchVariant],
    dt: float = 1e-3,
    *,
    model: RobotModel | UpsModel | None = None,
    controller: str | ControllerSpec | None = None,
    actuators: ActuatorsConfig | None = None,
    feedback: Literal["ideal", "tracker"] | FeedbackConfig | None = None,
    measurement_noise: Literal["thesis"] | MeasurementNoiseConfig | None = None,
    disturbances: Literal["thesis"] | _Disturbances | None = None,
    seed: int = 0,
    stop: StopConfig | None = None,
    metrics: MetricsConfig | None = None,
    initial_joint_angles: _F64 | None = None,  # (6,) rad
    estimator: bool | EstimatorConfig | None = None,
) -> BatchSummary:
    """K runs on all cores, no signals (lag NaN); a variant whose configuration was invalid is
    "refused" (status code 5, metrics NaN) and the others run (see BatchSummary)."""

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
    "decode_setpoint_datagram",
    "encode_actuator_command",
    "encode_actuator_state",
    "encode_pose_datagram",
    "encode_setpoint_datagram",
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
def encode_setpoint_datagram(
    sequence: int, sender_time_ns: int, pose: _Six, velocity: _Six | None
) -> bytes: ...  # pose m, rad; velocity m/s, rad/s
def decode_setpoint_datagram(
    data: bytes, bounds: _Bounds | None = None
) -> tuple[int, int, list[float], list[float] | None]: ...  # sequence, sender_time_ns, pose, velocity

@type_check_only
class ProtocolConstants(TypedDict):
    """`protocol_constants()`: the formats' sizes (bytes), magics, version, bounds, steps, flags."""

    ctrack_frame_len: int  # bytes
    ctrack_header: bytes
    ctrack_field_width: int  # characters
    ctrack_step_si_rad: list[float]  # (6,) m, rad: the quantisation of a frame with angles in rad
    ctrack_step_si_deg: list[float]  # (6,) m, rad: with angles in deg
    datagram_version: int
    pose_datagram_len: int  # bytes
    pose_datagram_magic: bytes
    actuator_command_len: int  # bytes
    actuator_command_magic: bytes
    actuator_state_len: int  # bytes
    actuator_state_magic: bytes
    setpoint_datagram_len: int  # bytes
    setpoint_datagram_magic: bytes
    setpoint_flag_velocity: int  # setpoint flag bit
    default_bounds: tuple[list[float], list[float], float]  # (position_min_m (3,), max_m (3,), angle rad)
    flag_fault: int  # state flag bit
    flag_at_limit: int
    flag_stopped: int
    error_codes: list[str]  # every ProtocolError code

def protocol_constants() -> ProtocolConstants: ...

# --- robot emulator (emulator.rs) ----------------------------------------------------------------
# RobotEmulator(plant, actuators, bind, rate_hz, pose_to, seed, watchdog_s): the plant robot with its
# actuators (the dict of simulate's "actuators"; seed, if given, replaces its "seed") at rest at its
# home pose, stepped at rate_hz on absolute deadlines behind the actuator UDP protocol on `bind`
# ("HOST:PORT", port 0 = any free one). Every valid command datagram is answered at once with the
# state of the latest tick (sequence echoed); others are counted in "bad_datagrams". pose_to
# ("HOST:PORT") receives the true pose as a pose datagram each tick. The watchdog (s, inf = none)
# holds the robot at 0 V (flag STOPPED) when commands stop coming. run() releases the GIL and
# returns the EmulatorStats; with realtime=True the run's thread asks for SCHED_FIFO 80 and mlockall.

__all__ += ["EmulatorError", "RobotEmulator"]

@type_check_only
class DurationSummary(TypedDict):
    """Quantiles of a per-tick duration, s."""

    p50_s: float
    p99_s: float
    max_s: float
    mean_s: float

@type_check_only
class TimingSummary(TypedDict):
    """Tick timing of a real-time loop (the emulator's, the runtime's)."""

    ticks: int
    overruns: int  # ticks whose work ended after the next deadline
    max_overrun_s: float  # s
    skipped_deadlines: int
    period_s: float  # s, the nominal period
    period_error: DurationSummary  # s, |tick start - previous tick start - period|
    lateness: DurationSummary  # s, tick start - its deadline
    compute: DurationSummary  # s, the tick's work

@type_check_only
class EmulatorStats(TimingSummary):
    """`RobotEmulator.run()` (see the comment above); counts since construction."""

    commands: int  # valid command datagrams
    queries: int  # valid state queries
    replies: int
    bad_datagrams: int
    reply_errors: int
    pose_datagrams: int
    pose_errors: int
    watchdog_stops: int
    clamped_commands: int
    faulted: bool
    sched_fifo: str  # "granted", "refused (errno N: ...)", "not_requested" or "not_run"
    memory_lock: str  # as sched_fifo

class EmulatorError(ValueError):
    """The robot emulator was refused its settings. args: (code, message)."""

@final
class RobotEmulator:
    """The plant in real time behind the actuator UDP protocol (see the comment above)."""

    def __new__(
        cls,
        plant: RobotModel,
        actuators: ActuatorsConfig | None = None,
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
    def run(self, duration_s: float | None = None) -> EmulatorStats: ...
    def stop(self) -> None: ...

# DynamixelEmulator (dynamixel.rs): six Dynamixel XM430 servos (Protocol 2.0) on a pty (`device`) with the
# plant behind their position loop; servos = {"ids": 6 ints, "zero_ticks", "directions": one per id,
# "ticks_per_rev", "ratios"} (the run file's keys). inject(joint 1-6, hardware_error=bits of address 70,
# status_error=1-7 or 0, mute=bool; corrupt_every=n: every n-th status's CRC). register(joint, address,
# length 1/2/4) and true_angles() only while not running (EmulatorError "running").

__all__ += ["DynamixelEmulator"]

@type_check_only
class DynamixelEmulatorStats(TimingSummary):
    """`DynamixelEmulator.run()`; counts since construction."""

    packets: int  # instruction packets decoded
    bad_packets: int  # refused by the decoder (CRC, length, stuffing)
    statuses: int
    error_statuses: int
    corrupted: int  # statuses sent with a corrupted CRC (injected)
    sync_writes: int
    ignored_items: int  # Sync Write items a Write would refuse
    dropped_output: int
    pose_datagrams: int
    pose_errors: int
    faulted: bool
    sched_fifo: str
    memory_lock: str

@type_check_only
class DynamixelServos(TypedDict, total=False):
    """`servos=`: the emulated servos' ids and mapping."""

    ids: Required[Sequence[int]]
    zero_ticks: Sequence[int]
    directions: Sequence[int]
    ticks_per_rev: int
    ratios: float | Sequence[float]

@final
class DynamixelEmulator:
    """Six Dynamixel servos on a pty with the plant behind them (see the comment above)."""

    def __new__(
        cls,
        plant: RobotModel,
        actuators: ActuatorsConfig | None = None,
        servos: DynamixelServos | None = None,
        rate_hz: float = 1000.0,
        model_number: int = 1020,
        pose_to: str | None = None,
        seed: int | None = None,
        realtime: bool = False,
    ) -> DynamixelEmulator: ...
    @property
    def device(self) -> str: ...
    @property
    def rate_hz(self) -> float: ...
    def run(self, duration_s: float | None = None) -> DynamixelEmulatorStats: ...
    def stop(self) -> None: ...
    def inject(
        self,
        joint: int | None = None,
        *,
        hardware_error: int | None = None,
        status_error: int | None = None,
        mute: bool | None = None,
        corrupt_every: int | None = None,
    ) -> None: ...
    def register(self, joint: int, address: int, length: int) -> int: ...
    def true_angles(self) -> list[float]: ...

# --- runtime (runtime.rs) ------------------------------------------------------------------------
# start_run(...) validates the experiment (every setpoint reachable, the controller, the limits), opens the
# tracker driver (None; {"kind": "serial", "device", "baud", "angle_unit"}; {"kind": "udp", "bind"};
# {"kind": "natnet", "address", "body" | "body_id", "base_body" | "base_body_id", "multicast",
# "multicast_group", "data_port", "local", "up_axis", "connect_timeout_s" s, "reconnect"}; {"kind": "vrpn",
# "address", "tracker", the bodies, "stale_s", "connect_timeout_s", "reconnect"}; {"kind": "qtm",
# "address", the bodies, "protocol_version", "frequency_hz", "reconnect"}) and the actuators
# ({"kind": "udp", "robot", "bind"}; {"kind": "dynamixel", "device", "baud", "model_number", "ids",
# "zero_ticks", "directions", "ticks_per_rev", "ratios", "request_timeout_s"}; or a Python object with
# read_state(timeout_s) and exchange(sequence, mode, values, timeout_s), each returning (angles_rad,
# voltages_v | None, flags) or None for no reply), reads the robot's state, and starts the loop on its own
# thread. With an estimator (the controller preset's, e.g. parapose-cascade, or `estimator`) the loop runs the
# cascade structure, otherwise the thesis's (IK of the tracker pose). limits: the supervisor's keys (SI; the
# motion limits max_setpoint_rate_rad_s, max_oscillation_rad: absent/None derived from the trajectory, inf
# off). wait() returns the RunReport (below). stop(code) asks for the controlled stop with "stop_requested"
# (default) or "termination_signal" (the first request wins; True when this one was first); wait() runs
# Python's signal handlers every 5 ms.
# STOP_CODES: (number, name, message) of every stop code. TRACKER_DRIVER_KINDS, ACTUATOR_DRIVER_KINDS: the
# "kind"s of the driver registry (crates/parapose-rt/src/drivers/registry.rs), besides no tracker and a
# Python actuator driver.

__all__ += [
    "ACTUATOR_DRIVER_KINDS",
    "STOP_CODES",
    "TRACKER_DRIVER_KINDS",
    "RunError",
    "RuntimeRun",
    "ViewServer",
    "read_actuator_state",
    "start_run",
]

_StopCodeName = Literal[
    "finished",
    "stop_requested",
    "non_finite",
    "tracker_non_finite",
    "joint_limit",
    "tracking_error",
    "tracker_stale",
    "actuator_missed_reply",
    "actuator_fault",
    "controller_fault",
    "fk_failed",
    "estimate_unreachable",
    "target_unreachable",
    "tracker_frozen",
    "termination_signal",
    "log_write_failed",
    "joint_setpoint_rate",
    "joint_oscillation",
    "setpoint_stream_lost",
    "setpoint_refused",
    "aborted",
]
_OverrunCause = Literal["steal", "page_fault", "preempted", "compute", "logger_backlog", "unknown"]

STOP_CODES: list[tuple[int, _StopCodeName, str]]  # (number, name, message), StopCode::VARIANTS
TRACKER_DRIVER_KINDS: list[str]  # the driver registry's tracker kinds (run file [tracker] kind)
ACTUATOR_DRIVER_KINDS: list[str]  # its actuator kinds (run file [actuators] kind)

# Configuration (inputs).

@type_check_only
class TrackerConfig(TypedDict, total=False):
    """`tracker=`: the pose tracker's driver (None = angle-only)."""

    kind: Required[Literal["serial", "udp", "natnet", "vrpn", "qtm"]]
    device: str  # serial (required): the device path
    baud: int  # serial: bit/s (115200)
    angle_unit: Literal["rad", "deg"]  # serial: the frames' angle unit ("rad")
    bind: str  # udp: "HOST:PORT" ("0.0.0.0:47100")
    address: str  # natnet, vrpn, qtm (required): the server, "HOST:PORT" (Motive 1510; 3883, 22223)
    tracker: str  # vrpn: the device whose sensors body_id selects (the URL's NAME@)
    body: str  # motion capture: the platform body by name (vrpn: a device, its sensor 0)
    body_id: int  # motion capture: the platform body by id (vrpn: a sensor of `tracker`)
    base_body: str  # motion capture: the base reference by name (the pose is relative to it)
    base_body_id: int  # motion capture: the base reference by id
    stale_s: float  # vrpn: a base reference older than this is untracked, s (0.1)
    connect_timeout_s: (
        float  # vrpn: to connect and see the platform's first pose, s (2); natnet: each answer (1)
    )
    reconnect: bool  # vrpn, natnet, qtm: connect again after the connection ends or falls silent (True)
    local: str  # natnet: the local "HOST:PORT" ("0.0.0.0:0"; in multicast the interface that joins)
    multicast: bool  # natnet: Motive's transmission type (False: unicast)
    multicast_group: str  # natnet, multicast: the IPv4 group ("239.255.42.99")
    data_port: int  # natnet, multicast: the data port (1511)
    up_axis: Literal["y", "z"]  # natnet: Motive's up axis ("y")
    protocol_version: str  # qtm: "1.N", N >= 8 ("1.22")
    frequency_hz: int  # qtm: StreamFrames Frequency:N (absent: AllFrames)

@type_check_only
class UdpActuatorsConfig(TypedDict, total=False):
    """`actuators=` as a dict: the actuators behind the actuator UDP protocol."""

    kind: Required[Literal["udp"]]
    robot: str  # "HOST:PORT" of the robot ("127.0.0.1:9100")
    bind: str  # "HOST:PORT" of this end ("0.0.0.0:0")

@type_check_only
class DynamixelActuatorsConfig(TypedDict, total=False):
    """`actuators=` as a dict: Dynamixel Protocol 2.0 servos on a serial bus (docs/drives.md)."""

    kind: Required[Literal["dynamixel"]]
    device: Required[str]  # the serial device (/dev/ttyUSB0)
    baud: int  # bit/s (1000000)
    model_number: int  # every servo's (1020: XM430-W350)
    ids: Required[Sequence[int]]  # one per joint, in leg order
    zero_ticks: Sequence[int]  # one per id (2048)
    directions: Sequence[int]  # +1 or -1, one per id (1)
    ticks_per_rev: int  # 4096
    ratios: float | Sequence[float]  # servo revolutions per joint revolution (1)
    request_timeout_s: float  # s, each set-up request (0.1)

# (angles rad (6), voltages V (6) or None, state flags) or None for no reply
_DriverReply = tuple[Sequence[float], Sequence[float] | None, int] | None

@type_check_only
class ActuatorDriver(Protocol):
    """`actuators=` as a Python object (docs/actuator-driver.md); called from the loop's thread."""

    def read_state(self, timeout_s: float, /) -> _DriverReply: ...
    # mode "setpoint" (values rad) or "voltage" (values V)
    def exchange(
        self, sequence: int, mode: str, values: Sequence[float], timeout_s: float, /
    ) -> _DriverReply: ...

@type_check_only
class LimitsConfig(TypedDict, total=False):
    """`limits=`: the supervisor's limits over its defaults."""

    joint_limit_margin_rad: float  # rad beyond the model's joint limits
    max_position_error_m: float  # m, |setpoint - estimate| on x, y, z
    max_angle_error_rad: float  # rad
    tracker_degrade_after_s: float  # s without a tracker sample before angle-only (inf = never)
    tracker_stop_after_s: float  # s without a tracker sample before the stop (inf = never)
    max_missed_replies: int  # consecutive actuator replies missed before the stop
    voltage_limit_v: float  # V
    hold_s: float  # s, the controlled stop's hold
    ramp_s: float  # s, the controlled stop's ramp
    max_setpoint_rate_rad_s: float | None  # rad/s; absent/None = derived from the trajectory, inf = off
    max_oscillation_rad: float | None  # rad RMS; as max_setpoint_rate_rad_s
    oscillation_cutoff_hz: float  # Hz, the oscillation detector's high-pass
    oscillation_window_s: float  # s, its RMS window

# Results.

@type_check_only
class RunStatus(TypedDict):
    """`RuntimeRun.status()`: the loop's latest tick."""

    tick: int
    time_s: float  # s, trajectory time of that tick
    position_error_m: float  # m, |p_setpoint - p_estimate| on x, y, z
    angle_error_rad: float  # rad, the largest angle error
    tracker_age_s: float  # s, age of the latest tracker sample
    tracker_samples: int  # tracker samples used so far
    angle_only: bool  # the feedback is angle-only (tracker stale)
    period_error_p99_s: float  # s (refreshed every 256 ticks)
    period_error_max_s: float  # s
    overruns: int

@type_check_only
class StopReport(TypedDict):
    """How the run stopped."""

    code: int  # the stop code's number (STOP_CODES)
    name: _StopCodeName
    message: str  # one sentence (with a failed log write's OS error)
    detail: str | None  # a failed log write's OS error, else None
    tick: int  # 0-based, where it was detected
    time_s: float  # s, trajectory time of that tick
    index: int | None  # the joint (0-based) or pose axis (0 = x ... 5 = gamma) concerned
    value: float | None  # the offending value (rad, m, s, ... as the code says)
    finished: bool  # code == finished

@type_check_only
class MotionReport(TypedDict):
    """The motion limits and what the supervisor saw."""

    max_setpoint_rate_rad_s: float | None  # rad/s (None: off)
    max_oscillation_rad: float | None  # rad RMS (None: off)
    peak_setpoint_rate_rad_s: float  # rad/s
    peak_setpoint_rate_joint: int  # 0-based
    peak_oscillation_rad: float  # rad RMS
    peak_oscillation_joint: int  # 0-based

@type_check_only
class OverrunRecord(TypedDict):
    """One of the largest overruns, with the tick's accounting (s)."""

    tick: int
    overrun_s: float  # s after the next deadline that the work ended
    lateness_s: float  # s, wake-up after the deadline
    compute_s: float  # s, the tick's own work
    cpu_s: float  # s, the thread's CPU time
    exchange_s: float  # s, wall time of the actuator exchange
    run_delay_s: float  # s, runnable waiting for a CPU
    host_s: float  # s, neither running, queued nor waiting by choice
    vm_steal_s: float  # s, the machine's steal time (all CPUs, 10 ms resolution)
    minor_faults: int
    major_faults: int
    voluntary_switches: int
    involuntary_switches: int
    logger_backlog: int  # telemetry items waiting for the logger at the tick's end
    cause: _OverrunCause

@type_check_only
class OverrunsReport(TypedDict):
    """Why the loop overran."""

    threshold_s: float  # s: overruns longer than this were explained
    count: int
    by_cause: dict[_OverrunCause, int]  # they sum to count
    run_delay_available: bool  # without it, preemption reads as host time
    histogram_edges_s: list[float]  # s, bucket upper edges
    histogram: list[int]  # every overrun by size: len(edges) + 1 buckets, the last above the last edge
    largest: list[OverrunRecord]  # largest first

@type_check_only
class LogSummary(TypedDict):
    """The run log's writer."""

    path: str
    messages: int  # MCAP messages written
    ticks_received: int
    error: str | None  # the OS error of a failed write

@type_check_only
class TrackerReport(TypedDict, total=False):
    """The tracker driver's counts (the keys of its kind)."""

    kind: Required[Literal["none", "serial", "udp", "natnet", "vrpn", "qtm"]]
    reader_sched_fifo: Required[str]  # what SCHED_FIFO request the reader thread got
    bytes: int  # serial
    published: int  # serial, udp: samples handed to the loop
    frames: int  # serial: the decoder's counts
    dropped_bytes: int
    rejected_frames: int
    resyncs: int
    disconnected: bool  # serial
    datagrams: int  # udp
    lost_status: int  # udp: datagrams with status "lost"
    refused: int  # udp: datagrams refused by the decoder
    sequence_gaps: int  # udp
    platform_missing: int  # vrpn (motion capture): frames without the platform body
    platform_untracked: int  # motion capture: frames where the platform was not tracked
    base_missing: int  # motion capture: frames without the base reference
    base_untracked: int  # motion capture: frames with the base reference untracked (vrpn: stale)
    bad_pose: int  # motion capture: non-finite or non-unit-quaternion poses
    implausible: int  # motion capture: poses outside the plausibility bounds
    overflowed_bodies: int  # motion capture: bodies past a frame's capacity
    messages: int  # vrpn: messages read
    connections: int  # vrpn: connections made (1 + reconnections)
    disconnects: int  # vrpn, qtm: connections that ended (or failed)
    events: int  # qtm: QTM events received
    no_more_data: int  # qtm: "no more data" packets (no measurement running)
    error_packets: int  # qtm: error packets while streaming
    skipped_packets: int  # qtm: packets longer than the reader's buffer
    restarts: int  # qtm: a new measurement or QTM closing (reconnected)
    reconnects: int  # qtm
    reconnect_failures: int  # qtm

@type_check_only
class ActuatorsReport(TypedDict, total=False):
    """The actuator driver's counts (udp) and a Python driver's first exception."""

    kind: Required[Literal["udp", "dynamixel", "python"]]
    driver_error: Required[str | None]
    exchanges: int  # udp, dynamixel
    replies: int
    stale: int
    corrupt: int
    timeouts: int
    refused: int
    status_errors: int  # dynamixel
    alerts: int
    clamped: int
    write_errors: int
    refused_commands: int

@type_check_only
class SetpointStreamReport(TypedDict):
    """A streamed run's setpoints: the receiver's counts and the follower's (docs/cooperation.md)."""

    datagrams: int  # datagrams read
    published: int  # passed the receiver's checks
    refused: int  # the codec refused them (length, magic, version, CRC, flags, NaN, bounds)
    duplicates: int
    out_of_order: int
    late: int  # later than max_latency_s beyond the fastest
    clock_jumps: int
    sequence_gaps: int  # sequence numbers skipped among the published
    max_lateness_ns: int  # ns above the fastest datagram
    last_lateness_ns: int
    clock_offset_ns: int  # arrival − sender time of the fastest datagram, ns
    accepted: int  # targets the follower checked and used
    unreachable: int  # refused: IK, joint limits
    too_fast: int  # refused: joint speed
    held_ticks: int  # ticks that held (the stream stale)
    extrapolated_ticks: int
    relative_pose: NotRequired[list[float]]  # a relative run only: T_rel, m and rad
    tool_pose: NotRequired[list[float] | None]  # the last accepted target's T_H (None: none accepted)
    target_pose: NotRequired[list[float] | None]  # its target T_H·T_rel

@type_check_only
class SetpointStreamDict(TypedDict, total=False):
    """`start_run(setpoint=...)`: a stream to follow (SI; each key over its default)."""

    bind: str  # HOST:PORT, port 0 = any free port ("0.0.0.0:47200")
    max_velocity: float | list[float]  # m/s on x, y, z and rad/s on α, β, γ: one or six (0.05, 0.5)
    max_acceleration: float | list[float]  # m/s², rad/s² (0.5, 5)
    max_jerk: float | list[float]  # m/s³, rad/s³ (10, 100)
    max_joint_speed_rad_s: float  # a target asking more is refused (3)
    horizon_s: float  # longest extrapolation to the tick (0.05)
    stale_after_s: float  # hold after (0.1)
    lost_after_s: float  # stop 30 after, > stale_after_s (0.5)
    max_latency_s: float  # late above the fastest (0.05)
    clock_jump_s: float  # a jump of the sender's clock (0.25)
    offset_window_s: float  # the clock offset's windows (2)
    relative_pose: list[float]  # T_rel (m, rad): the streamed pose is the tool's T_H, the target T_H·T_rel

@type_check_only
class RunReport(TypedDict):
    """`RuntimeRun.wait()`: the run's report (see the comment above)."""

    stop: StopReport
    timing: TimingSummary
    sched_fifo: str  # "granted", "refused (errno N: ...)" or "not_requested"
    memory_lock: str  # as sched_fifo
    ticks_run: int
    angle_only_ticks: int
    tracker_samples_used: int
    commands_sent: int
    missed_replies: int
    telemetry_dropped: int
    final_estimate: list[float]  # (6,) m, rad
    motion: MotionReport
    overruns_explained: OverrunsReport
    log: LogSummary | None  # None without a log
    tracker: TrackerReport
    actuators: ActuatorsReport
    setpoint: NotRequired[SetpointStreamReport]  # a streamed run only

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
    @property
    def setpoint_address(self) -> str | None: ...  # where the setpoint stream listens
    def status(self) -> RunStatus: ...
    def wait(self, timeout_s: float | None = None) -> RunReport | None: ...

def read_actuator_state(
    actuators: UdpActuatorsConfig | DynamixelActuatorsConfig | ActuatorDriver, timeout_s: float = 0.2
) -> tuple[list[float], list[float] | None, int]: ...
def start_run(
    model: RobotModel,
    setpoints: _F64,  # (N, 6) one per period: poses m, rad (program "poses") or joint angles rad ("joints")
    dt: float = 1e-3,
    *,
    actuators: UdpActuatorsConfig | DynamixelActuatorsConfig | ActuatorDriver,
    tracker: TrackerConfig | None = None,
    controller: str | ControllerSpec | None = None,
    actuators_model: ActuatorsConfig | None = None,
    estimator: EstimatorConfig | bool | None = None,
    mode: Literal["setpoint", "voltage"] = "setpoint",
    limits: LimitsConfig | None = None,
    tracker_latency_s: float = 0.035,
    tracker_interval_s: float = ...,
    exchange_timeout_s: float = 5e-4,
    realtime: bool = True,
    wake_spin_s: float = 0.0,  # s, >= 0 and < dt: wake this early and spin to each deadline
    log_path: str | PathLike[str] | None = None,
    log_decimation: int = 1,
    metadata: dict[str, object] | None = None,  # values written as str()
    program: Literal["poses", "joints"] = "poses",  # joints: open loop, no controller or tracker
    view: ViewServer | None = None,  # the live view: every telemetry item offered, never blocking
    setpoint: SetpointStreamDict | None = None,  # follow a stream (the setpoints: start pose, length)
) -> RuntimeRun: ...

# The live view (docs/live-view.md): a Foxglove WebSocket server drawing `model`; RunError
# "view_port_in_use" (the port is taken) or "invalid_argument" (a setting out of range) at start.
@type_check_only
class ViewSettingsDict(TypedDict):
    host: str  # address to listen on
    port: int  # TCP port, 0 = any free port
    scene_rate_hz: float  # Hz, (0, 60]
    client_backlog: int  # messages queued per client before the oldest are dropped for it

@type_check_only
class ViewStatsDict(TypedDict):
    ticks: int  # tick records the view read
    scenes: int  # scenes built (at most the scene rate)
    dropped: int  # items the tick dropped for the view (its ring full), never the log's
    clients: int  # clients connected now

@final
class ViewServer:
    def __new__(
        cls,
        model: RobotModel,
        *,
        host: str = ...,  # "127.0.0.1": this machine only
        port: int = 8765,
        scene_rate_hz: float = 30.0,
        client_backlog: int = 1024,
    ) -> ViewServer: ...
    @property
    def port(self) -> int: ...
    def stats(self) -> ViewStatsDict: ...
    def replay(
        self,
        time_s: Sequence[float],  # (N,) s
        log_time_ns: Sequence[int],  # (N,) ns since the epoch
        pose_setpoint: _F64,  # (N, 6) m, rad
        pose_estimate: _F64,  # (N, 6) m, rad
        joint_setpoints_rad: _F64,  # (N, 6) rad
        joint_angles_rad: _F64,  # (N, 6) rad
        tracker_log_time_ns: Sequence[int] | None = None,  # (M,) ns since the epoch
        tracker_pose: _F64 | None = None,  # (M, 6) m, rad
        *,
        speed: float = 1.0,  # x real time, > 0
    ) -> None: ...
    def close(self) -> ViewStatsDict: ...

# probe_tracker(tracker, duration_s): listen to a motion-capture tracker (its run-file dict; the body keys
# are not needed) for 0.1 to 600 s, GIL released, with the run's own driver (TrackerConfig::probe), and
# report every rigid body it streams. RunError "invalid_argument" (bad dict, duration, a kind with no
# rigid bodies), "tracker_unavailable" (cannot be reached or refused). MOCAP_TRACKER_KINDS: the kinds
# of TRACKER_DRIVER_KINDS that stream rigid bodies.

__all__ += ["MOCAP_TRACKER_KINDS", "probe_tracker"]

MOCAP_TRACKER_KINDS: list[str]

@type_check_only
class ProbeBody(TypedDict):
    """One rigid body of a probe (SI)."""

    id: int
    name: str | None  # when the tracker describes names
    frames_seen: int
    frames_tracked: int  # with a usable pose
    rate_hz: float  # NaN below two tracked samples
    interval_jitter_s: float  # NaN below three
    latency_s: float | None  # the protocol's capture -> transmit latency, when it has one
    last_pose: list[float] | None  # (x, y, z, alpha, beta, gamma) m, rad, tracker frame (z up)

@type_check_only
class ProbeResult(TypedDict):
    """What probe_tracker returns."""

    protocol: str
    version: str
    frames: int
    refused: int
    frame_gaps: int
    bodies: list[ProbeBody]
    diagnoses: list[str]  # the driver's, each saying what to change

def probe_tracker(tracker: TrackerConfig, duration_s: float) -> ProbeResult: ...
