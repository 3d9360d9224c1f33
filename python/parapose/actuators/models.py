"""Actuator models of the digital twin (docs/design.md §4, thesis §3.2): the two motors and the PD servo.

Parameter objects (frozen dataclasses, SI units, validated when built; the defaults are the
thesis's identified values):

- :class:`LinearMotor` — ``J θ'' + b θ' = K i``, ``L i' + R i = V − K θ'`` (eq. 3.3–3.4), i.e.
  ``Θ/V = K / (J L s³ + (J R + b L) s² + (b R + K²) s)``; table 3.1.
- :class:`NonlinearMotor` — Coulomb and Stribeck friction (eq. 3.21–3.22), table 3.3 point B::

      ω' = −K1 ω − K2 sgn(ω) − K3 exp(−K4 |ω|) sgn(ω) + K5 i
      i' =  K6 V − K7 ω − K8 i                  θ' = ω

  with ``sgn(ω)`` smoothed as ``tanh(ω / sign_epsilon)`` so that fixed-step RK4 is stable.
- :class:`Servo` — the actuators' built-in PD on the error (eq. 3.24, table 3.1), derivative
  through the filter ``1/(τ s + 1)``, output clamped to ``±voltage_limit``; discrete, once per
  sample, bumpless on its first update.

:func:`actuator_set_models` gives the six differing actuators of a robot: the nominal model with a
seeded relative spread (the plant of the simulator; the hidden truth of the identification).

Every refusal is a :class:`~parapose.InvalidInputError` whose ``code`` is stable and whose message
names the parameter and what to change.
"""

from __future__ import annotations

import dataclasses
import numbers
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from ..errors import InvalidInputError

if TYPE_CHECKING:
    pass

__all__ = [
    "MAX_SPREAD",
    "LinearMotor",
    "MotorModel",
    "NonlinearMotor",
    "Servo",
    "actuator_set_models",
]

_DEFAULTS = _core.actuator_defaults()
_LINEAR = tuple(float(v) for v in _DEFAULTS["linear"])
_NONLINEAR = tuple(float(v) for v in _DEFAULTS["nonlinear"])
_SERVO = tuple(float(v) for v in _DEFAULTS["servo"])
_EPSILON = float(_DEFAULTS["sign_epsilon"])

#: Largest relative spread (one standard deviation) :func:`actuator_set_models` accepts.
MAX_SPREAD = float(_DEFAULTS["max_spread_fraction"])


def translate_error(
    error: _core.ActuatorError, owner: str, names: dict[str, str] | None = None
) -> InvalidInputError:
    """The public error of a core ``ActuatorError``: ``owner.field: detail`` with the stable code."""
    code, parameter, index, message = error.args
    if parameter is None or code == "diverged":
        return InvalidInputError(f"{owner}: {message}", code=code)
    name = (names or {}).get(parameter, parameter)
    if index is not None:  # a sample of an input signal: the core's message names it already
        return InvalidInputError(f"{owner}: {message.replace(parameter, name, 1)}", code=code)
    detail = message.split(": ", 1)[1] if message.startswith(f"{parameter}: ") else message
    return InvalidInputError(f"{owner}.{name}: {detail}", code=code)


