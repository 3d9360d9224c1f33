"""Values from files that size a buffer or a loop (parapose/ranges.py): every one is range-checked
when the file is read, naming the field; absurd values built in code are refused by the core with a
typed error, never an abort or a MemoryError."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

import parapose
from parapose import _core  # noqa: PLC2701 - the extension itself
from parapose.errors import ExperimentFileError, InvalidInputError, ScenarioError
from parapose.identify.experiment import load_experiment
from parapose.run import load_run_string
from parapose.sim.scenario import Scenario, TrackerFeedback
from parapose.tune.space import TuningError
from parapose.tune.tuning import tune

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SCENARIO: dict[str, Any] = {
    "robots": {"plant": "thesis"},
    "trajectory": {"thesis": "thesis-linear", "duration_s": 1.0},
    "actuators": {"kind": "linear", "spread_percent": 3.0},
    "feedback": {
        "kind": "tracker",
        "rate_hz": 29.0,
        "latency_ms": 35.0,
        "noise_sigma_mm": 0.03,
        "noise_sigma_mrad": 0.05,
    },
}

RUN: dict[str, Any] = {
    "experiment": {"name": "t"},
    "robot": {"model": "thesis"},
    "controller": {"use": "thesis-pi"},
    "trajectory": {"thesis": "thesis-experiment", "duration_s": 1.0},
    "tracker": {"kind": "udp", "bind": "127.0.0.1:0"},
}


def _with(document: dict[str, Any], table: str, key: str, value: object) -> str:
    changed = {name: dict(content) for name, content in document.items()}
    changed.setdefault(table, {})[key] = value
    return tomli_w.dumps(changed)


# (table, key, bad values, code): every sizing field of a scenario file.
SCENARIO_SIZES = [
    ("feedback", "rate_hz", [1e12, 0.5, 0.0, -29.0, 10_001.0], "out_of_range"),
    ("feedback", "latency_ms", [1e15, -1.0, 10_001.0], "out_of_range"),
    ("simulation", "step_ms", [0.0, 1e-6, 0.049, 1001.0, 1e300], "out_of_range"),
    ("trajectory", "duration_s", [1e9, 0.0, -1.0, 86_401.0], "out_of_range"),
    ("trajectory", "duration_s", [86_400.0, 20_000.0], "too_many_samples"),
]

RUN_SIZES = [
    ("loop", "rate_hz", [1e12, 0.5, 0.0, 20_001.0], "out_of_range"),
    ("tracker", "rate_hz", [1e12, 0.5, 10_001.0], "out_of_range"),
    ("tracker", "latency_ms", [1e15, -1.0, 10_001.0], "out_of_range"),
    ("trajectory", "duration_s", [1e9, 0.0, 86_401.0], "out_of_range"),
    ("safety", "hold_s", [1e9, -1.0, 10.5], "out_of_range"),
    ("safety", "ramp_s", [1e9, 10.5], "out_of_range"),
    ("safety", "tracker_degrade_after_s", [1e9, 0.0], "out_of_range"),
    ("safety", "tracker_stop_after_s", [1e9, 61.0], "out_of_range"),
    ("safety", "max_missed_replies", [0, 10**9], "out_of_range"),
    ("log", "decimation", [0, 10**12], "out_of_range"),
    ("move_to_start", "max_speed_mm_s", [1e-12, 0.0, 1e12], "out_of_range"),
    ("move_to_start", "max_angular_speed_deg_s", [1e-12, 1e9], "out_of_range"),
    ("move_to_start", "max_acceleration_mm_s2", [1e-12, 1e12], "out_of_range"),
    ("move_to_start", "max_angular_acceleration_deg_s2", [1e-12, 1e12], "out_of_range"),
    ("move_to_start", "max_jerk_mm_s3", [1e-12, 1e15], "out_of_range"),
    ("move_to_start", "max_angular_jerk_deg_s3", [1e-12, 1e15], "out_of_range"),
]


def _cases(table: list[tuple[str, str, list[Any], str]]) -> list[Any]:
    return [
        pytest.param(name, key, value, code, id=f"{name}.{key}={value!r}")
        for name, key, values, code in table
        for value in values
    ]


@pytest.mark.parametrize(("table", "key", "value", "code"), _cases(SCENARIO_SIZES))
def test_a_scenario_sizing_field_out_of_range_is_refused_naming_it(
    table: str, key: str, value: float, code: str
) -> None:
    text = _with(SCENARIO, table, key, value)
    if code == "too_many_samples":
        text = _with(tomllib.loads(text), "simulation", "step_ms", 0.05)
    with pytest.raises(ScenarioError) as caught:
        Scenario.from_toml_string(text, "s.toml")
    assert (caught.value.code, caught.value.field) == (code, f"{table}.{key}"), str(caught.value)
    assert str(caught.value).startswith(f"s.toml: {table}.{key}: ")


@pytest.mark.parametrize(("table", "key", "value", "code"), _cases(RUN_SIZES))
def test_a_run_sizing_field_out_of_range_is_refused_naming_it(
    table: str, key: str, value: float, code: str
) -> None:
    with pytest.raises(ScenarioError) as caught:
        load_run_string(_with(RUN, table, key, value))
    assert (caught.value.code, caught.value.field) == (code, f"{table}.{key}"), str(caught.value)
    assert f"{table}.{key}: " in str(caught.value)


def test_the_range_is_said_in_the_files_unit() -> None:
    with pytest.raises(ScenarioError, match=r"give a value in \[0, 10000\] ms"):
        Scenario.from_toml_string(_with(SCENARIO, "feedback", "latency_ms", 1e15))
    with pytest.raises(ScenarioError, match=r"give a value in \[0.05, 1000\] ms"):
        Scenario.from_toml_string(_with(SCENARIO, "simulation", "step_ms", 0.0))


def test_too_many_samples_says_what_to_lower() -> None:
    fast = {**RUN, "loop": {"rate_hz": 2000.0, "exchange_timeout_ms": 0.3, "wake_spin_us": 100.0}}
    with pytest.raises(ScenarioError) as caught:
        load_run_string(_with(fast, "trajectory", "duration_s", 86_400.0))
    assert (caught.value.code, caught.value.field) == ("too_many_samples", "trajectory.duration_s")
    assert "1.728e+08 samples" in str(caught.value)
    assert "shorten the duration to at most 50000 s or lower the rate" in str(caught.value)


def test_a_csv_trajectory_spanning_too_long_is_refused_before_resampling(tmp_path: Path) -> None:
    (tmp_path / "long.csv").write_text(
        "t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,0,118.5,0,0,0\n1e9,0,0,118.5,0,0,0\n",
        encoding="utf-8",
    )
    document = {**SCENARIO, "trajectory": {"csv": "long.csv"}}
    with pytest.raises(ScenarioError) as caught:
        Scenario.from_toml_string(tomli_w.dumps(document), base_dir=tmp_path)
    assert (caught.value.code, caught.value.field) == ("too_many_samples", "trajectory.csv")


SIZING_FIELDS = [(table, key) for table, key, _, _ in SCENARIO_SIZES[:4]]
OUT_OF_RANGE = st.one_of(
    st.floats(min_value=1e5, max_value=1e308),
    st.floats(max_value=-1e-300, min_value=-1e308),
)


@settings(max_examples=150, deadline=None)
@given(field=st.sampled_from(SIZING_FIELDS), value=OUT_OF_RANGE)
def test_random_out_of_range_scenario_sizes_only_give_the_typed_error(
    field: tuple[str, str], value: float
) -> None:
    table, key = field
    with pytest.raises(ScenarioError) as caught:
        Scenario.from_toml_string(_with(SCENARIO, table, key, value))
    assert caught.value.code in ("out_of_range", "too_many_samples")
    assert caught.value.field == f"{table}.{key}"


RUN_FIELDS = [(table, key) for table, key, values, _ in RUN_SIZES if isinstance(values[0], float)]


@settings(max_examples=150, deadline=None)
@given(field=st.sampled_from(RUN_FIELDS), value=st.floats(min_value=1e16, max_value=1e308))
def test_random_huge_run_sizes_only_give_the_typed_error(field: tuple[str, str], value: float) -> None:
    table, key = field
    with pytest.raises(ScenarioError) as caught:
        load_run_string(_with(RUN, table, key, value))
    assert caught.value.code == "out_of_range" and caught.value.field == f"{table}.{key}"


# --- the same values built in code reach the core, which refuses them -------------------------------


@pytest.mark.parametrize(
    ("feedback", "name"),
    [
        ({"rate_hz": 1e12}, "tracker.rate_hz"),
        ({"rate_hz": 0.5}, "tracker.rate_hz"),
        ({"latency_s": 1e12}, "tracker.latency_s"),
        ({"latency_s": 11.0}, "tracker.latency_s"),
    ],
)
def test_the_core_refuses_absurd_tracker_sizes(feedback: dict[str, float], name: str) -> None:
    model = _core.RobotModel.builtin_thesis()
    with pytest.raises(_core.SimulationError) as caught:
        _core.simulate(model, np.repeat(model.home[None, :], 2, axis=0), feedback=feedback, record=False)
    assert caught.value.args[0] == "invalid_parameter" and name in caught.value.args[-1]


@pytest.mark.parametrize("dt", [1e-12, 0.0, 2.0, float("nan")])
def test_the_core_refuses_an_absurd_step(dt: float) -> None:
    model = _core.RobotModel.builtin_thesis()
    with pytest.raises(_core.SimulationError) as caught:
        _core.simulate(model, np.repeat(model.home[None, :], 2, axis=0), dt, record=False)
    assert caught.value.args[0] == "invalid_parameter" and "dt_s" in caught.value.args[-1]


def test_a_scenario_built_in_code_with_absurd_sizes_is_refused_by_simulate() -> None:
    scenario = Scenario.preset("thesis-linear")
    tracker = TrackerFeedback(1e12, 0.035, 3e-5, 5e-5, 0.0)
    with pytest.raises(parapose.ScenarioError) as caught:
        parapose.simulate(dataclasses.replace(scenario, feedback=tracker), duration=0.01)
    assert caught.value.code == "invalid_parameter" and "tracker.rate_hz" in str(caught.value)
    with pytest.raises(InvalidInputError) as duration:
        parapose.simulate(scenario, duration=1e9)
    assert duration.value.code == "invalid_duration"
    with pytest.raises(InvalidInputError) as samples:
        dataclasses.replace(scenario, step_s=1e-5).trajectory(20_000.0)
    assert samples.value.code == "too_many_samples"


# --- through the command line: one line, exit code 1, no traceback, no abort ------------------------


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "parapose", *args], capture_output=True, text=True, timeout=120, check=False
    )


@pytest.mark.parametrize(
    ("text", "command", "table", "key", "value"),
    [
        (SCENARIO, "simulate", "feedback", "rate_hz", 1e12),
        (SCENARIO, "simulate", "feedback", "latency_ms", 1e15),
        (SCENARIO, "simulate", "trajectory", "duration_s", 1e9),
        (RUN, "run --check", "tracker", "rate_hz", 1e12),
        (RUN, "run --check", "tracker", "latency_ms", 1e15),
        (RUN, "run --check", "trajectory", "duration_s", 1e9),
    ],
)
def test_parapose_simulate_and_run_check_refuse_absurd_sizes_in_one_line(
    tmp_path: Path, text: str, command: str, table: str, key: str, value: float
) -> None:
    path = tmp_path / "absurd.toml"
    path.write_text(_with(text, table, key, value), encoding="utf-8")
    name, *options = command.split()
    done = _cli(name, str(path), *options)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("parapose: error: ") and f"{table}.{key}" in lines[0]
    assert "Traceback" not in done.stderr and "internal error" not in done.stderr


# --- experiment files and the tuner ---------------------------------------------------------------


@pytest.mark.parametrize(("dt_s", "code"), [(1e-9, "out_of_range"), (2.0, "out_of_range")])
def test_an_experiment_file_at_an_absurd_rate_is_refused_naming_the_time_column(
    tmp_path: Path, dt_s: float, code: str
) -> None:
    rows = "\n".join(f"{k * dt_s!r},{1.0 if k > 5 else 0.0},0.0" for k in range(30))
    path = tmp_path / "e.csv"
    path.write_text("t_s,setpoint_deg,angle_deg_1\n" + rows + "\n", encoding="utf-8")
    with pytest.raises(ExperimentFileError) as caught:
        load_experiment(path)
    assert caught.value.code == code and "t_s:" in str(caught.value) and caught.value.line == 3


@pytest.mark.parametrize(("setting", "value"), [("population", 10**9), ("generations", 10**9)])
def test_the_tuner_refuses_absurd_population_sizes(setting: str, value: int) -> None:
    with pytest.raises(TuningError) as caught:
        tune("thesis-linear", **{setting: value})  # type: ignore[arg-type]
    assert caught.value.code == "invalid_setting" and setting in str(caught.value)
