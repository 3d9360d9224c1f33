"""Closed-loop runs: results and their units, metrics against NumPy, seeds, the batch, divergence,
refusals, files, and the ``parapose simulate`` command."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure

import parapose
from parapose import Scenario, ScenarioError, SimulationResult, simulate, simulate_batch
from parapose.cli.main import main
from parapose.sim.controller_file import ControllerConfig
from parapose.sim.metrics import AXES, METRICS, UNITS
from parapose.sim.simulation import compare

SHORT_S = 2.0
SAMPLES = 2001
UNSTABLE = {"kind": "pid", "kp": 1e4, "ki": 0.0, "kd": 0.0}
TO_REPORT = np.array([1e3, 1e3, 1e3, 1.0, 1.0, 1.0])


@pytest.fixture(scope="module")
def tuned() -> SimulationResult:
    """thesis-nonlinear with the GA-tuned PID, 2 s, recorded."""
    return simulate("thesis-nonlinear", "thesis-ga-pid", duration=SHORT_S)


@pytest.fixture(scope="module")
def noisy() -> SimulationResult:
    """thesis-linear-noise without feedback (it completes), 2 s, recorded."""
    return simulate("thesis-linear-noise", "open-loop", duration=SHORT_S, seed=7)


def assert_metrics_equal(a: dict[str, dict[str, float]], b: dict[str, dict[str, float]]) -> None:
    for axis in AXES:
        for metric in METRICS:
            x, y = a[axis][metric], b[axis][metric]
            assert x == y or (math.isnan(x) and math.isnan(y)), (axis, metric, x, y)


# --- every preset runs ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", parapose.list_scenarios())
def test_every_preset_runs(name: str) -> None:
    result = simulate(name, "open-loop", duration=SHORT_S)
    assert result.status == "completed" and result.stop_sample is None and result.message == "completed"
    assert result.samples_run == SAMPLES and result.duration_s == SHORT_S
    assert result.scenario.name == name and result.controller == "open-loop"
    for key in ("pose_setpoint", "pose_true", "pose_measured", "joint_setpoints", "joint_angles", "voltages"):
        values = getattr(result, key)
        assert values.shape == (SAMPLES, 6) and np.isfinite(values).all(), key
    assert (result.tracker is not None) == (name in ("thesis-experiment", "linuxcnc-hexapod-circle"))
    np.testing.assert_allclose(result.time, np.arange(SAMPLES) * 1e-3, atol=1e-12)


def test_signals_are_si(tuned: SimulationResult) -> None:
    scenario = tuned.scenario
    np.testing.assert_array_equal(tuned.pose_setpoint, scenario.trajectory(SHORT_S).poses)
    assert np.abs(tuned.pose_setpoint[:, 0]).max() == pytest.approx(17e-3, rel=1e-3)  # x = 17 mm sin 2t, in m
    assert np.abs(tuned.pose_true[:, 0] - tuned.pose_setpoint[:, 0]).max() < 3e-3
    assert np.abs(tuned.voltages).max() <= 10.0 + 1e-12  # the servos saturate at ±10 V
    assert np.abs(tuned.joint_angles).max() < math.radians(64)  # rad, not deg
    np.testing.assert_array_equal(tuned.pose_measured, tuned.pose_true)  # ideal feedback
    joint_ff = scenario.model.ik(tuned.pose_setpoint)
    np.testing.assert_array_equal(tuned.joint_setpoints[0], joint_ff[0])  # bumpless start on IK, rad
    assert np.abs(tuned.joint_angles[500:] - joint_ff[500:]).max() < 0.06  # rad (3.4°) after 0.5 s


# --- metrics -----------------------------------------------------------------------------------------


def numpy_metrics(result: SimulationResult, response: np.ndarray) -> dict[str, np.ndarray]:
    """ITAE (trapezoid), nITAE = ITAE / T², RMS, max |e| and the steady-state max, in mm and rad."""
    t = result.time
    error = result.pose_setpoint - response
    error[:, 3:] = (error[:, 3:] + np.pi) % (2 * np.pi) - np.pi
    magnitude = np.abs(error)
    duration = t[-1] - t[0]
    itae = np.trapezoid(t[:, None] * magnitude, t, axis=0)
    first = math.ceil((1 - result.scenario.steady_state_fraction) * (len(t) - 1) - 1e-9)
    si = {
        "itae": itae,
        "nitae": itae / duration**2,
        "rms": np.sqrt(np.trapezoid(error**2, t, axis=0) / duration),
        "max_abs": magnitude.max(axis=0),
        "steady_state": magnitude[first:].max(axis=0),
    }
    return {key: value * TO_REPORT for key, value in si.items()}


def numpy_lag(reference: np.ndarray, response: np.ndarray, dt: float, max_lag: float) -> float:
    """The shift (s) of the largest Pearson correlation of ``reference[i]`` and ``response[i + m]``."""
    shifts = range(-round(max_lag / dt), round(max_lag / dt) + 1)
    n = len(reference)

    def correlation(m: int) -> float:
        a, b = (reference[: n - m], response[m:]) if m >= 0 else (reference[-m:], response[: n + m])
        return float(np.corrcoef(a, b)[0, 1])

    return max(shifts, key=correlation) * dt


@pytest.mark.parametrize(("fixture", "measured"), [("tuned", False), ("noisy", False), ("noisy", True)])
def test_metrics_match_numpy_on_the_recorded_signals(
    request: pytest.FixtureRequest, fixture: str, measured: bool
) -> None:
    result: SimulationResult = request.getfixturevalue(fixture)
    response = result.pose_measured if measured else result.pose_true
    reported = result.metrics_measured if measured else result.metrics
    expected = numpy_metrics(result, response)
    for metric, values in expected.items():
        got = [reported[axis][metric] for axis in AXES]
        np.testing.assert_allclose(got, values, rtol=1e-9, atol=1e-15, err_msg=metric)
    lag = numpy_lag(result.pose_setpoint[:, 0], response[:, 0], 1e-3, 0.2)
    assert abs(reported["x"]["lag_s"] - lag) <= 1e-3


def test_measured_metrics_see_the_noise(noisy: SimulationResult) -> None:
    sigma_mm = math.sqrt(0.5)
    assert noisy.metrics_measured["x"]["rms"] > noisy.metrics["x"]["rms"]
    noise = (noisy.pose_measured - noisy.pose_true)[:, :3] * 1e3
    assert noise.std() == pytest.approx(sigma_mm, rel=0.05)


def test_json_schema(tuned: SimulationResult) -> None:
    data = json.loads(tuned.to_json())
    assert {"scenario", "controller", "duration_s", "metrics", "metrics_measured", "units"} <= set(data)
    assert (data["scenario"], data["controller"], data["duration_s"]) == (
        "thesis-nonlinear",
        "thesis-ga-pid",
        SHORT_S,
    )
    assert data["status"] == "completed" and data["stop_sample"] is None
    for key in ("metrics", "metrics_measured"):
        assert list(data[key]) == ["x", "y", "z", "alpha", "beta", "gamma"]
        for axis, values in data[key].items():
            assert list(values) == ["itae", "nitae", "rms", "max_abs", "steady_state", "lag_s"]
            for metric, value in values.items():
                if value is None:  # only the lag of z (a ramp has no measurable lag)
                    assert (axis, metric) == ("z", "lag_s")
                else:
                    assert value == pytest.approx(getattr(tuned, key)[axis][metric])
    assert data["units"] == UNITS and UNITS["x"] == "mm" and UNITS["alpha"] == "rad"
    assert data == tuned.to_dict()


# --- seeds, batch -------------------------------------------------------------------------------------


def test_the_same_seed_gives_the_same_run_and_another_seed_another() -> None:
    first = simulate("thesis-linear-noise", "open-loop", duration=1.0, seed=3)
    again = simulate("thesis-linear-noise", "open-loop", duration=1.0, seed=3)
    other = simulate("thesis-linear-noise", "open-loop", duration=1.0, seed=4)
    np.testing.assert_array_equal(first.pose_measured, again.pose_measured)
    assert_metrics_equal(first.metrics_measured, again.metrics_measured)
    assert not np.array_equal(first.pose_measured, other.pose_measured)
    assert first.metrics_measured["x"]["rms"] != other.metrics_measured["x"]["rms"]
    np.testing.assert_array_equal(first.pose_true, other.pose_true)  # open loop: noise is not fed back
    assert (first.seed, other.seed) == (3, 4)


def test_the_actuator_seed_is_the_scenarios() -> None:
    text = (Path(parapose.__file__).parent / "scenarios").joinpath("thesis-linear.toml").read_text()
    other_plant = Scenario.from_toml_string(text.replace("seed = 0\n\n[feedback]", "seed = 5\n\n[feedback]"))
    assert other_plant.actuator_seed == 5
    a = simulate("thesis-linear", "open-loop", duration=1.0)
    b = simulate(other_plant, "open-loop", duration=1.0)
    assert not np.array_equal(a.joint_angles, b.joint_angles)
    c = simulate(
        "thesis-linear", "open-loop", duration=1.0, seed=9
    )  # no noise: the noise seed changes nothing
    np.testing.assert_array_equal(a.pose_true, c.pose_true)


def test_batch_equals_single_runs() -> None:
    scenario = Scenario.preset("thesis-linear-noise")
    items: list[Any] = [
        "open-loop",
        {"kind": "pid", "kp": 2.0, "ki": 1.0},
        {"controller": "thesis-pi", "seed": 11},
        {"actuators": {"seed": 5}},
    ]
    batch = simulate_batch(scenario, items, controller="thesis-pi", duration=1.0, seed=2)
    singles = [
        simulate(scenario, "open-loop", 1.0, 2, record=False),
        simulate(scenario, {"kind": "pid", "kp": 2.0, "ki": 1.0}, 1.0, 2, record=False),
        simulate(scenario, "thesis-pi", 1.0, 11, record=False),
    ]
    assert [r.controller for r in batch] == ["open-loop", "pid(kp=2, ki=1)", "thesis-pi", "thesis-pi"]
    assert [r.seed for r in batch] == [2, 2, 11, 2]
    for from_batch, single in zip(batch, singles, strict=False):
        assert (from_batch.status, from_batch.samples_run) == (single.status, single.samples_run)
        assert_metrics_equal(from_batch.metrics, single.metrics)
        assert_metrics_equal(from_batch.metrics_measured, single.metrics_measured)
        assert from_batch.time is None and math.isnan(from_batch.metrics["x"]["lag_s"])
    text = (Path(parapose.__file__).parent / "scenarios" / "thesis-linear-noise.toml").read_text()
    plant_5 = Scenario.from_toml_string(text.replace("seed = 0\n\n[feedback]", "seed = 5\n\n[feedback]"))
    assert_metrics_equal(batch[3].metrics, simulate(plant_5, "thesis-pi", 1.0, 2, record=False).metrics)


def test_a_refused_variant_does_not_stop_the_others() -> None:
    items = ["open-loop", {"actuators": {"spread": 0.5}}, {"kind": "pid", "kp": -1.0}]
    batch = simulate_batch("thesis-linear", items, duration=0.5)
    assert [r.status for r in batch] == ["completed", "refused", "refused"]
    assert "spread" in batch[1].message and "kp" in batch[2].message
    assert math.isnan(batch[1].metrics["x"]["itae"]) and batch[1].samples_run == 0
    with pytest.raises(ScenarioError, match="unknown key 'gains'"):
        simulate_batch("thesis-linear", [{"gains": 1.0}])
    with pytest.raises(ScenarioError, match="kq"):
        simulate_batch("thesis-linear", [{"kind": "pid", "kq": 1.0}])  # malformed: refused before running


# --- divergence and refusals --------------------------------------------------------------------------


def test_an_unstable_controller_stops_at_a_finite_sample_with_finite_arrays() -> None:
    result = simulate("thesis-linear", UNSTABLE, duration=SHORT_S)
    assert result.status == "diverged" and not result.completed
    assert result.stop_sample is not None and 0 < result.stop_sample < SAMPLES
    assert f"sample {result.stop_sample}" in result.message and result.detail
    assert result.samples_run == result.stop_sample == len(result.time)
    for key in ("time", "pose_setpoint", "pose_true", "pose_measured", "joint_setpoints", "voltages"):
        values = getattr(result, key)
        assert len(values) == result.samples_run and np.isfinite(values).all(), key
    assert json.loads(result.to_json())["status"] == "diverged"
    assert result.stop_time_s == pytest.approx(result.stop_sample * 1e-3)


def test_a_divergence_later_in_the_run_keeps_the_samples_before_it() -> None:
    result = simulate("thesis-nonlinear", "thesis-pid")  # table 4.1's gains on friction motors
    assert result.status == "diverged" and result.stop_time_s is not None and result.stop_time_s > 5.0
    assert np.isfinite(result.pose_true).all() and len(result.pose_true) == result.stop_sample
    assert math.isfinite(result.metrics["x"]["itae"])


def test_an_infeasible_csv_trajectory_is_refused_before_simulating(tmp_path: Path) -> None:
    times = np.arange(201) * 0.01
    poses = np.tile([0.0, 0.0, 0.1185, 0.0, 0.0, 0.0], (201, 1))
    poses[150:, 0] = 0.07  # x = 70 mm: legs 2 and 5 cannot reach it
    parapose.Trajectory("unreachable", times, poses).to_csv(tmp_path / "poses.csv")
    scenario = (
        "[robots]\nplant = 'thesis'\n[trajectory]\ncsv = 'poses.csv'\n"
        "[actuators]\nkind = 'linear'\nspread_percent = 3.0\n"
    )
    (tmp_path / "far.toml").write_text(scenario)
    with pytest.raises(parapose.UnreachablePoseError) as caught:
        simulate(tmp_path / "far.toml", "open-loop")
    message = str(caught.value)
    assert (
        "first at sample 1496 (t = 1.4960 s), leg(s) 2, 5:" in message and "nothing was simulated" in message
    )
    assert "on the model robot 'thesis'" in message and "\n" not in message
    assert caught.value.samples[0] == 1496 and caught.value.legs[0] == (2, 5)


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ScenarioError, match="did you mean 'thesis-ga-pid'"):
        simulate("thesis-linear", "thesis-ga-pd")
    with pytest.raises(parapose.InvalidInputError, match="seed"):
        simulate("thesis-linear", "open-loop", duration=0.1, seed=-1)
    with pytest.raises(parapose.InvalidInputError, match="duration"):
        simulate("thesis-linear", "open-loop", duration=math.inf)
    result = simulate("thesis-linear", "open-loop", duration=0.1, record=False)
    with pytest.raises(parapose.InvalidInputError, match="record=True") as caught:
        result.plot()
    assert caught.value.code == "no_signals"


# --- figures and files ---------------------------------------------------------------------------------


def test_plot_and_save(noisy: SimulationResult, tmp_path: Path) -> None:
    figures = noisy.plot()
    assert set(figures) == {"tracking", "error"}
    assert all(isinstance(f, Figure) and len(f.axes) == 6 for f in figures.values())
    files = noisy.save(tmp_path)
    assert sorted(path.name for path in files) == sorted(
        ["metrics.json", "tracking.png", "error.png", "signals.npz", "signals.csv", "report.html"]
    )
    assert json.loads((tmp_path / "metrics.json").read_text()) == noisy.to_dict()
    assert (tmp_path / "tracking.png").read_bytes().startswith(b"\x89PNG")
    with np.load(tmp_path / "signals.npz") as npz:
        np.testing.assert_array_equal(npz["pose_measured"], noisy.pose_measured)
        assert npz["voltages"].shape == (SAMPLES, 6)
    table = np.loadtxt(tmp_path / "signals.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "signals.csv").read_text().splitlines()[0].split(",")
    assert table.shape == (SAMPLES, len(header)) and header[:2] == ["t_s", "setpoint_x_mm"]
    np.testing.assert_allclose(table[:, header.index("true_y_mm")], noisy.pose_true[:, 1] * 1e3, rtol=1e-9)
    np.testing.assert_allclose(
        table[:, header.index("theta3_deg")], np.degrees(noisy.joint_angles[:, 2]), rtol=1e-9
    )


def test_compare_reports_progress_in_order() -> None:
    seen: list[tuple[int, int, str]] = []
    results = compare(
        "thesis-linear",
        ["open-loop", "thesis-pid"],
        duration=SHORT_S,
        progress=lambda i, n, r, s: seen.append((i, n, r.controller)),
    )
    assert seen == [(1, 2, "open-loop"), (2, 2, "thesis-pid")]
    assert results[1].metrics["x"]["steady_state"] < results[0].metrics["x"]["steady_state"] / 10


# --- the command ---------------------------------------------------------------------------------------


def run(capsys: pytest.CaptureFixture[str], *argv: Any) -> tuple[int, str, str]:
    code = main([str(arg) for arg in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(err: str, *fragments: str) -> None:
    assert err.startswith("parapose: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


def test_cli_list(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "simulate", "--list")
    assert code == 0
    for name in [*parapose.list_scenarios(), *parapose.list_controllers()]:
        assert sum(line.startswith(name + " ") for line in out.splitlines()) == 1, name
    code, out, _ = run(capsys, "simulate", "--list", "--json")
    data = json.loads(out)
    assert data == {"scenarios": parapose.list_scenarios(), "controllers": parapose.list_controllers()}


def test_cli_single_run_json_and_files(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    args = ("simulate", "thesis-linear", "--controller", "thesis-pid", "--duration", "2", "--seed", "2")
    code, out, err = run(capsys, *args, "--json")
    data = json.loads(out)
    assert code == 0 and err == ""
    assert (data["scenario"], data["controller"], data["duration_s"], data["seed"]) == (
        "thesis-linear",
        "thesis-pid",
        2.0,
        2,
    )
    assert data["metrics"]["x"]["steady_state"] < 0.05  # mm
    code, out, _ = run(capsys, *args, "--out", tmp_path)
    assert code == 0 and "x (mm)" in out and "alpha (deg)" in out and str(tmp_path / "signals.csv") in out
    assert {p.name for p in tmp_path.iterdir()} == {
        "metrics.json",
        "tracking.png",
        "error.png",
        "signals.npz",
        "signals.csv",
        "report.html",
    }


def test_cli_compare(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = run(
        capsys, "simulate", "thesis-linear", "--compare", "open-loop,thesis-pid", "--duration", "2"
    )
    assert code == 0
    assert err.count("\n") == 2 and "[1/2] thesis-linear / open-loop: completed" in err  # progress
    lines = out.splitlines()
    assert any(line.startswith("thesis-pid ") for line in lines)
    assert any(
        line.startswith("thesis tables 4.2/5.9, with controller") and "0.032" in line for line in lines
    )
    assert (
        "steady-state error" in out and "normalised ITAE" in out and "x (mm)" in out and "gamma (deg)" in out
    )
    written = json.loads((tmp_path / "out" / "compare" / "thesis-linear" / "compare.json").read_text())
    assert [run["controller"] for run in written["runs"]] == ["open-loop", "thesis-pid"]
    assert written["reference"][1]["steady_state"]["x"] == pytest.approx(0.032)
    code, out, _ = run(
        capsys, "simulate", "thesis-linear", "--compare", "open-loop", "--duration", "1", "--json"
    )
    data = json.loads(out)
    assert code == 0 and data["scenario"] == "thesis-linear" and len(data["runs"]) == 1
    assert set(data["runs"][0]) >= {
        "scenario",
        "controller",
        "duration_s",
        "metrics",
        "metrics_measured",
        "units",
    }


def test_cli_a_diverged_run_is_printed_and_exits_1(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    (tmp_path / "unstable.toml").write_text('[controller]\nkind = "pid"\nkp = 1e4\n')
    code, out, err = run(
        capsys, "simulate", "thesis-linear", "--controller", tmp_path / "unstable.toml", "--json"
    )
    assert (
        code == 1 and json.loads(out)["status"] == "diverged" and json.loads(out)["controller"] == "unstable"
    )
    one_line_error(err, "did not complete", "diverged at sample")


@pytest.mark.parametrize(
    ("argv", "code", "fragments"),
    [
        (["simulate", "thesis-linaer"], 1, ["unknown scenario preset", "did you mean 'thesis-linear'"]),
        (["simulate", "thesis-linear", "--controller", "pid"], 1, ["unknown controller 'pid'"]),
        (
            ["simulate", "thesis-linear", "--compare", "open-loop,thesis-gapid"],
            1,
            ["did you mean 'thesis-ga-pid'"],
        ),
        (["simulate"], 2, ["give a SCENARIO"]),
        (["simulate", "thesis-linear", "--list"], 2, ["--list takes no SCENARIO"]),
        (["simulate", "thesis-linear", "--compare", ","], 2, ["at least one controller"]),
        (["simulate", "thesis-linear", "--controller", "a", "--compare", "b"], 2, ["not allowed with"]),
        (["simulate", "thesis-linear", "--seed", "-1"], 2, ["--seed"]),
        (["simulate", "thesis-linear", "--duration", "nan"], 2, ["--duration"]),
        (["simulate", "thesis-linear", "--duration", "0"], 1, ["duration", "> 0"]),
    ],
)
def test_cli_errors_are_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], code: int, fragments: list[str]
) -> None:
    got, out, err = run(capsys, *argv)
    assert got == code and out == ""
    one_line_error(err, *fragments)


def test_cli_malformed_scenario_files(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    (tmp_path / "broken.toml").write_text("[robots]\nplant = 'thesis'\n[trajectory\n")
    code, _, err = run(capsys, "simulate", tmp_path / "broken.toml")
    assert code == 1
    one_line_error(err, "broken.toml", "invalid TOML", "line 3")
    (tmp_path / "typo.toml").write_text(
        "[robots]\nplant = 'thesis'\n[trajectory]\nthesis = 'thesis-linear'\n"
        "[actuators]\nkind = 'linear'\nspread_pct = 3.0\n"
    )
    code, _, err = run(capsys, "simulate", tmp_path / "typo.toml")
    assert code == 1
    one_line_error(err, "actuators.spread_percent", "did you mean 'spread_percent'")
    code, _, err = run(capsys, "simulate", tmp_path / "absent.toml")
    assert code == 1
    one_line_error(err, "absent.toml", "not found")


def test_cli_help(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "simulate", "--help")
    assert code == 0 and "example" in out and "mm" in out and "deg" in out and "--compare" in out


# ------------------------------------------------------------------------------------------------
# Parapose's own controller against issue 3's accuracy targets (true pose, steady state)


@pytest.mark.parametrize(
    ("scenario", "position_mm", "angle_rad"),
    [("thesis-nonlinear", 0.02, 1e-4), ("thesis-linear", 0.003, 1e-4)],
)
def test_parapose_ff_reaches_the_accuracy_targets(
    scenario: str, position_mm: float, angle_rad: float
) -> None:
    # The plant's six actuators are the seeded, differing ones; the controller knows only the
    # nominal model.
    result = parapose.simulate(scenario, controller="parapose-ff")
    assert result.status == "completed"
    for axis in ("x", "y", "z"):
        assert result.metrics[axis]["steady_state"] <= position_mm, axis
    for axis in ("alpha", "beta", "gamma"):
        assert result.metrics[axis]["steady_state"] <= angle_rad, axis
    baseline = parapose.simulate(scenario, controller="thesis-ga-pid")
    assert result.metrics["x"]["steady_state"] * 20 < baseline.metrics["x"]["steady_state"]


def test_the_cascade_holds_the_experiment_where_pose_feedback_cannot() -> None:
    """thesis-experiment (as-built plant, ruler model, 29 Hz tracker 35 ms late): the estimator's
    offset removes the geometric error the late, slow tracker shows; issue 5's target is 0.1 mm."""
    cascade = simulate("thesis-experiment", controller="parapose-cascade", record=False)
    pose_feedback = simulate("thesis-experiment", controller="parapose-ff", record=False)
    for axis in ("x", "y", "z"):
        assert cascade.metrics[axis]["steady_state"] < 0.1, cascade.metrics[axis]
        assert pose_feedback.metrics[axis]["steady_state"] > 3 * cascade.metrics[axis]["steady_state"]


