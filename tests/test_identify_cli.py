"""``parapose identify``: record, linear and nonlinear end to end (small runs), JSON, errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from parapose.actuators.model_file import load_actuator_models
from parapose.cli.main import main
from parapose.identify import load_identification


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ident") / "data"
    assert main(["identify", "record", "--synthetic", "--out", str(out), "--seed", "2"]) == 0
    return out


def test_record_writes_the_experiments_and_the_truth(data_dir: Path) -> None:
    assert sorted(p.name for p in data_dir.iterdir()) == [
        "pulse.csv",
        "sine.csv",
        "truth.toml",
        "validation.csv",
    ]
    truth = load_actuator_models(data_dir / "truth.toml")
    assert truth.kind == "nonlinear" and truth.labels == tuple("123456")
    assert "angle_deg_6" in (data_dir / "pulse.csv").read_text().splitlines()[1]


def test_nonlinear_json_summary_and_files(
    data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "nl"
    argv = ["identify", "nonlinear", str(data_dir), "--out", str(out), "--actuators", "3", "--pop", "16"]
    document = _json(capsys, [*argv, "--generations", "3", "--no-progress", "--no-figures", "--json"])
    assert document["kind"] == "nonlinear" and document["fixed"] == {"K6": 4.349}
    assert document["validation"] == "validation"
    fit = document["actuators"][0]
    assert set(fit["points"]) == {"A", "B", "C", "B_polished"}
    assert document["validation_worst_rms_deg"] == fit["errors"]["validation"]["rms_deg"]
    assert "truth_relative_error" in document
    assert load_identification(out).actuators[0].parameters == fit["parameters"]
    assert (out / "parameters.toml").is_file()


def test_linear_text_report(data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["identify", "linear", str(data_dir), "--out", str(tmp_path / "lin"), "--actuators", "1,2"]
    assert main([*argv, "--pop", "12", "--generations", "2", "--no-progress", "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert "thesis 3.2" in text and "Fixed (not identifiable from an angle record): L = 0.73001" in text
    assert "b0 kp" in text
    # The nonlinear fit can reuse each actuator's identified servo, as the thesis did.
    linear = load_actuator_models(tmp_path / "lin" / "parameters.toml")
    argv = ["identify", "nonlinear", str(data_dir), "--out", str(tmp_path / "nl"), "--actuators", "2"]
    argv += ["--servo-from", str(tmp_path / "lin"), "--pop", "8", "--generations", "1", "--no-polish"]
    document = _json(capsys, [*argv, "--no-progress", "--no-figures", "--json"])
    servo = linear.servos[1]
    assert servo is not None
    assert document["settings"]["servos"]["2"]["kp_v_per_rad"] == servo.kp


def test_errors_are_one_line_with_exit_code(
    data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "pulse.csv").write_text("t_s,setpoint_deg,angle_deg_1\n0,0,0\n0,0,0\n", encoding="utf-8")
    assert main(["identify", "linear", str(bad), "--out", str(tmp_path / "o")]) == 1
    assert "pulse.csv:3: time 0 s repeats" in capsys.readouterr().err
    argv = ["identify", "nonlinear", str(data_dir), "--out", str(tmp_path / "o"), "--fix", "K9=1"]
    assert main(argv) == 1
    assert "cannot fix 'K9'" in capsys.readouterr().err
    assert main(["identify", "nonlinear", str(data_dir), "--out", "x", "--mutation", "2"]) == 2
    assert main(["identify", "nonlinear", "--help"]) == 0
    assert "K6 (nonlinear)" in capsys.readouterr().out


def test_a_scenario_simulates_an_actuator_model_file(data_dir: Path, tmp_path: Path) -> None:
    # truth.toml of seed 2 holds the core's own spread of seed 2: both plants are the same six.
    from parapose import simulate
    from parapose.errors import ScenarioError
    from parapose.sim.scenario import Scenario

    base = '[robots]\nplant = "thesis"\n[trajectory]\nthesis = "thesis-nonlinear"\nduration_s = 0.3\n'
    given = Scenario.from_toml_string(
        base + f'[actuators]\nmodels = "{data_dir / "truth.toml"}"\nseed = 2\n', source="given"
    )
    spread = Scenario.from_toml_string(
        base + '[actuators]\nkind = "nonlinear"\nspread_percent = 3.0\nseed = 2\n', source="spread"
    )
    assert given.motor_kind == "nonlinear" and given.motor_models is not None
    a, b = simulate(given), simulate(spread)
    assert a.joint_angles is not None
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    with pytest.raises(ScenarioError, match="not both"):
        Scenario.from_toml_string(
            base + f'[actuators]\nmodels = "{data_dir / "truth.toml"}"\nspread_percent = 3.0\n', source="x"
        )
