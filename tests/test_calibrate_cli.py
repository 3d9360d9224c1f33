"""``parapose calibrate``: plan, synthesize and fit through the command line, with --json."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import parapose
from parapose.cli.main import main

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 only
    import tomli as tomllib


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_synthesize_fit_with_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plan, validation_plan = tmp_path / "plan.csv", tmp_path / "validation-plan.csv"
    data, validation = tmp_path / "data.csv", tmp_path / "validation.csv"
    code, out, _ = _run(
        capsys, "calibrate", "plan", "--robot", "thesis-ruler", "--n", "36", "--candidates", "800",
        "--out", str(plan), "--json", "--figures", str(tmp_path / "figures"),
    )  # fmt: skip
    assert code == 0
    doc = json.loads(out)
    assert doc["poses"] == 36 and len(doc["plan"]) == 36
    assert "b[1].z" in doc["identifiability"]["fixed"] and doc["identifiability"]["condition"] > 1
    assert (tmp_path / "figures" / "singular_values.png").stat().st_size > 0
    assert (
        _run(capsys, "calibrate", "plan", "--n", "20", "--seed", "2", "--out", str(validation_plan))[0] == 0
    )
    for source, target, seed in ((plan, data, "1"), (validation_plan, validation, "2")):
        code, out, _ = _run(
            capsys, "calibrate", "synthesize", "--plan", str(source), "--truth", "thesis-as-built",
            "--noise-mm", "0.03", "--zero-offset-max-deg", "0.5", "--seed", seed,
            "--tracker-pose", "400", "-200", "150", "0", "0", "90", "--json", "--out", str(target),
        )  # fmt: skip
        assert code == 0
        synthetic = json.loads(out)
        assert synthetic["noise_mrad"] == pytest.approx(0.05) and synthetic["samples"] > 0
    out_toml = tmp_path / "calibrated.toml"
    code, out, err = _run(
        capsys, "calibrate", str(data), "--robot", "thesis-ruler", "--out", str(out_toml),
        "--validation", str(validation), "--figures", str(tmp_path / "figures"), "--json",
    )  # fmt: skip
    assert code == 0, err
    assert "iteration" in err  # progress on stderr, stdout is JSON only
    doc = json.loads(out)
    assert doc["converged"] and doc["samples"] == 36
    assert doc["validation"]["reference"] == "true"
    after, before = doc["validation"]["after"]["max_mm"], doc["validation"]["before"]["max_mm"]
    assert max(after) <= 0.05 and min(before) > 0.3
    assert doc["thesis_table_5_5_max_mm"] == [0.6, 0.6, 0.4]
    assert doc["tracker_pose"]["position_mm"] == pytest.approx([400, -200, 150], abs=1.0)
    robot = parapose.Robot.from_toml(out_toml)
    assert robot.name == "thesis-ruler-calibrated"
    truth = parapose.Robot.preset("thesis-as-built")
    assert np.abs(robot.coupler_lengths - truth.coupler_lengths).max() < 1e-3  # m: within 1 mm
    frames = tomllib.loads((tmp_path / "calibrated.frames.toml").read_text())
    assert frames["tracker_to_base"]["orientation_deg"][2] == pytest.approx(90.0, abs=0.5)
    assert (tmp_path / "figures" / "residuals.png").stat().st_size > 0
    # the same fit as text names the thesis beside the table
    code, out, _ = _run(
        capsys, "calibrate", "fit", str(data), "--robot", "thesis-ruler", "--out", str(out_toml),
        "--loss", "linear",
    )  # fmt: skip
    assert code == 0 and "thesis max (table 5.5)" in out and "fixed (unobservable)" in out


def test_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "angles-only.csv").write_text(
        "theta1_deg,theta2_deg,theta3_deg,theta4_deg,theta5_deg,theta6_deg\n0,0,0,0,0,0\n"
    )
    code, _, err = _run(
        capsys, "calibrate", str(tmp_path / "angles-only.csv"), "--out", str(tmp_path / "x.toml")
    )
    assert code == 1 and "missing pose column(s)" in err and "calibration data need" in err
    code, _, err = _run(capsys, "calibrate", "plan", "--n", "3", "--out", str(tmp_path / "p.csv"))
    assert code == 1 and "at least 10 poses" in err
    code, _, err = _run(capsys, "calibrate", "plan", "--out", str(tmp_path / "p.csv"))
    assert code == 2 and "--n" in err
    code, _, err = _run(
        capsys, "calibrate", "plan", "--n", "20", "--xy-mm", "0", "--angle-deg", "0", "--candidates", "100",
        "--out", str(tmp_path / "p.csv"),
    )  # fmt: skip
    assert code == 1 and "unobservable" in err
    assert _run(capsys, "calibrate", "--help")[0] == 0
