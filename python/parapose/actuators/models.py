"""Actuator models of the digital twin (DESIGN.md §4, thesis §3.2): motors, the PD servo, responses.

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

Responses of one actuator (computed by the Rust core, RK4 with the input held over each sample):
:func:`voltage_response` (open loop), :func:`servo_response` (angle setpoint through the servo)
and the shorthands :func:`step_response`, :func:`pulse_response`, :func:`sine_response`. Each
returns an :class:`ActuatorResponse` that unpacks as ``t, u, theta, v = response`` and draws
itself with :meth:`ActuatorResponse.plot`.

Sampling convention (that of python-control's ``forced_response`` on a discrete-time system):
sample ``k`` is at ``t[k]``; ``angle[k] = θ(t[k])``, so ``angle[0]`` is the initial angle; input
``k`` (and the servo's voltage ``k``) is held over ``[t[k], t[k+1])`` (zero-order hold), so the last
input affects no output. python-control's *continuous-time* ``forced_response`` instead
interpolates the input linearly between samples; the two agree exactly for inputs that are
constant over each sample (``tests/test_actuators.py`` checks both ways).

:func:`actuator_set_models` gives the six differing actuators of a robot: the nominal model with a
seeded relative spread (the plant of the simulator; the hidden truth of the identification).

Every refusal is a :class:`~parapose.InvalidInputError` whose ``code`` is stable and whose message
names the parameter or sample and what to change; no response ever contains NaN.

Examples
--------
>>> from parapose.actuators import NonlinearMotor, Servo, step_response
>>> response = step_response(NonlinearMotor(), 0.2, servo=Servo(), duration=2.0)
>>> t, setpoint, theta, volts = response
>>> bool(abs(theta[-1] - 0.2) < NonlinearMotor().stiction_dead_band(Servo().kp))
True
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .errors import InvalidInputError
from .ranges import EXPERIMENT_SAMPLES, MAX_RESPONSE_STEPS, RESPONSE_SUBSTEPS, require, require_samples

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "MAX_SPREAD",
    "ActuatorResponse",
    "LinearMotor",
    "MotorModel",
    "NonlinearMotor",
    "Servo",
    "actuator_set_models",
    "pulse_response",
    "servo_response",
    "sine_response",
    "step_response",
    "voltage_response",
]

_DEFAULTS: dict[str, Any] = _core.actuator_defaults()
_LINEAR = tuple(float(v) for v in _DEFAULTS["linear"])
_NONLINEAR = tuple(float(v) for v in _DEFAULTS["nonlinear"])
_SERVO = tuple(float(v) for v in _DEFAULTS["servo"])
_EPSILON = float(_DEFAULTS["sign_epsilon"])

#: Largest relative spread (one standard deviation) :func:`actuator_set_models` accepts.
MAX_SPREAD = float(_DEFAULTS["max_spread_fraction"])

#: Time grids must be equally spaced to this relative tolerance (of the sample period).
_SPACING_RTOL = 1e-6


def _translate(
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


def _real(owner: str, name: str, value: Any) -> float:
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
        object.__setattr__(instance, field.name, _real(owner, field.name, getattr(instance, field.name)))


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
        _coerce_fields(self)
        try:
            _core.check_motor("linear", list(self.to_array()), _EPSILON)
        except _core.ActuatorError as error:
            raise _translate(error, "LinearMotor") from None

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
        _coerce_fields(self)
        try:
            _core.check_motor("nonlinear", list(self.to_array()), self.sign_epsilon)
        except _core.ActuatorError as error:
            raise _translate(error, "NonlinearMotor") from None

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
            raise _translate(error, "Servo") from None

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


def _as_motor(model: Any, name: str = "model") -> LinearMotor | NonlinearMotor:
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


def _motor_args(model: LinearMotor | NonlinearMotor) -> tuple[str, list[float], float]:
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
    nominal = _as_motor(kind, "kind")
    spread_value = _real("actuator_set_models", "spread", spread)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= int(seed) < 2**64:
        raise InvalidInputError(
            f"actuator_set_models.seed: expected an integer in [0, 2**64), got {seed!r}", code="invalid_seed"
        )
    model_kind, params, epsilon = _motor_args(nominal)
    try:
        six = _core.motor_spread_six(model_kind, params, epsilon, spread_value, int(seed))
    except _core.ActuatorError as error:
        raise _translate(error, "actuator_set_models") from None
    if isinstance(nominal, NonlinearMotor):
        return tuple(NonlinearMotor.from_array(row, sign_epsilon=nominal.sign_epsilon) for row in six)
    return tuple(LinearMotor.from_array(row) for row in six)


@dataclass(frozen=True, eq=False)
class ActuatorResponse:
    """The response of one actuator over a time grid; unpacks as ``t, u, theta, v = response``.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Sample times, s, equally spaced.
    input : ndarray, shape (N,)
        The input: voltage, V (``input_kind == "voltage"``), or angle setpoint, rad (``"setpoint"``).
    angle : ndarray, shape (N,)
        Shaft angle ``θ(time[k])``, rad (true, noise-free).
    voltage : ndarray, shape (N,)
        Armature voltage held over ``[time[k], time[k+1])``, V (the input itself in open loop).
    input_kind : {"voltage", "setpoint"}
        What :attr:`input` is.
    model : LinearMotor or NonlinearMotor
        The motor.
    servo : Servo or None
        The servo (``None`` in open loop).
    substeps : int
        RK4 steps per sample.
    """

    time: NDArray[np.float64]
    input: NDArray[np.float64]
    angle: NDArray[np.float64]
    voltage: NDArray[np.float64]
    input_kind: Literal["voltage", "setpoint"]
    model: LinearMotor | NonlinearMotor
    servo: Servo | None
    substeps: int

    def __iter__(self) -> Iterator[NDArray[np.float64]]:
        return iter((self.time, self.input, self.angle, self.voltage))

    @property
    def dt(self) -> float:
        """Sample period, s."""
        return float(self.time[1] - self.time[0])

    @property
    def error(self) -> NDArray[np.float64]:
        """Tracking error ``setpoint − angle``, rad (servoed responses only)."""
        if self.input_kind != "setpoint":
            raise InvalidInputError(
                "error: an open-loop (voltage) response has no setpoint", code="no_setpoint"
            )
        return self.input - self.angle

    def plot(self, title: str | None = None) -> Figure:
        """Angle (deg; with the setpoint when servoed) and voltage (V) over time, one figure.

        Returns a :class:`matplotlib.figure.Figure` (not registered with pyplot); save it with
        :func:`parapose.plots.save_figure`.
        """
        from matplotlib.figure import Figure

        figure = Figure(figsize=(9, 6), layout="constrained")
        top, bottom = figure.subplots(2, 1, sharex=True)
        if self.input_kind == "setpoint":
            top.plot(self.time, np.degrees(self.input), color="0.4", linestyle="--", label="setpoint")
        top.plot(self.time, np.degrees(self.angle), color="tab:blue", label="angle θ")
        top.set(ylabel="angle (deg)")
        top.legend(loc="best")
        top.grid(alpha=0.3)
        bottom.step(self.time, self.voltage, where="post", color="tab:orange", label="voltage")
        if self.servo is not None:
            for sign in (-1.0, 1.0):
                bottom.axhline(sign * self.servo.voltage_limit, color="0.6", linestyle=":", linewidth=1)
        bottom.set(xlabel="time (s)", ylabel="voltage (V)")
        bottom.grid(alpha=0.3)
        loop = "servoed" if self.servo is not None else "open loop"
        figure.suptitle(title or f"{self.model.kind} motor, {loop}, {1 / self.dt:g} Hz × {self.substeps}")
        return figure


def _time_grid(t: ArrayLike) -> tuple[NDArray[np.float64], float]:
    try:
        time = np.ascontiguousarray(t, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InvalidInputError(f"t: cannot be read as numbers ({error})") from None
    if time.ndim != 1 or time.size < 2:
        raise InvalidInputError(
            f"t: expected shape (N,) with N >= 2 equally spaced times, got {time.shape}", code="wrong_shape"
        )
    if not np.isfinite(time).all():
        index = int(np.flatnonzero(~np.isfinite(time))[0])
        raise InvalidInputError(f"t[{index}] is {time[index]}, not finite", code="non_finite_input")
    dt = float(time[-1] - time[0]) / (time.size - 1)
    steps = np.diff(time)
    if not dt > 0 or np.abs(steps - dt).max() > _SPACING_RTOL * dt:
        index = int(np.argmax(np.abs(steps - dt))) + 1
        raise InvalidInputError(
            f"t: times must increase in equal steps (mean step {dt:g} s, t[{index}] − t[{index - 1}] = "
            f"{steps[index - 1]:g} s); resample the input onto an equally spaced grid",
            code="unequal_spacing",
        )
    return time, dt


def _signal(values: ArrayLike, size: int, name: str) -> NDArray[np.float64]:
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InvalidInputError(f"{name}: cannot be read as numbers ({error})") from None
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape != (size,):
        raise InvalidInputError(
            f"{name}: expected a number or shape ({size},) (one value per time), got {array.shape}",
            code="wrong_shape",
        )
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        raise InvalidInputError(f"{name}[{bad[0]}] is {array[bad[0]]}, not finite", code="non_finite_input")
    return np.ascontiguousarray(array)


def _substeps(model: LinearMotor | NonlinearMotor, dt: float, substeps: Any, samples: int) -> int:
    """``substeps`` checked: an integer in :data:`~parapose.ranges.RESPONSE_SUBSTEPS`
    (``invalid_substeps`` below 1, ``out_of_range`` above), at most
    :data:`~parapose.ranges.MAX_RESPONSE_STEPS` RK4 steps over ``samples`` (``too_many_samples``),
    and stable for a nonlinear motor (``unstable_time_step``)."""
    if isinstance(substeps, bool) or not isinstance(substeps, numbers.Integral) or int(substeps) < 1:
        raise InvalidInputError(
            f"substeps: expected an integer >= 1, got {substeps!r}", code="invalid_substeps"
        )
    require(int(substeps), RESPONSE_SUBSTEPS, "substeps")
    if samples * int(substeps) > MAX_RESPONSE_STEPS:
        raise InvalidInputError(
            f"substeps: {samples} samples x {int(substeps)} substeps is {samples * int(substeps):.4g} RK4 "
            f"steps, more than the {MAX_RESPONSE_STEPS:.0e} allowed; use at most "
            f"{max(1, MAX_RESPONSE_STEPS // samples)} substeps or fewer samples",
            code="too_many_samples",
        )
    if isinstance(model, NonlinearMotor):
        limit = model.max_stable_time_step
        if dt / int(substeps) > limit:
            needed = math.ceil(dt / limit)
            raise InvalidInputError(
                f"substeps: an RK4 step of {dt / int(substeps):g} s is beyond the {limit:g} s the smoothed "
                f"friction of this NonlinearMotor allows (sign_epsilon {model.sign_epsilon:g} rad/s); use "
                f"substeps >= {needed} or a finer time grid",
                code="unstable_time_step",
            )
    return int(substeps)


def voltage_response(
    model: LinearMotor | NonlinearMotor | str,
    t: ArrayLike,
    voltage: ArrayLike,
    *,
    initial_state: Sequence[float] = (0.0, 0.0, 0.0),
    substeps: int = 1,
) -> ActuatorResponse:
    """Open-loop angle response to an armature voltage (no servo, no clipping).

    Parameters
    ----------
    model : LinearMotor or NonlinearMotor or {"linear", "nonlinear"}
        The motor (a name means the nominal one).
    t : array_like, shape (N,)
        Equally spaced sample times, s, N >= 2.
    voltage : float or array_like, shape (N,)
        Voltage, V, held over each sample (zero-order hold; the last value affects no output).
    initial_state : sequence of 3 floats
        ``(θ rad, ω rad/s, i A)`` at ``t[0]``; default at rest at 0.
    substeps : int
        RK4 steps per sample, 1 to 10 000 (for the nonlinear model ``dt / substeps`` must not
        exceed :attr:`NonlinearMotor.max_stable_time_step`); ``N · substeps`` at most
        :data:`~parapose.ranges.MAX_RESPONSE_STEPS`.

    Returns
    -------
    ActuatorResponse
        ``input_kind == "voltage"``, ``voltage`` equal to the input.

    Raises
    ------
    InvalidInputError
        On a bad grid, shape, NaN, parameter, or a diverging simulation (``code == "diverged"``);
        ``out_of_range`` for more than 10 000 substeps, ``too_many_samples`` for more than
        :data:`~parapose.ranges.MAX_RESPONSE_STEPS` RK4 steps (both refused before any compute).
    """
    motor = _as_motor(model)
    time, dt = _time_grid(t)
    volts = _signal(voltage, time.size, "voltage")
    steps = _substeps(motor, dt, substeps, time.size)
    if np.ndim(initial_state) != 1:
        raise InvalidInputError(
            f"initial_state: expected (θ rad, ω rad/s, i A), got {initial_state!r}", code="wrong_shape"
        )
    state = _signal(initial_state, 3, "initial_state")
    kind, params, epsilon = _motor_args(motor)
    try:
        initial = (float(state[0]), float(state[1]), float(state[2]))
        angle = _core.motor_voltage_response(kind, params, epsilon, initial, dt, steps, volts)
    except _core.ActuatorError as error:
        raise _translate(error, "voltage_response", {"voltages_v": "voltage"}) from None
    return ActuatorResponse(time, volts, angle, volts, "voltage", motor, None, steps)


def servo_response(
    model: LinearMotor | NonlinearMotor | str,
    servo: Servo,
    t: ArrayLike,
    setpoint: ArrayLike,
    *,
    initial_angle: float = 0.0,
    substeps: int = 1,
) -> ActuatorResponse:
    """Angle response of the servoed actuator to an angle setpoint.

    At each sample the servo turns ``setpoint[k]`` and ``θ(t[k])`` (ideal measurement) into
    ``V_k``, held over the sample (see :class:`Servo`; the first update is bumpless).

    Parameters
    ----------
    model : LinearMotor or NonlinearMotor or {"linear", "nonlinear"}
        The motor.
    servo : Servo
        The PD servo.
    t : array_like, shape (N,)
        Equally spaced sample times, s, N >= 2 (the servo runs at ``1 / dt``).
    setpoint : float or array_like, shape (N,)
        Angle setpoint, rad.
    initial_angle : float
        Angle at ``t[0]``, rad, from rest.
    substeps : int
        RK4 steps per sample, 1 to 10 000, ``N · substeps`` at most
        :data:`~parapose.ranges.MAX_RESPONSE_STEPS`; the servo still updates once per sample.

    Returns
    -------
    ActuatorResponse
        ``input_kind == "setpoint"``; ``voltage`` the servo's output, within ``±voltage_limit``.
    """
    motor = _as_motor(model)
    if not isinstance(servo, Servo):
        raise InvalidInputError(f"servo: expected a Servo, got {servo!r}", code="wrong_type")
    time, dt = _time_grid(t)
    target = _signal(setpoint, time.size, "setpoint")
    steps = _substeps(motor, dt, substeps, time.size)
    start = _real("servo_response", "initial_angle", initial_angle)
    if not math.isfinite(start):
        raise InvalidInputError(f"initial_angle: {start} is not finite", code="non_finite")
    kind, params, epsilon = _motor_args(motor)
    try:
        angle, volts = _core.motor_servo_response(
            kind, params, epsilon, servo._core_tuple(), start, dt, steps, target
        )
    except _core.ActuatorError as error:
        raise _translate(error, "servo_response", {"setpoints_rad": "setpoint"}) from None
    return ActuatorResponse(time, target, angle, volts, "setpoint", motor, servo, steps)


def _grid(duration: float, rate_hz: float) -> NDArray[np.float64]:
    """``k / rate_hz`` for ``k = 0 … round(duration · rate_hz)``: at least 2 samples and at most
    :data:`~parapose.ranges.EXPERIMENT_SAMPLES` (``too_many_samples``, before allocating)."""
    length = _real("response", "duration", duration)
    rate = _real("response", "rate_hz", rate_hz)
    if not (math.isfinite(length) and length > 0 and math.isfinite(rate) and rate > 0):
        raise InvalidInputError(
            f"duration ({length} s) and rate_hz ({rate} Hz) must be finite and > 0; e.g. 2 s at 1000 Hz",
            code="invalid_grid",
        )
    count = require_samples("duration", length, rate, int(EXPERIMENT_SAMPLES.maximum))
    if count < 2:
        raise InvalidInputError(
            f"duration {length} s at {rate} Hz gives fewer than 2 samples; lengthen it", code="invalid_grid"
        )
    return np.arange(count, dtype=np.float64) / rate


def _respond(
    model: LinearMotor | NonlinearMotor | str,
    servo: Servo | None,
    time: NDArray[np.float64],
    signal: NDArray[np.float64],
    substeps: int,
    initial_angle: float,
) -> ActuatorResponse:
    if servo is None:
        return voltage_response(
            model, time, signal, initial_state=(initial_angle, 0.0, 0.0), substeps=substeps
        )
    return servo_response(model, servo, time, signal, initial_angle=initial_angle, substeps=substeps)


def _finite(owner: str, **values: Any) -> dict[str, float]:
    out = {}
    for name, value in values.items():
        number = _real(owner, name, value)
        if not math.isfinite(number):
            raise InvalidInputError(f"{owner}.{name}: {number} is not finite", code="non_finite")
        out[name] = number
    return out


def step_response(
    model: LinearMotor | NonlinearMotor | str,
    amplitude: float,
    *,
    servo: Servo | None = None,
    start: float = 0.0,
    duration: float = 2.0,
    rate_hz: float = 1000.0,
    substeps: int = 1,
    initial_angle: float = 0.0,
) -> ActuatorResponse:
    """Response to a step of ``amplitude`` at ``start``: the input is ``amplitude`` at every sample
    with ``t >= start`` and 0 before.

    ``amplitude`` is a voltage (V) in open loop (``servo=None``) or an angle setpoint (rad, relative
    to 0, not to ``initial_angle``) through ``servo``. Times ``k / rate_hz`` for
    ``k = 0 … round(duration · rate_hz)``, at most 10⁷ samples
    (:data:`~parapose.ranges.EXPERIMENT_SAMPLES`; more is ``too_many_samples``, refused before
    anything is allocated); see :func:`voltage_response` for the other arguments.
    """
    values = _finite("step_response", amplitude=amplitude, start=start)
    time = _grid(duration, rate_hz)
    signal = np.where(time >= values["start"], values["amplitude"], 0.0)
    return _respond(model, servo, time, signal, substeps, initial_angle)


def pulse_response(
    model: LinearMotor | NonlinearMotor | str,
    amplitude: float,
    width: float,
    *,
    servo: Servo | None = None,
    start: float = 0.0,
    duration: float = 2.0,
    rate_hz: float = 1000.0,
    substeps: int = 1,
    initial_angle: float = 0.0,
) -> ActuatorResponse:
    """Response to a rectangular pulse: ``amplitude`` at the samples with
    ``start <= t < start + width`` (s), 0 elsewhere; the thesis identified its models on such
    pulses (§3.3). ``amplitude`` is V in open loop, rad through ``servo``; see :func:`step_response`.
    """
    values = _finite("pulse_response", amplitude=amplitude, width=width, start=start)
    if values["width"] <= 0:
        raise InvalidInputError(
            f"pulse_response.width: {values['width']} s, must be > 0", code="non_positive"
        )
    time = _grid(duration, rate_hz)
    inside = (time >= values["start"]) & (time < values["start"] + values["width"])
    return _respond(model, servo, time, np.where(inside, values["amplitude"], 0.0), substeps, initial_angle)


def sine_response(
    model: LinearMotor | NonlinearMotor | str,
    amplitude: float,
    frequency_hz: float,
    *,
    servo: Servo | None = None,
    phase: float = 0.0,
    offset: float = 0.0,
    duration: float = 2.0,
    rate_hz: float = 1000.0,
    substeps: int = 1,
    initial_angle: float = 0.0,
) -> ActuatorResponse:
    """Response to ``offset + amplitude · sin(2π frequency_hz t + phase)`` sampled at each ``t`` (and
    held over the sample); ``amplitude`` and ``offset`` in V open loop or rad through ``servo``,
    ``phase`` in rad. See :func:`step_response` for the other arguments.
    """
    values = _finite(
        "sine_response", amplitude=amplitude, frequency_hz=frequency_hz, phase=phase, offset=offset
    )
    if values["frequency_hz"] < 0:
        raise InvalidInputError(
            f"sine_response.frequency_hz: {values['frequency_hz']} Hz, must be >= 0", code="negative"
        )
    time = _grid(duration, rate_hz)
    signal = values["offset"] + values["amplitude"] * np.sin(
        2.0 * np.pi * values["frequency_hz"] * time + values["phase"]
    )
    return _respond(model, servo, time, signal, substeps, initial_angle)