def test_the_estimator_can_be_switched_off_and_configured() -> None:
    plain = simulate("thesis-linear-noise", controller="parapose-ff", duration=2.0, record=False)
    off = simulate(
        "thesis-linear-noise",
        controller=ControllerConfig("cascade-off", "parapose-cascade", "preset", estimator=False),
        duration=2.0,
        record=False,
    )
    assert json.dumps(off.metrics) == json.dumps(plain.metrics)  # lags are NaN without signals
    cascade = simulate("thesis-linear-noise", controller="parapose-cascade", duration=2.0, record=False)
    assert json.dumps(cascade.metrics) != json.dumps(plain.metrics)
    with pytest.raises(ScenarioError, match=r"estimator\.smoothing_s"):
        simulate(
            "thesis-linear",
            controller=ControllerConfig("c", "parapose-ff", "preset", estimator={"smoothing_s": -1}),
            duration=0.1,
        )


def test_thesis_pi_on_the_experiment_is_in_the_range_of_table_5_7() -> None:
    """Table 5.7: 0.75 / 0.25 / 1.1 mm; issue 5 asks every axis within twice the worst (2.2 mm). The
    filter of DEFAULT_MEASUREMENT_FILTER_S keeps the loop stable with the tracker's 35 ms."""
    result = simulate("thesis-experiment", controller="thesis-pi", record=False)
    assert result.status == "completed"
    for axis in ("x", "y", "z"):
        assert result.metrics[axis]["steady_state"] < 2.2, result.metrics[axis]
