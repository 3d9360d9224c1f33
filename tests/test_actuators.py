"""Tests of `parapose.actuators`: parameters, responses, the six-actuator spread, bad input, and the
linear model and servo loop against python-control.

Sampling semantics (the heart of the python-control comparison): our responses hold each input
sample over its period (zero-order hold) and report the angle at the sample times. python-control's
``forced_response`` on a *continuous* system instead interpolates the input linearly between
samples; on a *discrete* system from ``sample_system(sys, dt, "zoh")`` it is exactly our zero-order
hold. So the tight comparisons are (a) a voltage step from t = 0, where linear interpolation and
zero-order hold are the same input, against the continuous system, and (b) any input against the
zero-order-hold discretisation. The remaining difference is RK4's truncation error (~1e-9 of the
amplitude at 1 kHz here); the tolerance is 1e-6 of the response amplitude.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from matplotlib.figure import Figure

from parapose import InvalidInputError
from parapose.actuators import (
    ActuatorResponse,
    LinearMotor,
    NonlinearMotor,
    Servo,
    actuator_set_models,
    pulse_response,
    servo_response,
    sine_response,
    step_response,
    voltage_response,
)

DT = 1e-3
TIME = np.arange(2001) * DT  # 2 s at 1 kHz
RELATIVE_TOLERANCE = 1e-6
"""Largest |θ_parapose − θ_control| over the run, relative to the largest |θ_control| (tight checks)."""


def relative_error(ours: np.ndarray, reference: np.ndarray) -> float:
    return float(np.abs(ours - reference).max() / np.abs(reference).max())


def linear_plant() -> control.TransferFunction:
    """``K / (J L s³ + (J R + b L) s² + (b R + K²) s)`` of the nominal model, typed in from
    docs/design.md §4."""
    K, J, b, L, R = 0.93930, 0.00619, 0.15977, 0.73001, 0.00689
    return control.tf([K], [J * L, J * R + b * L, b * R + K**2, 0.0])


# --- parameters -----------------------------------------------------------------------------------


def test_nominal_parameters_are_the_thesis_tables() -> None:
    assert LinearMotor() == LinearMotor.nominal()
    np.testing.assert_array_equal(LinearMotor().to_array(), [0.93930, 0.00619, 0.15977, 0.73001, 0.00689])
    assert LinearMotor.names == ("K", "J", "b", "L", "R")
    np.testing.assert_array_equal(
        NonlinearMotor().to_array(), [0.986, 0.3199, 0.119, 0.613, 18.791, 4.349, 4.965, 11.606]
    )
    assert NonlinearMotor().sign_epsilon == 1e-3
    assert NonlinearMotor.names == tuple(f"K{i}" for i in range(1, 9))
    assert Servo() == Servo(kp=8.46373, kd=0.86471, voltage_limit=10.0, derivative_filter_tau=0.01)
    assert Servo.nominal() == Servo()
    # Round trips and the transfer function of docs/design.md §4.
    assert LinearMotor.from_array(LinearMotor().to_array()) == LinearMotor()
    assert NonlinearMotor.from_array(NonlinearMotor().to_array()) == NonlinearMotor()
    num, den = LinearMotor().transfer_function()
    reference = linear_plant()
    np.testing.assert_allclose(num, reference.num[0][0], rtol=1e-15)
    np.testing.assert_allclose(den, reference.den[0][0], rtol=1e-15)
    A, B, C, D = LinearMotor().state_space()
    np.testing.assert_allclose(
        control.ss2tf(A, B, C, D).den[0][0] / (1 / (0.00619 * 0.73001)), reference.den[0][0], rtol=1e-12
    )
    assert LinearMotor().steady_velocity(2.0) == pytest.approx(2 * 0.9393 / (0.15977 * 0.00689 + 0.9393**2))
    # The documented dead band and RK4 stability limit of point B.
    assert NonlinearMotor().stiction_dead_band(8.46373) == pytest.approx(
        (0.3199 + 0.119) * 11.606 / (18.791 * 4.349 * 8.46373), rel=1e-14
    )
    assert 6.0e-3 < NonlinearMotor().max_stable_time_step < 6.6e-3


BAD_PARAMETERS = [
    (lambda: LinearMotor(J=0.0), "non_positive", "LinearMotor.J: value is 0, must be > 0"),
    (lambda: LinearMotor(b=-0.1), "negative", "LinearMotor.b: value is -0.1, must be >= 0"),
    (lambda: LinearMotor(L=math.nan), "non_finite", "LinearMotor.L"),
    (lambda: NonlinearMotor(K5=0), "non_positive", "NonlinearMotor.K5"),
    (lambda: NonlinearMotor(sign_epsilon=0.0), "non_positive", "NonlinearMotor.sign_epsilon"),
    (lambda: Servo(voltage_limit=0.0), "non_positive", "Servo.voltage_limit"),
    (lambda: Servo(kd=-1.0), "negative", "Servo.kd"),
    (lambda: Servo(derivative_filter_tau=math.inf), "non_finite", "Servo.derivative_filter_tau"),
    (lambda: LinearMotor(K="1"), "wrong_type", "LinearMotor.K: expected a real number, got str"),
    (lambda: Servo(kp=True), "wrong_type", "Servo.kp"),
    (lambda: LinearMotor.from_array([1.0, 2.0]), "wrong_length", "expected 5 parameters"),
]
"""Motor and servo parameters refused: ``(build, code, text)``, the refusal naming the field; checked
with the bad requests in :func:`test_bad_parameters_and_requests_raise_typed_errors`."""


def test_zero_resistance_and_no_stribeck_are_allowed_and_ints_become_floats() -> None:
    assert LinearMotor(R=0).R == 0.0
    assert isinstance(LinearMotor(K=1).K, float)
    assert NonlinearMotor(K3=0.0).K3 == 0.0
    assert Servo(kp=0, kd=0).kp == 0.0


# --- responses: shape, unpacking, plotting, bad input -----------------------------------------------


def test_response_unpacks_plots_and_follows_the_sampling_convention() -> None:
    response = pulse_response("linear", 0.5, 0.4, servo=Servo(), start=0.1, duration=1.5)
    assert isinstance(response, ActuatorResponse)
    t, setpoint, theta, volts = response
    assert t.shape == setpoint.shape == theta.shape == volts.shape == (1501,)
    assert response.dt == pytest.approx(1e-3)
    assert theta[0] == 0.0  # angle[k] = θ(t[k]): the initial angle first
    assert setpoint[99] == 0.0 and setpoint[100] == 0.5 and setpoint[499] == 0.5 and setpoint[500] == 0.0
    assert np.abs(volts).max() <= 10.0
    assert theta.max() > 0.45 and abs(theta[-1]) < 0.01
    np.testing.assert_array_equal(response.error, setpoint - theta)
    figure = response.plot()
    assert isinstance(figure, Figure) and len(figure.axes) == 2
    # Open loop: the voltage is the input, and there is no setpoint.
    open_loop = step_response("nonlinear", 2.0, duration=0.5)
    np.testing.assert_array_equal(open_loop.voltage, open_loop.input)
    assert open_loop.input_kind == "voltage" and open_loop.servo is None
    with pytest.raises(InvalidInputError, match="no setpoint"):
        _ = open_loop.error
    assert isinstance(open_loop.plot("custom"), Figure)


def test_shorthands_equal_the_general_functions() -> None:
    motor, servo = NonlinearMotor(), Servo()
    t = np.arange(1001) / 1000.0  # the shorthands' grid: k / rate_hz
    sine = sine_response(motor, 0.2, 1.5, servo=servo, phase=0.3, offset=0.05, duration=1.0)
    general = servo_response(motor, servo, t, 0.05 + 0.2 * np.sin(2 * np.pi * 1.5 * t + 0.3))
    np.testing.assert_array_equal(sine.angle, general.angle)
    np.testing.assert_array_equal(sine.voltage, general.voltage)
    step = step_response(motor, 1.5, start=0.25, duration=1.0)
    general = voltage_response(motor, t, np.where(t >= 0.25, 1.5, 0.0))
    np.testing.assert_array_equal(step.angle, general.angle)
    # The initial angle is where the shaft starts; the setpoint is absolute.
    held = step_response(motor, 0.3, servo=servo, initial_angle=0.3, duration=0.5)
    assert np.abs(held.angle - 0.3).max() < 1e-12


@pytest.mark.parametrize(
    ("call", "code", "text"),
    [
        *BAD_PARAMETERS,
        (lambda: voltage_response("linear", [0.0, 1e-3, 3e-3], 1.0), "unequal_spacing", "equal steps"),
        (lambda: voltage_response("linear", [0.0], 1.0), "wrong_shape", "N >= 2"),
        (lambda: voltage_response("linear", [0.0, math.nan, 2.0], 1.0), "non_finite_input", "t[1]"),
        (lambda: voltage_response("linear", TIME, np.ones(5)), "wrong_shape", "voltage"),
        (
            lambda: voltage_response("linear", TIME, np.where(TIME > 1, math.nan, 0.0)),
            "non_finite_input",
            "voltage[1001] is nan",
        ),
        (lambda: voltage_response("nope", TIME, 1.0), "wrong_type", "model"),
        (lambda: voltage_response("linear", TIME, 1.0, substeps=0), "invalid_substeps", "substeps"),
        (lambda: voltage_response("linear", TIME, 1.0, initial_state=(0.0, 1.0)), "wrong_shape", "initial"),
        (lambda: servo_response("linear", "servo", TIME, 0.1), "wrong_type", "servo"),
        (
            lambda: servo_response("linear", Servo(), TIME, 0.1, initial_angle=math.inf),
            "non_finite",
            "initial",
        ),
        (lambda: step_response("linear", 1.0, duration=-1.0), "invalid_grid", "duration"),
        (lambda: pulse_response("linear", 1.0, 0.0), "non_positive", "width"),
        (lambda: sine_response("linear", 1.0, -2.0), "negative", "frequency_hz"),
        (lambda: step_response("linear", math.nan), "non_finite", "amplitude"),
        # 10 ms steps are beyond the nonlinear model's RK4 stability limit: refused, with the fix.
        (lambda: step_response("nonlinear", 1.0, rate_hz=100.0), "unstable_time_step", "substeps >= 2"),
        # A linear motor integrated at 100 s per step diverges: refused at the sample, never NaN.
        (lambda: voltage_response("linear", np.arange(200) * 100.0, 1.0), "diverged", "at sample"),
    ],
)
def test_bad_parameters_and_requests_raise_typed_errors(call: object, code: str, text: str) -> None:
    with pytest.raises(InvalidInputError) as info:
        call()  # type: ignore[operator]
    assert info.value.code == code
    assert text in str(info.value)


def test_substeps_make_the_unstable_rate_usable() -> None:
    coarse = step_response("nonlinear", 0.2, servo=Servo(), rate_hz=100.0, substeps=10)
    assert np.isfinite(coarse.angle).all()
    assert abs(coarse.angle[-1] - 0.2) < NonlinearMotor().stiction_dead_band(Servo().kp)


# --- the linear model against python-control ----------------------------------------------------------


def test_voltage_step_from_rest_equals_the_continuous_forced_response() -> None:
    # A step from t = 0 is the same input under linear interpolation and zero-order hold.
    ours = step_response(LinearMotor(), 1.0, duration=2.0)
    reference = control.forced_response(linear_plant(), ours.time, np.ones_like(ours.time))
    error = relative_error(ours.angle, reference.outputs)
    assert error < RELATIVE_TOLERANCE, error  # measured: 9e-12


@pytest.mark.parametrize(
    "signal",
    ["pulse", "sine", "random"],
)
def test_linear_voltage_response_equals_forced_response_with_zero_order_hold(signal: str) -> None:
    rng = np.random.default_rng(7)
    voltage = {
        "pulse": np.where((TIME >= 0.1) & (TIME < 0.5), 2.0, 0.0),
        "sine": 3.0 * np.sin(2 * np.pi * 1.0 * TIME),
        "random": rng.normal(0.0, 2.0, TIME.size),
    }[signal]
    ours = voltage_response(LinearMotor(), TIME, voltage)
    plant = control.sample_system(linear_plant(), DT, method="zoh")
    reference = control.forced_response(plant, TIME, voltage)
    error = relative_error(ours.angle, reference.outputs)
    assert error < RELATIVE_TOLERANCE, error  # measured: 2.3e-9 to 2.7e-9


def test_initial_state_matches_the_state_space_model() -> None:
    motor = LinearMotor()
    plant = control.sample_system(control.ss(*motor.state_space()), DT, method="zoh")
    initial = (0.1, 0.5, -0.2)
    voltage = np.where((TIME >= 0.1) & (TIME < 0.5), 2.0, 0.0)
    ours = voltage_response(motor, TIME, voltage, initial_state=initial)
    reference = control.forced_response(plant, TIME, voltage, X0=initial)
    assert ours.angle[0] == 0.1
    assert relative_error(ours.angle, reference.outputs) < RELATIVE_TOLERANCE  # measured: 9e-11


def test_continuous_forced_response_interpolates_linearly_which_is_first_order_in_dt() -> None:
    # Documents the other semantics: on a pulse, linear interpolation of the input differs from
    # the zero-order hold by O(dt): ~1e-3 of the amplitude at 1 kHz, ten times less at 10 kHz.
    errors = []
    for rate in (1e3, 1e4):
        ours = pulse_response(LinearMotor(), 2.0, 0.4, start=0.1, rate_hz=rate)
        reference = control.forced_response(linear_plant(), ours.time, ours.input)
        errors.append(relative_error(ours.angle, reference.outputs))
    assert 3e-4 < errors[0] < 3e-3, errors
    assert 7 < errors[0] / errors[1] < 13, errors


# --- the PD servo loop against python-control -----------------------------------------------------------


def servo_setpoints() -> dict[str, np.ndarray]:
    # Small enough that the nominal servo never saturates (the comparison is of linear loops).
    return {
        "step": np.where(TIME >= 0.1, 0.05, 0.0),
        "sine": 0.3 * np.sin(2 * np.pi * 1.0 * TIME),
    }


@pytest.mark.parametrize("signal", ["step", "sine"])
def test_servo_loop_equals_the_discrete_feedback_loop(signal: str) -> None:
    # The servo as python-control sees it: V = (kp + kd D(z)) e with the exact filtered difference
    # D(z) = (1 − a)/dt · (1 − z⁻¹)/(1 − a z⁻¹), a = exp(−dt/τ), around the ZOH plant.
    servo = Servo()
    setpoint = servo_setpoints()[signal]
    ours = servo_response(LinearMotor(), servo, TIME, setpoint)
    assert np.abs(ours.voltage).max() < servo.voltage_limit
    a = math.exp(-DT / servo.derivative_filter_tau)
    pd = servo.kp + servo.kd * control.tf([(1 - a) / DT, -(1 - a) / DT], [1.0, -a], DT)
    loop = control.feedback(pd * control.sample_system(linear_plant(), DT, method="zoh"), 1)
    reference = control.forced_response(loop, TIME, setpoint)
    error = relative_error(ours.angle, reference.outputs)
    assert error < RELATIVE_TOLERANCE, error  # measured: 2.4e-9 (step), 2.8e-9 (sine)


@pytest.mark.parametrize("signal", ["step", "sine"])
def test_servo_loop_approaches_the_continuous_pd_loop(signal: str) -> None:
    # Continuous PD with derivative filter, kp + kd s/(τ s + 1), in unity feedback. The sampled servo
    # lags it by about half a sample: the difference is first order in dt.
    servo = Servo()
    pd = control.tf(*servo.transfer_function())
    loop = control.feedback(pd * linear_plant(), 1)
    errors = []
    for rate in (1e3, 1e4):
        t = np.arange(round(2.0 * rate) + 1) / rate
        setpoint = np.where(t >= 0.1, 0.05, 0.0) if signal == "step" else 0.3 * np.sin(2 * np.pi * t)
        ours = servo_response(LinearMotor(), servo, t, setpoint)
        reference = control.forced_response(loop, t, setpoint)
        errors.append(float(np.abs(ours.angle - reference.outputs).max() / np.abs(setpoint).max()))
    # Tolerance: 5e-3 of the setpoint amplitude at 1 kHz (measured 3.1e-3 step, 2.2e-3 sine), and ten
    # times tighter at 10 kHz (measured 3.0e-4, 2.2e-4).
    assert errors[0] < 5e-3, errors
    assert errors[1] < 5e-4, errors
    assert 7 < errors[0] / errors[1] < 13, errors


def test_servo_saturates_at_its_limit() -> None:
    # The first update is bumpless (V = kp e = 8.5 V); a later step kicks through the derivative.
    response = step_response(LinearMotor(), 1.0, servo=Servo(), start=0.1, duration=3.0)
    assert response.voltage[0] == 0.0 and response.voltage[100] == 10.0
    assert np.abs(response.voltage).max() <= 10.0
    assert abs(response.angle[-1] - 1.0) < 1e-3
    limited = step_response(LinearMotor(), 1.0, servo=Servo(voltage_limit=5.0), duration=0.5)
    assert limited.voltage.max() == 5.0


# --- the nonlinear model ----------------------------------------------------------------------------------


@pytest.mark.parametrize("amplitude", [0.02, 0.2, -0.5, 1.0])
def test_nonlinear_step_settles_within_the_stiction_dead_band(amplitude: float) -> None:
    motor, servo = NonlinearMotor(), Servo()
    response = step_response(motor, amplitude, servo=servo, duration=3.0)
    band = motor.stiction_dead_band(servo.kp)  # 7.4 mrad for point B and table 3.1's kp
    final_error = response.error[-500:]
    assert np.abs(final_error).max() <= band, (final_error[-1], band)
    # Stuck in stiction: the smoothed sign lets it creep at most at about sign_epsilon (documented).
    creep = np.abs(np.diff(response.angle[-500:])).max() / response.dt
    assert creep <= motor.sign_epsilon, creep
    assert abs(response.angle).max() > 0.5 * abs(amplitude)  # it did move


def test_nonlinear_rk4_at_1_khz_agrees_with_10_khz() -> None:
    motor = NonlinearMotor()
    # Open loop through two reversals of the velocity (stiction twice), and servoed.
    coarse = sine_response(motor, 3.0, 1.0, duration=2.0)
    fine = sine_response(motor, 3.0, 1.0, duration=2.0, substeps=10)
    open_error = float(np.abs(coarse.angle - fine.angle).max())
    assert open_error < 1e-4, open_error  # the core measures 2.5e-5 rad on this input
    coarse = sine_response(motor, 0.3, 1.0, servo=Servo(), duration=2.0)
    fine = sine_response(motor, 0.3, 1.0, servo=Servo(), duration=2.0, substeps=10)
    servo_error = float(np.abs(coarse.angle - fine.angle).max())
    assert servo_error < 1e-4, servo_error


# --- six actuators ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["linear", "nonlinear"])
def test_actuator_set_models_are_seeded_bounded_and_differ(kind: str) -> None:
    six = actuator_set_models(kind, spread=0.03, seed=42)
    assert len(six) == 6
    assert actuator_set_models(kind, spread=0.03, seed=42) == six
    assert actuator_set_models(kind, spread=0.03, seed=43) != six
    nominal = six[0].nominal()
    ratios = np.array([model.to_array() / nominal.to_array() for model in six])
    assert ((ratios >= 0.91) & (ratios <= 1.09)).all()
    assert len({model.to_array().tobytes() for model in six}) == 6
    assert actuator_set_models(kind, spread=0.0, seed=1) == (nominal,) * 6


def test_actuator_set_models_reproduce_the_core_and_spread_a_given_model() -> None:
    # Pinned in crates/parapose-core/src/actuator/motor.rs for seed 42: the same numbers here.
    first = actuator_set_models("linear", 0.03, seed=42)[0]
    assert isinstance(first, LinearMotor)
    assert pytest.approx(0.9628124884725113, rel=1e-14) == first.K
    assert pytest.approx(0.0060943713842430474, rel=1e-14) == first.J
    custom = NonlinearMotor(sign_epsilon=2e-3, K1=1.2)
    six = actuator_set_models(custom, 0.05, seed=3)
    assert all(isinstance(m, NonlinearMotor) and m.sign_epsilon == 2e-3 for m in six)
    assert min(m.K1 for m in six) >= 1.2 * 0.85 and max(m.K1 for m in six) <= 1.2 * 1.15


@pytest.mark.parametrize(
    ("kwargs", "code"),
    [
        ({"spread": 0.5}, "invalid_spread"),
        ({"spread": -0.01}, "invalid_spread"),
        ({"spread": math.nan}, "invalid_spread"),
        ({"seed": -1}, "invalid_seed"),
        ({"seed": 1.5}, "invalid_seed"),
        ({"kind": "quadratic"}, "wrong_type"),
    ],
)
def test_actuator_set_models_refuse_bad_arguments(kwargs: dict[str, object], code: str) -> None:
    with pytest.raises(InvalidInputError) as info:
        actuator_set_models(**kwargs)  # type: ignore[arg-type]
    assert info.value.code == code
