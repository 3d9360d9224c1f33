"""Scenario and controller files: presets, parsing to SI, and every refusal (code, field, message)."""

from __future__ import annotations

import math
from dataclasses import astuple
from pathlib import Path

import numpy as np
import pytest

import parapose
from parapose.errors import ScenarioError
from parapose.sim.controller_file import controller_preset_names, list_controllers, load_controller
from parapose.sim.scenario import Scenario, TrackerFeedback, list_scenarios, load_scenario

PRESETS = [
    "linuxcnc-hexapod-circle",
    "thesis-experiment",
    "thesis-linear",
    "thesis-linear-noise",
    "thesis-linear-noise-disturbance",
    "thesis-nonlinear",
]

MINIMAL = """
[robots]
plant = "thesis"

[trajectory]
thesis = "thesis-linear"
duration_s = 2.0

[actuators]
kind = "linear"
spread_percent = 3.0
"""

TRACKER = """
[feedback]
kind = "tracker"
rate_hz = 29.0
latency_ms = 35.0
noise_sigma_mm = 0.03
noise_sigma_mrad = 0.05
"""


def parse(text: str) -> Scenario:
    return Scenario.from_toml_string(text, "test.toml")


def refused(text: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as caught:
        parse(text)
    return caught.value


# --- presets ----------------------------------------------------------------------------------------


def test_the_presets_are_listed_with_one_line_descriptions() -> None:
    scenarios = list_scenarios()
    assert list(scenarios) == PRESETS
    assert all(text and "\n" not in text for text in scenarios.values())
    assert parapose.list_scenarios() == scenarios


def test_controller_presets_are_the_cores_with_descriptions() -> None:
    controllers = list_controllers()
    assert list(controllers)[:4] == ["open-loop", "thesis-pid", "thesis-ga-pid", "thesis-pi"]
    assert list(controllers) == controller_preset_names()
    assert "7.627" in controllers["thesis-ga-pid"] and "table 4.1" in controllers["thesis-pid"]


def test_thesis_linear_preset_in_si() -> None:
    scenario = Scenario.preset("thesis-linear")
    assert (scenario.name, scenario.trajectory_name, scenario.motor_kind) == (
        "thesis-linear",
        "thesis-linear",
        "linear",
    )
    assert scenario.plant.name == scenario.model.name == "thesis"
    assert scenario.feedback is None and scenario.disturbances == ()
    assert scenario.spread == pytest.approx(0.03) and scenario.duration_s == 10.0
    assert scenario.step_s == pytest.approx(1e-3) and scenario.steady_state_fraction == 0.25
    assert not scenario.measurement_differs
    without, with_pid = scenario.references
    assert without.controller == "open-loop" and with_pid.controller == "thesis-pid"
    np.testing.assert_allclose(with_pid.steady_state[:3], [32e-6, 32e-6, 0.0])
    np.testing.assert_allclose(without.nitae[:3], [0.5030e-3, 0.476e-3, 0.0436e-3])
    assert all(math.isnan(value) for value in with_pid.steady_state[3:])


def test_noise_and_disturbance_presets() -> None:
    noisy = Scenario.preset("thesis-linear-noise")
    assert noisy.position_noise_variance_m2 == pytest.approx(0.5e-6)
    assert noisy.angle_noise_variance_rad2 == pytest.approx(0.5e-6)
    assert noisy.measurement_differs and noisy.disturbances == ()
    disturbed = Scenario.preset("thesis-linear-noise-disturbance")
    assert [step.time_s for step in disturbed.disturbances] == [6.0, 8.0]
    for step in disturbed.disturbances:
        np.testing.assert_allclose(step.offset, [2e-3, 2e-3, 2e-3, 0.0, 0.0, 0.0])


def test_nonlinear_and_experiment_presets() -> None:
    nonlinear = Scenario.preset("thesis-nonlinear")
    assert nonlinear.motor_kind == "nonlinear" and nonlinear.trajectory_name == "thesis-nonlinear"
    (table_4_5,) = nonlinear.references
    np.testing.assert_allclose(table_4_5.steady_state[:3], [0.6e-3, 0.4e-3, 0.2e-3])
    np.testing.assert_allclose(np.degrees(table_4_5.steady_state[3:]), [0.112, 0.089, 0.196])
    experiment = Scenario.preset("thesis-experiment")
    assert experiment.plant.name == "thesis-as-built" and experiment.model.name == "thesis"
    assert experiment.duration_s == 20.0 and experiment.trajectory_name == "thesis-experiment"
    assert astuple(experiment.feedback) == pytest.approx((29.0, 0.035, 0.03e-3, 0.05e-3, 0.0))
    assert {reference.against for reference in experiment.references} == {"measured"}
    np.testing.assert_allclose(experiment.references[1].steady_state[3:], [0.004, 0.00145, 0.002], rtol=1e-5)


def test_defaults_of_a_minimal_file() -> None:
    scenario = parse(MINIMAL)
    assert scenario.name == "scenario" and scenario.description == "" and scenario.seed == 0
    assert scenario.model.name == "thesis" and scenario.actuator_seed == 0
    assert scenario.step_s == pytest.approx(1e-3) and scenario.max_lag_s == 1.5
    assert scenario.position_noise_variance_m2 == 0.0 and scenario.references == ()


def test_tracker_and_units_are_converted_to_si() -> None:
    text = (
        MINIMAL
        + TRACKER
        + "dropout_probability = 0.1\n"
        + (
            "[simulation]\nstep_ms = 0.5\n[metrics]\nsteady_state_percent = 10\nmax_lag_s = 0.5\n"
            "[[disturbances]]\ntime_s = 1.0\noffset_deg = [0.0, 0.0, 1.0]\n"
        )
    )
    scenario = parse(text)
    assert isinstance(scenario.feedback, TrackerFeedback)
    assert astuple(scenario.feedback) == pytest.approx((29.0, 0.035, 3e-5, 5e-5, 0.1))
    assert scenario.step_s == pytest.approx(5e-4) and scenario.steady_state_fraction == pytest.approx(0.1)
    np.testing.assert_allclose(scenario.disturbances[0].offset, [0, 0, 0, 0, 0, math.radians(1.0)])
    assert len(scenario.trajectory()) == 4001


def test_files_resolve_robot_and_csv_paths_relative_to_themselves(tmp_path: Path) -> None:
    (tmp_path / "robot.toml").write_text(parapose.Robot.preset("thesis").to_toml(), encoding="utf-8")
    parapose.thesis_trajectory("thesis-linear", 1.0, 100.0).to_csv(tmp_path / "poses.csv")
    text = MINIMAL.replace('plant = "thesis"', 'plant = "robot.toml"\nmodel = "thesis-as-built"')
    text = text.replace('thesis = "thesis-linear"\nduration_s = 2.0', 'csv = "poses.csv"')
    path = tmp_path / "mine.toml"
    path.write_text(text, encoding="utf-8")
    scenario = load_scenario(path)
    assert scenario.name == "mine" and scenario.source == str(path)
    assert scenario.model.name == "thesis-as-built" and scenario.duration_s == pytest.approx(1.0)
    trajectory = scenario.trajectory()
    assert len(trajectory) == 1001  # resampled on the 1 ms step grid
    np.testing.assert_allclose(
        trajectory.poses[::10], parapose.thesis_trajectory("thesis-linear", 1.0, 100.0).poses, atol=1e-12
    )
    assert len(scenario.trajectory(0.5)) == 501
    with pytest.raises(parapose.InvalidInputError, match="longer than the CSV trajectory"):
        scenario.trajectory(2.0)
    with pytest.raises(ScenarioError, match=r"trajectory\.duration_s") as caught:
        Scenario.from_toml_string(
            text.replace('csv = "poses.csv"', 'csv = "poses.csv"\nduration_s = 3.0'), base_dir=tmp_path
        )
    assert caught.value.code == "out_of_range"


def test_load_scenario_accepts_names_paths_and_scenarios() -> None:
    scenario = load_scenario("thesis-linear")
    assert load_scenario(scenario) is scenario
    with pytest.raises(ScenarioError, match="did you mean 'thesis-linear'") as caught:
        load_scenario("thesis-linaer")
    assert caught.value.code == "unknown_preset"
    with pytest.raises(ScenarioError) as caught:
        load_scenario("missing/scenario.toml")
    assert caught.value.code == "file_not_found"


def test_a_thesis_trajectory_can_be_lengthened() -> None:
    scenario = Scenario.preset("thesis-nonlinear")
    assert len(scenario.trajectory(12.5)) == 12501
    with pytest.raises(parapose.InvalidInputError, match="duration"):
        scenario.trajectory(-1.0)


# --- refusals ------------------------------------------------------------------------------------------

REFUSALS = [
    # (what is changed, code, field, fragment of the message)
    (MINIMAL + "[feedbak]\nkind = 'ideal'\n", "unknown_key", "feedbak", "did you mean 'feedback'"),
    (
        MINIMAL + TRACKER.replace("latency_ms", "latency_s"),
        "missing_key",
        "feedback.latency_ms",
        "did you mean 'latency_ms'",
    ),
    (MINIMAL + "[feedback]\nrate_hz = 29.0\n", "unknown_key", "feedback.rate_hz", 'kind = "tracker"'),
    (MINIMAL + "[feedback]\nkind = 'traker'\n", "unknown_choice", "feedback.kind", "did you mean 'tracker'"),
    (MINIMAL + TRACKER.replace("29.0", "0.0"), "out_of_range", "feedback.rate_hz", "in [1, 10000] Hz"),
    (
        MINIMAL + TRACKER + "dropout_probability = 1.5\n",
        "out_of_range",
        "feedback.dropout_probability",
        "<= 1",
    ),
    (
        MINIMAL.replace("duration_s = 2.0", 'duration_s = "2"'),
        "wrong_type",
        "trajectory.duration_s",
        "a string",
    ),
    (MINIMAL.replace("duration_s = 2.0", "duration_s = nan"), "non_finite", "trajectory.duration_s", "nan"),
    (
        MINIMAL.replace("spread_percent = 3.0", "spread_percent = inf"),
        "non_finite",
        "actuators.spread_percent",
        "inf",
    ),
    (
        MINIMAL.replace("spread_percent = 3.0", "spread_percent = 50"),
        "out_of_range",
        "actuators.spread_percent",
        "<= 30",
    ),
    (
        MINIMAL.replace("spread_percent = 3.0", "spread_percent = true"),
        "wrong_type",
        "actuators.spread_percent",
        "boolean",
    ),
    (MINIMAL.replace("spread_percent = 3.0", ""), "missing_key", "actuators.spread_percent", "3.0"),
    (
        MINIMAL.replace('kind = "linear"', 'kind = "linaer"'),
        "unknown_choice",
        "actuators.kind",
        "did you mean 'linear'",
    ),
    (MINIMAL.replace('plant = "thesis"', ""), "missing_key", "robots.plant", "preset"),
    (MINIMAL.replace('[robots]\nplant = "thesis"', ""), "missing_key", "robots", "[robots]"),
    (MINIMAL.replace('[robots]\nplant = "thesis"', "robots = 3"), "wrong_type", "robots", "a table"),
    (
        MINIMAL.replace('plant = "thesis"', 'plant = "thesys"'),
        "unknown_robot",
        "robots.plant",
        "did you mean 'thesis'",
    ),
    (
        MINIMAL.replace('plant = "thesis"', 'plant = "no/robot.toml"'),
        "file_not_found",
        "robots.plant",
        "robot file not found",
    ),
    (
        MINIMAL.replace('plant = "thesis"', 'plant = "thesis"\nmodle = "thesis"'),
        "unknown_key",
        "robots.modle",
        "did you mean 'model'",
    ),
    (
        MINIMAL.replace('"thesis-linear"', '"thesis-lin"'),
        "unknown_choice",
        "trajectory.thesis",
        "did you mean 'thesis-linear'",
    ),
    (MINIMAL.replace('thesis = "thesis-linear"', ""), "missing_key", "trajectory", 'csv = "<pose CSV path>"'),
    (
        MINIMAL.replace('thesis = "thesis-linear"', 'thesis = "thesis-linear"\ncsv = "a.csv"'),
        "bad_trajectory",
        "trajectory",
        "only one",
    ),
    (
        MINIMAL.replace('thesis = "thesis-linear"', 'csv = "missing.csv"'),
        "bad_trajectory",
        "trajectory.csv",
        "file not found",
    ),
    (
        MINIMAL + "[[disturbances]]\noffset_mm = [2.0, 2.0, 2.0]\n",
        "missing_key",
        "disturbances[0].time_s",
        "time of the step",
    ),
    (
        MINIMAL + "[[disturbances]]\ntime_s = 6.0\noffset_mm = [2.0, 2.0]\n",
        "wrong_length",
        "disturbances[0].offset_mm",
        "exactly 3",
    ),
    (
        MINIMAL + "[[disturbances]]\ntime_s = 6.0\noffset_mm = [2.0, 2.0, true]\n",
        "wrong_type",
        "disturbances[0].offset_mm",
        "element 2",
    ),
    (
        MINIMAL
        + "[[disturbances]]\ntime_s = 6.0\n[[disturbances]]\ntime_s = 8.0\noffset_m = [2.0, 2.0, 2.0]\n",
        "unknown_key",
        "disturbances[1].offset_m",
        "did you mean 'offset_mm'",
    ),
    ("disturbances = 3\n" + MINIMAL, "wrong_type", "disturbances", "array of tables"),
    ("[scenario]\nseed = -1\n" + MINIMAL, "wrong_type", "scenario.seed", "integer"),
    ("[scenario]\nseed = 1.5\n" + MINIMAL, "wrong_type", "scenario.seed", "integer"),
    ("[simulation]\nstep_ms = 0\n" + MINIMAL, "out_of_range", "simulation.step_ms", "in [0.05, 1000] ms"),
    (
        "[metrics]\nsteady_state_percent = 120\n" + MINIMAL,
        "out_of_range",
        "metrics.steady_state_percent",
        "<= 100",
    ),
    (
        "[measurement_noise]\nvariance_mm2 = -0.5\n" + MINIMAL,
        "out_of_range",
        "measurement_noise.variance_mm2",
        ">= 0",
    ),
    (
        "[measurement_noise]\nsigma_mm = 0.5\n" + MINIMAL,
        "unknown_key",
        "measurement_noise.sigma_mm",
        "known keys",
    ),
    (MINIMAL + "[[reference]]\ncontroller = 'open-loop'\n", "missing_key", "reference[0].label", "label ="),
    (
        MINIMAL + "[[reference]]\nlabel = 'x'\nsteady_state_mn = [1, 2, 3]\n",
        "unknown_key",
        "reference[0].steady_state_mn",
        "did you mean 'steady_state_mm'",
    ),
    (
        MINIMAL + "[[reference]]\nlabel = 'x'\nagainst = 'estimate'\n",
        "unknown_choice",
        "reference[0].against",
        '"measured"',
    ),
    (MINIMAL + "[x\n", "toml_syntax", None, "line 12"),
]


@pytest.mark.parametrize(("text", "code", "field", "fragment"), REFUSALS)
def test_refusals_name_the_field_and_the_fix(text: str, code: str, field: str | None, fragment: str) -> None:
    error = refused(text)
    assert (error.code, error.field) == (code, field), str(error)
    assert fragment in str(error)
    assert str(error).startswith("test.toml: ") and "\n" not in str(error)
    assert isinstance(error, ValueError) and isinstance(error, parapose.ParaposeError)


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as caught:
        Scenario.from_toml(tmp_path)
    assert caught.value.code == "unreadable"
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError) as caught:
        Scenario.from_toml(binary)
    assert caught.value.code == "unreadable" and caught.value.source == str(binary)


