"""Responses of one actuator (computed by the Rust core, RK4 with the input held over each sample).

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

Every refusal is a :class:`~parapose.InvalidInputError` whose ``code`` is stable and whose message
names the parameter or sample and what to change; no response ever contains NaN.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from ..errors import InvalidInputError
from ..ranges import EXPERIMENT_SAMPLES, MAX_RESPONSE_STEPS, RESPONSE_SUBSTEPS, require, require_samples
from .models import (
    LinearMotor,
    NonlinearMotor,
    Servo,
    as_motor,
    motor_arguments,
    real_number,
    translate_error,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "ActuatorResponse",
    "pulse_response",
    "servo_response",
    "sine_response",
    "step_response",
    "voltage_response",
]

#: Time grids must be equally spaced to this relative tolerance (of the sample period).
_SPACING_RTOL = 1e-6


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
        :func:`parapose.sim.plots.save_figure`.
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
    motor = as_motor(model)
    time, dt = _time_grid(t)
    volts = _signal(voltage, time.size, "voltage")
    steps = _substeps(motor, dt, substeps, time.size)
    if np.ndim(initial_state) != 1:
        raise InvalidInputError(
            f"initial_state: expected (θ rad, ω rad/s, i A), got {initial_state!r}", code="wrong_shape"
        )
    state = _signal(initial_state, 3, "initial_state")
    kind, params, epsilon = motor_arguments(motor)
    try:
        initial = (float(state[0]), float(state[1]), float(state[2]))
        angle = _core.motor_voltage_response(kind, params, epsilon, initial, dt, steps, volts)
    except _core.ActuatorError as error:
        raise translate_error(error, "voltage_response", {"voltages_v": "voltage"}) from None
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
    motor = as_motor(model)
    if not isinstance(servo, Servo):
        raise InvalidInputError(f"servo: expected a Servo, got {servo!r}", code="wrong_type")
    time, dt = _time_grid(t)
    target = _signal(setpoint, time.size, "setpoint")
    steps = _substeps(motor, dt, substeps, time.size)
    start = real_number("servo_response", "initial_angle", initial_angle)
    if not math.isfinite(start):
        raise InvalidInputError(f"initial_angle: {start} is not finite", code="non_finite")
    kind, params, epsilon = motor_arguments(motor)
    try:
        angle, volts = _core.motor_servo_response(
            kind, params, epsilon, servo._core_tuple(), start, dt, steps, target
        )
    except _core.ActuatorError as error:
        raise translate_error(error, "servo_response", {"setpoints_rad": "setpoint"}) from None
    return ActuatorResponse(time, target, angle, volts, "setpoint", motor, servo, steps)


def _grid(duration: float, rate_hz: float) -> NDArray[np.float64]:
    """``k / rate_hz`` for ``k = 0 … round(duration · rate_hz)``: at least 2 samples and at most
    :data:`~parapose.ranges.EXPERIMENT_SAMPLES` (``too_many_samples``, before allocating)."""
    length = real_number("response", "duration", duration)
    rate = real_number("response", "rate_hz", rate_hz)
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
        number = real_number(owner, name, value)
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
