"""Absurd sizes passed through the Python API (not read from a file): each is refused with a typed
error that names the argument and states its range, before anything is allocated or computed —
never a MemoryError, an OOM kill, a hang or an abort (parapose/ranges.py, issue 12 item 4).

Every call below would, without its check, allocate gigabytes to terabytes or run for hours; each
must be refused within a second."""

from __future__ import annotations

import dataclasses
import itertools
import re
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import parapose
from parapose import _core  # noqa: PLC2701 - the extension itself
from parapose.actuators import LinearMotor, Servo, servo_response, step_response, voltage_response
from parapose.calibrate.plan import plan_poses
from parapose.errors import ParaposeError
from parapose.identify import identify_linear, identify_nonlinear
from parapose.sim.scenario import load_scenario
from parapose.sim.simulation import simulate, simulate_batch
from parapose.sim.trajectory import Trajectory, jerk_limited_move, thesis_trajectory

HOME = parapose.Robot.preset("thesis").home
MOVE_GOAL = HOME + np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
LONG = Trajectory("long", np.array([0.0, 2000.0]), np.tile(HOME, (2, 1)))
"""Two samples 2000 s apart: at 100 kHz a grid of 2e8 samples (11 GB)."""
TIME = np.arange(200_001) * 1e-3
"""200 s at 1 kHz: with 10 000 substeps, 2e9 RK4 steps (hours)."""
WIDE = np.linspace(HOME[2] - 0.02, HOME[2] + 0.02, 1001)
"""1001 workspace heights: up to 4e9 poses assessed."""
VARIANTS = itertools.repeat({"seed": 1})
"""An endless iterable of variants: reading it whole never returns."""

CASES: list[tuple[str, Callable[[], Any], str, str]] = [
    (
        "thesis_trajectory duration",
        lambda: thesis_trajectory("thesis-fk", duration=1e9),
        "duration",
        "out_of_range",
    ),
    (
        "thesis_trajectory samples",
        lambda: thesis_trajectory("thesis-fk", duration=86_400.0, rate_hz=20_000.0),
        "duration",
        "too_many_samples",
    ),
    (
        "thesis_trajectory rate",
        lambda: thesis_trajectory("thesis-fk", rate_hz=1e12),
        "rate_hz",
        "out_of_range",
    ),
    ("resample rate", lambda: LONG.resample(1e12), "rate_hz", "out_of_range"),
    ("resample samples", lambda: LONG.resample(100_000.0), "rate_hz", "too_many_samples"),
    (
        "jerk_limited_move tiny speed",
        lambda: jerk_limited_move(HOME, MOVE_GOAL, 1e-9, 1.0, 10.0),
        "max_velocity",
        "out_of_range",
    ),
    (
        "jerk_limited_move tiny jerk",
        lambda: jerk_limited_move(HOME, MOVE_GOAL, 0.1, 1.0, 1e-15),
        "max_jerk",
        "out_of_range",
    ),
    (
        "jerk_limited_move samples",
        lambda: jerk_limited_move(HOME, MOVE_GOAL, 1e-5, 1.0, 10.0, rate_hz=100_000.0),
        "max_velocity",
        "too_many_samples",
    ),
    (
        "jerk_limited_move rate",
        lambda: jerk_limited_move(HOME, MOVE_GOAL, 0.1, 1.0, 10.0, rate_hz=1e12),
        "rate_hz",
        "out_of_range",
    ),
    (
        "step_response duration",
        lambda: step_response("linear", 1.0, duration=1e9),
        "duration",
        "too_many_samples",
    ),
    (
        "step_response substeps",
        lambda: step_response("linear", 1.0, substeps=10**12),
        "substeps",
        "out_of_range",
    ),
    (
        "voltage_response substeps",
        lambda: voltage_response("linear", TIME[:3], 1.0, substeps=2**31),
        "substeps",
        "out_of_range",
    ),
    (
        "voltage_response steps",
        lambda: voltage_response("linear", TIME, 1.0, substeps=10_000),
        "substeps",
        "too_many_samples",
    ),
    (
        "servo_response steps",
        lambda: servo_response("linear", Servo(), TIME, 0.0, substeps=10_000),
        "substeps",
        "too_many_samples",
    ),
    (
        "simulate_batch variants",
        lambda: simulate_batch("thesis-linear", VARIANTS, duration=0.01),
        "controllers_or_variants",
        "out_of_range",
    ),
    (
        "workspace heights",
        lambda: parapose.Robot.preset("thesis").workspace(z_values=WIDE),
        "z_values",
        "out_of_range",
    ),
    (
        "workspace grid",
        lambda: parapose.Robot.preset("thesis").workspace(x_range=(-1.0, 1.0), resolution=1e-9),
        "x_range",
        "out_of_range",
    ),
    (
        "identify_linear population",
        lambda: identify_linear({}, population=10**9),
        "population",
        "out_of_range",
    ),
    (
        "identify_nonlinear generations",
        lambda: identify_nonlinear({}, generations=10**9),
        "generations",
        "out_of_range",
    ),
    ("plan_poses n", lambda: plan_poses(parapose.Robot.preset("thesis"), 10**9), "n", "out_of_range"),
    (
        "plan_poses candidates",
        lambda: plan_poses(parapose.Robot.preset("thesis"), 40, candidates=10**9),
        "candidates",
        "out_of_range",
    ),
]