def real_number(owner: str, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInputError(
            f"{owner}.{name}: expected a real number, got {type(value).__name__} ({value!r})",
            code="wrong_type",
        )
    return float(value)


def _coerce_fields(instance: Any) -> None:
    """Replace every field of a frozen dataclass by its float value (refusing non-numbers)."""
    owner = type(instance).__name__
    for field in dataclasses.fields(instance):
        object.__setattr__(
            instance, field.name, real_number(owner, field.name, getattr(instance, field.name))
        )


def _check_motor(motor: LinearMotor | NonlinearMotor) -> None:
    """A motor's ``__post_init__``: its fields made floats, then its parameters (and smoothing ε, the
    nominal one for the linear model) checked by the core, a refusal naming ``Owner.field``."""
    _coerce_fields(motor)
    sign_epsilon = getattr(motor, "sign_epsilon", _EPSILON)
    try:
        _core.check_motor(motor.kind, list(motor.to_array()), sign_epsilon)
    except _core.ActuatorError as error:
        raise translate_error(error, type(motor).__name__) from None


@dataclass(frozen=True)
class LinearMotor:
    """The linear BLDC motor model (eq. 3.3–3.4); defaults: table 3.1 as identified.

    Attributes
    ----------
    K : float
        Torque and back-EMF constant, N·m/A = V·s/rad (> 0).
    J : float
        Rotor and reflected load inertia, kg·m² (> 0).
    b : float
        Viscous friction, N·m·s/rad (>= 0).
    L : float
        Armature inductance, H (> 0).
    R : float
        Armature resistance, Ω (>= 0).
    """

    K: float = _LINEAR[0]
    J: float = _LINEAR[1]
    b: float = _LINEAR[2]
    L: float = _LINEAR[3]
    R: float = _LINEAR[4]

    kind: ClassVar[str] = "linear"
    #: Parameter names in the order of :meth:`to_array`.
    names: ClassVar[tuple[str, ...]] = tuple(_DEFAULTS["linear_names"])

    def __post_init__(self) -> None:
        _check_motor(self)

    @classmethod
    def nominal(cls) -> LinearMotor:
        """Table 3.1: ``K = 0.93930, J = 0.00619, b = 0.15977, L = 0.73001, R = 0.00689``."""
        return cls()

    @classmethod
    def from_array(cls, values: ArrayLike) -> LinearMotor:
        """From ``[K, J, b, L, R]`` (SI)."""
        return cls(*_parameter_row(values, 5, "LinearMotor"))

    def to_array(self) -> NDArray[np.float64]:
        """``[K, J, b, L, R]``, shape (5,)."""
        return np.array([self.K, self.J, self.b, self.L, self.R], dtype=np.float64)

    def transfer_function(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``Θ(s)/V(s)`` as ``(numerator, denominator)`` coefficients, highest power first (rad/V).

        ``([K], [J L, J R + b L, b R + K², 0])``: the convention of ``control.tf`` and
        ``scipy.signal``.
        """
        K, J, b, L, R = self.to_array()
        return np.array([K]), np.array([J * L, J * R + b * L, b * R + K * K, 0.0])

    def state_space(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(A, B, C, D)`` with state ``(θ rad, ω rad/s, i A)``, input ``V``, output ``θ``."""
        K, J, b, L, R = self.to_array()
        A = np.array([[0.0, 1.0, 0.0], [0.0, -b / J, K / J], [0.0, -K / L, -R / L]])
        return A, np.array([[0.0], [0.0], [1.0 / L]]), np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 1))

    def steady_velocity(self, voltage: float) -> float:
        """Angular velocity under a constant voltage (V), ``K V / (b R + K²)``, rad/s."""
        return self.K * float(voltage) / (self.b * self.R + self.K * self.K)