def test_a_bad_robot_file_is_refused_naming_the_scenario_field(tmp_path: Path) -> None:
    (tmp_path / "robot.toml").write_text("[robot]\nname = 'x'\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as caught:
        Scenario.from_toml_string(MINIMAL.replace('"thesis"', '"robot.toml"'), "s.toml", base_dir=tmp_path)
    assert caught.value.field == "robots.plant" and caught.value.code == "missing_key"
    assert "home" in str(caught.value)


def test_a_malformed_csv_is_refused_naming_the_line(tmp_path: Path) -> None:
    (tmp_path / "bad.csv").write_text("t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,0,118.5,0,0\n")
    text = MINIMAL.replace('thesis = "thesis-linear"\nduration_s = 2.0', 'csv = "bad.csv"')
    with pytest.raises(ScenarioError, match="line 2") as caught:
        Scenario.from_toml_string(text, "s.toml", base_dir=tmp_path)
    assert caught.value.field == "trajectory.csv"


# --- controllers ---------------------------------------------------------------------------------------


def test_controllers_from_presets_dicts_and_files(tmp_path: Path) -> None:
    preset = load_controller("thesis-ga-pid")
    assert (preset.name, preset.spec, preset.source) == ("thesis-ga-pid", "thesis-ga-pid", "preset")
    custom = load_controller({"kind": "pid", "kp": 10.0, "ki": 2.0})
    assert custom.name == "pid(kp=10, ki=2)" and custom.spec == {"kind": "pid", "kp": 10.0, "ki": 2.0}
    path = tmp_path / "tuned.toml"
    path.write_text('name = "ga-7"\ndescription = "GA"\n[controller]\nkind = "pid"\nkp = 7.0\nkd = 2.5\n')
    tuned = load_controller(path)
    assert (tuned.name, tuned.spec, tuned.source) == (
        "ga-7",
        {"kind": "pid", "kp": 7.0, "kd": 2.5},
        str(path),
    )
    assert load_controller(tuned) is tuned
    path.write_text('[controller]\nkind = "filtered-pi"\nkp = [0.8, 0.9, 1.0, 0.9, 1.1, 1.0]\nki = 3.75\n')
    assert load_controller(path).name == "tuned"


CONTROLLER_REFUSALS = [
    ("thesis-ga-pd", "unknown_controller", "did you mean 'thesis-ga-pid'"),
    ({"kind": "pid", "kq": 1.0}, "invalid_controller", 'unknown key "kq"'),
    ({"kind": "pid", "kp": -1.0}, "invalid_controller", "kp"),
    ({"kind": "pid", "kp": math.nan}, "invalid_controller", "kp"),
    ({"kind": "pidd"}, "invalid_controller", "controller.kind"),
]


@pytest.mark.parametrize(("controller", "code", "fragment"), CONTROLLER_REFUSALS)
def test_controller_refusals(controller: object, code: str, fragment: str) -> None:
    with pytest.raises(ScenarioError) as caught:
        load_controller(controller)  # type: ignore[arg-type]
    assert caught.value.code == code and fragment in str(caught.value), str(caught.value)


@pytest.mark.parametrize(
    ("text", "code", "fragment"),
    [
        ('kind = "pid"\n', "missing_key", "[controller]"),
        ("[controller]\nkp = 1.0\n", "missing_key", "controller.kind"),
        ('nmae = "x"\n[controller]\nkind = "pid"\n', "unknown_key", "did you mean 'name'"),
        ('[controller]\nkind = "pid"\nkp = "high"\n', "invalid_controller", "controller.kp"),
        ("[controller\n", "toml_syntax", "line 1"),
    ],
)
def test_controller_file_refusals(tmp_path: Path, text: str, code: str, fragment: str) -> None:
    path = tmp_path / "c.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as caught:
        load_controller(path)
    assert caught.value.code == code and fragment in str(caught.value), str(caught.value)
    assert str(caught.value).startswith(str(path))


def test_controller_file_with_an_estimator(tmp_path: Path) -> None:
    path = tmp_path / "cascade.toml"
    path.write_text('[controller]\nkind = "feedforward"\nkp = 0.4\n[estimator]\nwindow_s = 0.5\n')
    config = load_controller(path)
    assert config.spec == {"kind": "feedforward", "kp": 0.4}
    assert config.estimator == {"window_s": 0.5}
    assert load_controller("parapose-cascade").estimator is None  # the preset's own


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[estimator]\nwindw_s = 0.5\n", 'unknown key "windw_s"'),
        ("[estimator]\nwindow_s = -1.0\n", "estimator.window_s"),
        ("[estimator]\nposition_rate_m_s = 0.0\n", "estimator.position_rate_m_s"),
    ],
)
def test_controller_file_estimator_refusals(tmp_path: Path, text: str, fragment: str) -> None:
    path = tmp_path / "c.toml"
    path.write_text('[controller]\nkind = "feedforward"\n' + text, encoding="utf-8")
    with pytest.raises(ScenarioError) as caught:
        load_controller(path)
    assert caught.value.code == "invalid_controller" and fragment in str(caught.value), str(caught.value)
