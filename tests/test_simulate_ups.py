"""The 6-UPS twin from Python: scenario ``linuxcnc-hexapod-circle`` (docs/design.md §3b) with every
controller preset, the transmission of the actuator settings, joint units, and the refusal of a
scenario whose plant and model are of different kinds (``mixed_leg_kinds``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import parapose
from parapose import (
    Scenario,
    ScenarioError,
    SimulationResult,
    _core,  # noqa: PLC2701 - the core's own refusals, below the scenario's
    simulate,
)
from parapose.actuators import NonlinearMotor
from parapose.actuators.model_file import load_actuator_models, write_actuator_models
from parapose.cli.main import main
from parapose.emulate.robot import RobotEmulator, RobotEmulatorError
from parapose.errors import InvalidInputError
from parapose.robot.stewart import StewartRobot
from parapose.sim.simulation import actuator_arguments

SCENARIO = "linuxcnc-hexapod-circle"
SHORT_S = 6.0  # as crates/parapose-core/tests/sim_ups.rs: a third of the circle's 20 s
CIRCLE_TEXT = (Path(parapose.__file__).parent / "scenarios" / f"{SCENARIO}.toml").read_text(encoding="utf-8")


def circle(times_s: np.ndarray) -> np.ndarray:
    """The circle of §3b written out: x = 50 sin(t/2) mm, y = 50 cos(t/2) mm, z = 508 + 25 sin(t/2)
    mm, α = β = γ = 0.035 sin(t/2) rad."""
    s, c = np.sin(times_s / 2), np.cos(times_s / 2)
    return np.column_stack([0.05 * s, 0.05 * c, 0.508 + 0.025 * s, 0.035 * s, 0.035 * s, 0.035 * s])


def edited(old: str, new: str, tmp_path: Path) -> Path:
    assert old in CIRCLE_TEXT, old
    path = tmp_path / "edited.toml"
    path.write_text(CIRCLE_TEXT.replace(old, new), encoding="utf-8")
    return path


def test_the_preset_is_the_circle_of_the_design() -> None:
    scenario = Scenario.preset(SCENARIO)
    assert isinstance(scenario.plant, StewartRobot) and isinstance(scenario.model, StewartRobot)
    assert (scenario.plant.name, scenario.model.name) == ("linuxcnc-hexapod-as-built", "linuxcnc-hexapod")
    assert scenario.duration_s == 20.0 and scenario.motor_kind == "nonlinear"
    assert scenario.transmission == {"lead_mm_per_rev": 40.0}
    assert actuator_arguments(scenario)["lead_mm_per_rev"] == 40.0
    trajectory = scenario.trajectory()
    assert trajectory.poses.shape == (20001, 6)
    np.testing.assert_allclose(trajectory.poses, circle(trajectory.times), rtol=0, atol=1e-15)
    assert SCENARIO in parapose.list_scenarios()


@pytest.mark.parametrize("controller", list(parapose.list_controllers()))
def test_every_preset_completes_the_circle(controller: str) -> None:
    result = simulate(SCENARIO, controller, duration=SHORT_S)
    assert result.status == "completed", result.message
    assert result.joint_angles is not None and result.joint_setpoints is not None
    # The joints are struts, m: 755.56 mm at home, ±58 mm along the circle, within the stroke
    # [605.56, 905.56] mm of design §3b (the thesis PIDs overshoot, inside it).
    strokes = StewartRobot.preset("linuxcnc-hexapod").strokes
    assert (strokes[:, 0] < result.joint_angles).all() and (result.joint_angles < strokes[:, 1]).all()
    assert result.joint_setpoints[0].min() > 0.69 and result.joint_setpoints[0].max() < 0.82


def test_the_cascade_holds_the_circle_as_the_rust_twin_does() -> None:
    """Over the full 20 s, the cascade on the tracker: ≤ 0.02 mm and ≤ 0.1 mrad steady state (the
    issue's target; sim_ups.rs prints 0.022 mm / 0.031 mrad for its own seeded errors), and far
    below the open loop's millimetres."""
    cascade = simulate(SCENARIO, "parapose-cascade", record=False)
    open_loop = simulate(SCENARIO, "open-loop", record=False)
    assert cascade.status == "completed"
    position_mm = max(cascade.metrics[axis]["steady_state"] for axis in "xyz")
    angle_mrad = 1e3 * max(cascade.metrics[axis]["steady_state"] for axis in ("alpha", "beta", "gamma"))
    assert position_mm <= 0.02 and angle_mrad <= 0.1, (position_mm, angle_mrad)
    assert max(open_loop.metrics[axis]["steady_state"] for axis in "xyz") > 100 * position_mm


def test_the_transmission_drives_the_struts(tmp_path: Path) -> None:
    """The lead sets the motor speed a strut speed needs, hence the voltage: twice the lead, half the
    mean voltage of the open loop (its back-EMF term); without the screw (a direct drive, motor
    angle = strut length in m) the open loop misses the circle by centimetres."""

    def open_loop(path: Path | str) -> SimulationResult:
        result = simulate(
            Scenario.from_toml(path) if isinstance(path, Path) else path, "open-loop", duration=6.0
        )
        assert result.status == "completed" and result.voltages is not None
        return result

    screw = open_loop(SCENARIO)
    double = open_loop(edited("lead_mm_per_rev = 40.0", "lead_mm_per_rev = 80.0", tmp_path))
    direct = open_loop(edited("lead_mm_per_rev = 40.0", "", tmp_path))
    assert double.voltages is not None and screw.voltages is not None
    ratio = np.abs(double.voltages).mean() / np.abs(screw.voltages).mean()
    assert 0.45 < ratio < 0.55, ratio
    assert direct.metrics["x"]["steady_state"] > 3 * screw.metrics["x"]["steady_state"]


@pytest.mark.parametrize(
    ("old", "new", "code"),
    [
        ("lead_mm_per_rev = 40.0", "lead_mm_per_rev = 0.0", "out_of_range"),
        ("lead_mm_per_rev = 40.0", "lead_mm_per_rev = 40.0\nratio = 5.0", "conflicting_keys"),
        ("lead_mm_per_rev = 40.0", 'lead_mm_per_rev = "40"', "wrong_type"),
        ("sine_period_s = 12.566370614359172", "sine_period_s = -1.0", "out_of_range"),
        ('model = "linuxcnc-hexapod"', 'model = "thesis"', "mixed_leg_kinds"),
    ],
)
def test_bad_settings_are_refused_by_name(tmp_path: Path, old: str, new: str, code: str) -> None:
    with pytest.raises(ScenarioError) as caught:
        Scenario.from_toml(edited(old, new, tmp_path))
    assert caught.value.code == code, caught.value


def test_the_core_refuses_a_bad_lead_and_mixed_kinds() -> None:
    ups = StewartRobot.preset("linuxcnc-hexapod")._model
    rss = parapose.Robot.preset("thesis")._model
    setpoints = np.tile(np.array([0.0, 0.0, 0.508, 0.0, 0.0, 0.0]), (11, 1))
    with pytest.raises(_core.SimulationError) as caught:
        _core.simulate(ups, setpoints, actuators={"lead_mm_per_rev": float("nan")})
    assert caught.value.args[0] == "invalid_lead" and "lead_mm_per_rev" in caught.value.args[-1]
    with pytest.raises(_core.SimulationError) as caught:
        _core.simulate(ups, setpoints, actuators={"lead_mm_per_rev": 40.0, "ratio": 2.0})
    assert caught.value.args[0] == "invalid_argument"
    with pytest.raises(_core.SimulationError) as caught:
        _core.simulate(ups, setpoints, model=rss, actuators={"lead_mm_per_rev": 40.0})
    assert caught.value.args[0] == "mixed_leg_kinds"


def test_cli_compare_and_mixed_kinds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code = main(
        [
            "simulate",
            SCENARIO,
            "--compare",
            "open-loop,parapose-cascade",
            "--duration",
            "2",
            "--out",
            str(out),
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0 and "parapose-cascade" in printed and (out / "compare.json").is_file()
    assert (out / "parapose-cascade" / "report.html").is_file()
    mixed = edited('model = "linuxcnc-hexapod"', 'model = "thesis"', tmp_path)
    code = main(["simulate", str(mixed), "--controller", "open-loop"])
    err = capsys.readouterr().err
    assert code != 0 and "robots.model" in err and "ups" in err and "model of the plant's kind" in err, err


def test_signals_csv_has_struts_in_mm(tmp_path: Path) -> None:
    result: SimulationResult = simulate(SCENARIO, "parapose-cascade", duration=0.5)
    assert result.joint_angles is not None
    result.save(tmp_path, figures=False)
    header = (tmp_path / "signals.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    assert "q1_mm" in header and "q_set6_mm" in header and not any(h.startswith("theta") for h in header)
    rows = np.loadtxt(tmp_path / "signals.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, header.index("q1_mm")], result.joint_angles[:, 0] * 1e3, rtol=1e-9)


def test_the_emulators_refuse_a_strut_plant_by_name() -> None:
    """The emulators serve 6-RSS plants (their UPS side is another part of issue 14): a clear
    refusal before any socket is bound, not a type error from the extension."""
    with pytest.raises(RobotEmulatorError) as caught:
        RobotEmulator(SCENARIO)
    assert caught.value.code == "unsupported_kind" and "6-UPS" in str(caught.value)


def test_an_actuator_file_carries_its_transmission(tmp_path: Path) -> None:
    """``[actuators] models = "file.toml"``: the file's ``lead_mm_per_rev`` drives the struts unless
    the scenario gives its own; a bad one is refused naming the key."""
    nominal = NonlinearMotor()
    write_actuator_models(
        tmp_path / "motors.toml",
        [str(i) for i in range(1, 7)],
        [nominal] * 6,
        extra={"lead_mm_per_rev": 40.0},
    )
    assert load_actuator_models(tmp_path / "motors.toml").transmission == {"lead_mm_per_rev": 40.0}
    lines = CIRCLE_TEXT.replace("spread_percent = 3.0", 'models = "motors.toml"').splitlines()
    text = "\n".join(line for line in lines if not line.startswith("lead_mm_per_rev"))
    (tmp_path / "from-file.toml").write_text(text, encoding="utf-8")
    scenario = Scenario.from_toml(tmp_path / "from-file.toml")
    assert actuator_arguments(scenario)["lead_mm_per_rev"] == 40.0
    assert simulate(scenario, "parapose-cascade", duration=1.0, record=False).status == "completed"
    write_actuator_models(tmp_path / "bad.toml", ["1"], [nominal], extra={"lead_mm_per_rev": 0.0})
    with pytest.raises(InvalidInputError, match=r"lead_mm_per_rev = 0\.0"):
        load_actuator_models(tmp_path / "bad.toml")