@dataclass(frozen=True)
class NonlinearMotor:
    """The nonlinear friction motor model (eq. 3.21–3.22); defaults: table 3.3 point B.

    Attributes
    ----------
    K1 : float
        Viscous friction rate, 1/s (>= 0).
    K2 : float
        Coulomb friction, rad/s² (>= 0).
    K3 : float
        Stribeck excess friction, rad/s² (>= 0).
    K4 : float
        Stribeck decay, s/rad (>= 0).
    K5 : float
        Torque gain, rad/(s²·A) (> 0).
    K6 : float
        Input gain, A/(V·s) (> 0).
    K7 : float
        Back-EMF gain, A/rad (>= 0).
    K8 : float
        Electrical rate, 1/s (> 0).
    sign_epsilon : float
        Smoothing of ``sgn(ω) ≈ tanh(ω / sign_epsilon)``, rad/s (> 0; numerical, not physical;
        default 1e-3: the motor in stiction creeps at most at about this speed, and RK4 is stable
        up to :attr:`max_stable_time_step` ≈ 6.3 ms).
    """

    K1: float = _NONLINEAR[0]
    K2: float = _NONLINEAR[1]
    K3: float = _NONLINEAR[2]
    K4: float = _NONLINEAR[3]
    K5: float = _NONLINEAR[4]
    K6: float = _NONLINEAR[5]
    K7: float = _NONLINEAR[6]
    K8: float = _NONLINEAR[7]
    sign_epsilon: float = _EPSILON

    kind: ClassVar[str] = "nonlinear"
    #: Parameter names in the order of :meth:`to_array`.
    names: ClassVar[tuple[str, ...]] = tuple(_DEFAULTS["nonlinear_names"])

    def __post_init__(self) -> None:
        _check_motor(self)

    @classmethod
    def nominal(cls) -> NonlinearMotor:
        """Table 3.3 point B: ``K = [0.986, 0.3199, 0.119, 0.613, 18.791, 4.349, 4.965, 11.606]``."""
        return cls()

    @classmethod
    def from_array(cls, values: ArrayLike, sign_epsilon: float = _EPSILON) -> NonlinearMotor:
        """From ``[K1, …, K8]`` and the smoothing ε (rad/s)."""
        K1, K2, K3, K4, K5, K6, K7, K8 = _parameter_row(values, 8, "NonlinearMotor")
        return cls(K1, K2, K3, K4, K5, K6, K7, K8, sign_epsilon=sign_epsilon)

    def to_array(self) -> NDArray[np.float64]:
        """``[K1, …, K8]``, shape (8,) (without ``sign_epsilon``)."""
        return np.array(
            [self.K1, self.K2, self.K3, self.K4, self.K5, self.K6, self.K7, self.K8], dtype=np.float64
        )

    def stiction_dead_band(self, kp: float) -> float:
        """Half-width of the stiction dead band of a servo of proportional gain ``kp`` (V/rad), rad.

        At rest the servo's current ``K6 kp e / K8`` cannot overcome the breakaway friction
        ``K2 + K3`` while ``|e| < (K2 + K3) K8 / (K5 K6 kp)``: a servoed step settles within it.
        """
        return float(_core.nonlinear_motor_limits(list(self.to_array()), self.sign_epsilon, float(kp))[0])

    @property
    def max_stable_time_step(self) -> float:
        """Largest RK4 step stable on the smoothed friction near ω = 0, s."""
        return float(_core.nonlinear_motor_limits(list(self.to_array()), self.sign_epsilon, 1.0)[1])


MotorModel: TypeAlias = "LinearMotor | NonlinearMotor"
"""Either motor model."""


