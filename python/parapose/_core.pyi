# Hand-written stub of the Rust extension `parapose._core`; `make lint` checks it with mypy stubtest.
# SI units throughout (m, rad, s). Shapes in comments. Use the `parapose` API, not this module.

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