@pytest.mark.parametrize(
    ("call", "argument", "code"), [case[1:] for case in CASES], ids=[case[0] for case in CASES]
)
def test_an_absurd_size_is_refused_before_anything_is_allocated(
    call: Callable[[], Any], argument: str, code: str
) -> None:
    started = time.perf_counter()
    with pytest.raises(ParaposeError) as caught:
        call()
    assert time.perf_counter() - started < 5.0, "refused only after the work it should have prevented"
    assert caught.value.code == code, caught.value
    message = str(caught.value)
    assert argument in message, message
    assert re.search(r"\[\d|at most|<= \d| to \d", message), f"the range is not stated: {message}"


@pytest.mark.parametrize(
    ("substeps", "samples", "code"),
    [(2**32 - 1, 4, "out_of_range"), (10_000, 200_000, "too_many_samples")],
)
def test_the_core_refuses_absurd_response_substeps(substeps: int, samples: int, code: str) -> None:
    motor = LinearMotor()
    params = [float(value) for value in motor.to_array()]
    started = time.perf_counter()
    with pytest.raises(_core.ActuatorError) as caught:
        _core.motor_voltage_response(
            "linear", params, 1e-3, (0.0, 0.0, 0.0), 1e-3, substeps, np.zeros(samples)
        )
    assert time.perf_counter() - started < 1.0
    assert caught.value.args[0] == code and caught.value.args[1] == "substeps", caught.value.args


def test_the_core_refuses_an_endless_batch_of_variants() -> None:
    model = _core.RobotModel.builtin_thesis()
    with pytest.raises(_core.SimulationError) as caught:
        _core.simulate_batch(model, np.repeat(model.home[None, :], 2, axis=0), itertools.repeat({"seed": 1}))
    assert caught.value.args[0] == "out_of_range" and "variants" in caught.value.args[-1]


@pytest.mark.parametrize(
    ("change", "code"),
    [({"duration_s": 1e9}, "invalid_duration"), ({"step_s": 1e-9}, "too_many_samples")],
)
def test_a_scenario_built_in_code_is_refused_before_it_runs(change: dict[str, float], code: str) -> None:
    scenario = dataclasses.replace(load_scenario("thesis-linear"), **change)
    for run in (lambda: simulate(scenario), lambda: simulate_batch(scenario, ["thesis-pi"])):
        with pytest.raises(ParaposeError) as caught:
            run()
        assert caught.value.code == code, caught.value


def test_sizes_at_the_bounds_still_work() -> None:
    """The ranges refuse only the absurd: ordinary sizes near them still run."""
    assert len(thesis_trajectory("thesis-fk", duration=1.0, rate_hz=100_000.0)) == 100_001
    assert step_response("linear", 1.0, duration=0.01, substeps=10_000).time.shape == (11,)
    plan = jerk_limited_move(HOME, MOVE_GOAL, 1e-3, 1.0, 10.0, rate_hz=100.0)
    assert plan.duration == pytest.approx(10.0, abs=0.1)