@dataclass(frozen=True)
class Servo:
    """The actuators' built-in PD servo (eq. 3.24); defaults: table 3.1, ±10 V, τ = 10 ms.

    Once per sample of period ``dt``::

        e_k = setpoint_k − θ_k
        d_k = a d_{k−1} + (1 − a) (e_k − e_{k−1}) / dt,   a = exp(−dt / τ)
        V_k = clamp(kp e_k + kd d_k, −voltage_limit, voltage_limit)

    i.e. the derivative of the error through ``1/(τ s + 1)``, discretised exactly for an error that
    is linear over each sample; the first update starts from ``e_{−1} = e_0`` (no kick).

    Attributes
    ----------
    kp : float
        Proportional gain, V/rad (>= 0).
    kd : float
        Derivative gain, V·s/rad (>= 0).
    voltage_limit : float
        Output saturation, V (> 0): the ±10 V of the data-acquisition card.
    derivative_filter_tau : float
        Time constant of the derivative filter, s (>= 0; 0 = plain backward difference).
    """

    kp: float = _SERVO[0]
    kd: float = _SERVO[1]
    voltage_limit: float = _SERVO[2]
    derivative_filter_tau: float = _SERVO[3]

    def __post_init__(self) -> None:
        _coerce_fields(self)
        try:
            _core.check_servo(self._core_tuple())
        except _core.ActuatorError as error:
            raise translate_error(error, "Servo") from None

    @classmethod
    def nominal(cls) -> Servo:
        """Table 3.1: ``kp = 8.46373 V/rad``, ``kd = 0.86471 V·s/rad``, ±10 V, τ = 10 ms."""
        return cls()

    def transfer_function(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The unsaturated continuous PD ``kp + kd s / (τ s + 1)`` as ``(numerator, denominator)``
        coefficients, highest power first (V/rad): ``([kp τ + kd, kp], [τ, 1])``."""
        tau = self.derivative_filter_tau
        return np.array([self.kp * tau + self.kd, self.kp]), np.array([tau, 1.0])

    def _core_tuple(self) -> tuple[float, float, float, float]:
        return (self.kp, self.kd, self.voltage_limit, self.derivative_filter_tau)


def _parameter_row(values: ArrayLike, count: int, owner: str) -> list[float]:
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InvalidInputError(f"{owner}: parameters cannot be read as numbers ({error})") from None
    if array.shape != (count,):
        raise InvalidInputError(
            f"{owner}: expected {count} parameters, got shape {array.shape}", code="wrong_length"
        )
    return [float(v) for v in array]


def as_motor(model: Any, name: str = "model") -> LinearMotor | NonlinearMotor:
    if isinstance(model, LinearMotor | NonlinearMotor):
        return model
    if model == "linear":
        return LinearMotor()
    if model == "nonlinear":
        return NonlinearMotor()
    raise InvalidInputError(
        f"{name}: expected a LinearMotor, a NonlinearMotor, 'linear' or 'nonlinear' (nominal), got {model!r}",
        code="wrong_type",
    )


def motor_arguments(model: LinearMotor | NonlinearMotor) -> tuple[str, list[float], float]:
    epsilon = model.sign_epsilon if isinstance(model, NonlinearMotor) else _EPSILON
    return model.kind, [float(v) for v in model.to_array()], epsilon


def actuator_set_models(
    kind: str | LinearMotor | NonlinearMotor = "nonlinear", spread: float = 0.03, seed: int = 0
) -> tuple[LinearMotor, ...] | tuple[NonlinearMotor, ...]:
    """The six motor models of a robot's actuators: a nominal model with a seeded spread.

    Each physical parameter of actuator ``i`` is the nominal one times
    ``1 + spread · clamp(z, −3, 3)``, ``z ~ N(0, 1)``, drawn in actuator then parameter order from
    stream 0 of ``seed`` (the Rust core's ``MotorModel::spread_six``, so the simulator's
    ``ActuatorSet::with_spread`` with the same seed builds the same six). ``sign_epsilon`` is not
    spread.

    Parameters
    ----------
    kind : {"linear", "nonlinear"} or LinearMotor or NonlinearMotor
        The nominal model: table 3.1, table 3.3 point B, or the one given.
    spread : float
        One standard deviation, relative, within ``[0, 0.3]``; a few percent (default 0.03)
        matches the differences between the thesis's six actuators (tables 3.2, 3.4, 3.5).
    seed : int
        Seed, ``0 <= seed < 2**64``; the same seed gives the same six on every run and machine.

    Returns
    -------
    tuple of 6 LinearMotor or 6 NonlinearMotor
    """
    nominal = as_motor(kind, "kind")
    spread_value = real_number("actuator_set_models", "spread", spread)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= int(seed) < 2**64:
        raise InvalidInputError(
            f"actuator_set_models.seed: expected an integer in [0, 2**64), got {seed!r}", code="invalid_seed"
        )
    model_kind, params, epsilon = motor_arguments(nominal)
    try:
        six = _core.motor_spread_six(model_kind, params, epsilon, spread_value, int(seed))
    except _core.ActuatorError as error:
        raise translate_error(error, "actuator_set_models") from None
    if isinstance(nominal, NonlinearMotor):
        return tuple(NonlinearMotor.from_array(row, sign_epsilon=nominal.sign_epsilon) for row in six)
    return tuple(LinearMotor.from_array(row) for row in six)
