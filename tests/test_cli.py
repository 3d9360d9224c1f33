"""Tests of the ``parapose`` command line, in process (``main([...])``) and once as the installed script."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from parapose import Robot, StewartRobot, preset_names, thesis_trajectory
from parapose.cli.main import main
from parapose.files.posecsv import write_angle_csv, write_pose_csv
from parapose.robot.ups_file import ups_preset_names

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
HOME_MM_DEG = ["0", "0", "118.5", "0", "0", "0"]
TILTED_MM_DEG = [10.0, -5.0, 125.0, 2.0, -3.0, 4.0]
UNREACHABLE_MM_DEG = ["70", "0", "118.5", "0", "0", "0"]


def run(capsys: pytest.CaptureFixture[str], *argv: Any) -> tuple[int, str, str]:
    """Run the CLI in process: (exit code, stdout, stderr)."""
    code = main([str(arg) for arg in argv])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys: pytest.CaptureFixture[str], *argv: Any) -> tuple[int, Any, str]:
    """Run with --json: stdout must be exactly one JSON document."""
    code, out, err = run(capsys, *argv, "--json")
    return code, json.loads(out), err


def assert_one_line_error(err: str, *fragments: str) -> None:
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("parapose: error: "), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


def assert_png(path: Path) -> None:
    assert path.is_file(), path
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE), path
    assert len(data) > 20_000, (path, len(data))


def mm_deg_to_si(values: Any) -> np.ndarray:
    array = np.array(values, dtype=float)
    return np.concatenate([array[:3] * 1e-3, np.radians(array[3:])])


# --- help and usage ------------------------------------------------------------------------------

COMMANDS = [["robot", "list"], ["robot", "show"], ["ik"], ["fk"], ["workspace"], ["check"], ["demo"]]


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_help_explains_units_and_gives_an_example(
    capsys: pytest.CaptureFixture[str], command: list[str]
) -> None:
    code, out, err = run(capsys, *command, "--help")
    assert code == 0 and err == ""
    assert f"parapose {' '.join(command)}" in out
    assert "example" in out
    if command != ["robot", "list"]:
        assert "mm" in out and "deg" in out


def test_top_level_help_and_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "--help")
    assert code == 0
    for command in ("robot", "ik", "fk", "workspace", "check", "demo"):
        assert command in out
    code, out, _ = run(capsys, "--version")
    assert code == 0 and out.startswith("parapose ")


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        ([], "the following arguments are required: COMMAND"),
        (["nonsense"], "invalid choice: 'nonsense'"),
        (["ik", "--pose", "0", "0", "118.5", "0", "0"], "argument --pose: expected 6 arguments"),
        (["ik"], "one of the arguments --pose --poses-csv is required"),
        (["ik", "--pose", *HOME_MM_DEG, "--poses-csv", "x.csv"], "not allowed with argument"),
        (["ik", "--pose", "0", "0", "nan", "0", "0", "0"], "'nan' is not finite"),
        (["fk", "--angles", "1", "2", "x", "4", "5", "6"], "'x' is not a number"),
        (["workspace"], "the following arguments are required: --out"),
        (["robot", "show"], "the following arguments are required: ROBOT"),
    ],
)
def test_usage_errors_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], fragment: str
) -> None:
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert_one_line_error(err, fragment, "--help')")


def test_usage_error_found_by_a_command_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "check", "--trajectory", "t.csv", "--duration", "2")
    assert code == 2 and out == ""
    assert_one_line_error(err, "--duration and --rate-hz apply to thesis trajectories only")


# --- robot -----------------------------------------------------------------------------------------


def test_robot_list(capsys: pytest.CaptureFixture[str]) -> None:
    code, doc, _ = run_json(capsys, "robot", "list")
    assert code == 0
    assert [item["name"] for item in doc["presets"]] == preset_names() + ups_preset_names()
    assert {item["kind"] for item in doc["presets"]} == {"rss", "ups"}
    assert doc["presets"][0]["description"] == Robot.preset(preset_names()[0]).description
    code, out, _ = run(capsys, "robot", "list")
    assert code == 0 and "thesis" in out and "6-RSS" in out


def test_robot_show_of_a_stewart_platform(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    hexapod = StewartRobot.preset("linuxcnc-hexapod")
    code, doc, err = run_json(capsys, "robot", "show", "linuxcnc-hexapod")
    assert code == 0 and err == "" and doc["robot"]["kind"] == "ups"
    np.testing.assert_allclose(doc["at_pose"]["joints_mm"], hexapod.ik(hexapod.home) * 1e3, rtol=1e-15)
    path = tmp_path / "hexapod.toml"
    path.write_text(hexapod.to_toml(), encoding="utf-8")
    code, out, err = run(capsys, "robot", "show", str(path), "--pose", "0", "0", "508", "0", "0", "34.4")
    assert code == 1 and "platform_cone" in out and "past its cone limit 30.000 deg" in err


def test_robot_show_matches_the_api(capsys: pytest.CaptureFixture[str], thesis: Robot) -> None:
    code, doc, err = run_json(capsys, "robot", "show", "thesis")
    assert code == 0 and err == ""
    np.testing.assert_allclose(
        [leg["base_joint_mm"] for leg in doc["legs"]], thesis.base_joints * 1e3, rtol=1e-15
    )
    np.testing.assert_allclose(
        [leg["theta0_deg"] for leg in doc["legs"]], np.degrees(thesis.theta0), rtol=1e-15
    )
    np.testing.assert_allclose([leg["l_at_mm"] for leg in doc["legs"]], 163.7236, rtol=1e-15)
    assert [leg["joint_limits_deg"] for leg in doc["legs"]] == [[-90.0, 90.0]] * 6
    assert doc["home"]["position_mm"] == pytest.approx([0.0, 0.0, 118.5], rel=1e-15)
    assert doc["home"]["orientation_deg"] == [0.0, 0.0, 0.0]
    assert doc["platform_radius_mm"] == pytest.approx(thesis.platform_radius * 1e3, rel=1e-15)
    state = doc["at_pose"]
    np.testing.assert_allclose(state["angles_deg"], 0.0, atol=1e-8)
    assert state["condition_number"] == pytest.approx(thesis.condition_number(thesis.home), rel=1e-15)
    assert state["singularity"] == {"kind": "none", "serial_legs": []}
    assert state["leg_status"] == ["ok"] * 6 and doc["files"] == []


def test_robot_show_at_a_pose_draws_the_robot(
    capsys: pytest.CaptureFixture[str], thesis: Robot, tmp_path: Path
) -> None:
    code, out, err = run(
        capsys, "robot", "show", "thesis", "--pose", *TILTED_MM_DEG, "--out", tmp_path / "fig"
    )
    assert code == 0 and err == ""
    for text in ("geometry per leg", "L_AT (mm)", "163.7236", "at pose (10, -5, 125) mm, (2, -3, 4) deg"):
        assert text in out
    assert_png(tmp_path / "fig" / "robot.png")
    expected = np.degrees(thesis.ik(mm_deg_to_si(TILTED_MM_DEG)))
    code, doc, _ = run_json(capsys, "robot", "show", "thesis", "--pose", *TILTED_MM_DEG)
    np.testing.assert_allclose(doc["at_pose"]["angles_deg"], expected, rtol=1e-12)


def test_robot_show_from_a_robot_file(
    capsys: pytest.CaptureFixture[str], thesis: Robot, tmp_path: Path
) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(thesis.to_toml().replace('name = "thesis"', 'name = "mine"'), encoding="utf-8")
    code, doc, _ = run_json(capsys, "robot", "show", path)
    assert code == 0 and doc["robot"]["name"] == "mine" and doc["robot"]["source"] == str(path)
    code, doc, _ = run_json(capsys, "ik", "--robot", path, "--pose", *HOME_MM_DEG)
    assert code == 0 and doc["robot"] == "mine"


def test_robot_show_at_an_unreachable_pose(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, doc, err = run_json(
        capsys, "robot", "show", "thesis", "--pose", *UNREACHABLE_MM_DEG, "--out", tmp_path
    )
    assert code == 1
    assert doc["at_pose"]["reachable"] is False and doc["at_pose"]["condition_number"] is None
    assert doc["at_pose"]["leg_status"] == [
        "ok",
        "unreachable",
        "unreachable",
        "unreachable",
        "unreachable",
        "ok",
    ]
    assert_one_line_error(err, "leg 2 cannot reach it")
    assert not (tmp_path / "robot.png").exists()


# --- errors about the robot --------------------------------------------------------------------------


def test_unknown_robot(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "ik", "--robot", "thesiss", "--pose", *HOME_MM_DEG, "--json")
    assert code == 1 and out == ""
    assert_one_line_error(err, "unknown robot 'thesiss'", "did you mean 'thesis'?")
    code, _, err = run(capsys, "robot", "show", "missing.toml")
    assert code == 1
    assert_one_line_error(err, "missing.toml: robot file not found")


def test_malformed_robot_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[robot\nname = 'x'\n", encoding="utf-8")
    code, out, err = run(capsys, "robot", "show", path)
    assert code == 1 and out == ""
    assert_one_line_error(err, str(path))
    path.write_text('[robot]\nname = "x"\n', encoding="utf-8")
    code, _, err = run(capsys, "ik", "--robot", path, "--pose", *HOME_MM_DEG)
    assert code == 1
    assert_one_line_error(err, str(path), "missing")


# --- ik and fk -------------------------------------------------------------------------------------


def test_ik_at_home_is_zero(capsys: pytest.CaptureFixture[str], thesis: Robot) -> None:
    code, doc, err = run_json(capsys, "ik", "--pose", *HOME_MM_DEG)
    assert code == 0 and err == ""
    (sample,) = doc["samples"]
    np.testing.assert_allclose(sample["angles_deg"], 0.0, atol=1e-8)
    np.testing.assert_allclose(sample["margins"], thesis.ik_details(thesis.home).margins[0], rtol=1e-15)
    assert sample["reachable"] is True and doc["unreachable_rows"] == 0
    code, out, _ = run(capsys, "ik", "--pose", *HOME_MM_DEG)
    assert code == 0 and "theta1 (deg)" in out and "ok" in out


def test_ik_then_fk_round_trips(capsys: pytest.CaptureFixture[str], thesis: Robot) -> None:
    _, ik_doc, _ = run_json(capsys, "ik", "--pose", *TILTED_MM_DEG)
    angles_deg = ik_doc["samples"][0]["angles_deg"]
    np.testing.assert_allclose(angles_deg, np.degrees(thesis.ik(mm_deg_to_si(TILTED_MM_DEG))), rtol=1e-14)
    code, fk_doc, _ = run_json(capsys, "fk", "--angles", *(repr(a) for a in angles_deg))
    assert code == 0
    (sample,) = fk_doc["samples"]
    assert sample["status"] == "converged" and sample["iterations"] >= 1
    np.testing.assert_allclose(sample["position_mm"], TILTED_MM_DEG[:3], rtol=0, atol=1e-9)
    np.testing.assert_allclose(sample["orientation_deg"], TILTED_MM_DEG[3:], rtol=0, atol=1e-9)
    code, guessed, _ = run_json(capsys, "fk", "--angles", *angles_deg, "--guess", *TILTED_MM_DEG)
    assert code == 0 and guessed["samples"][0]["iterations"] <= sample["iterations"]


def test_unreachable_pose_exits_1_naming_the_legs(capsys: pytest.CaptureFixture[str]) -> None:
    code, doc, err = run_json(capsys, "ik", "--pose", *UNREACHABLE_MM_DEG)
    assert code == 1
    assert doc["samples"][0]["reachable"] is False and doc["samples"][0]["angles_deg"] == [None] * 6
    assert_one_line_error(err, "the pose", "leg 2 unreachable", "leg 5 unreachable")
    assert "leg 1" not in err and "leg 6" not in err


def test_pose_outside_the_joint_limits_names_the_angle(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "ik", "--pose", "0", "0", "118.5", "0", "0", "69")
    assert code == 1
    assert_one_line_error(err, "outside [-90, 90] deg")


def test_ik_and_fk_of_csv_files(capsys: pytest.CaptureFixture[str], thesis: Robot, tmp_path: Path) -> None:
    trajectory = thesis_trajectory("thesis-experiment", duration=0.5, rate_hz=50)
    poses = trajectory.poses.copy()
    poses[3, 0] = 0.07  # unreachable row 4
    write_pose_csv(tmp_path / "poses.csv", poses, trajectory.times)
    code, doc, err = run_json(
        capsys, "ik", "--poses-csv", tmp_path / "poses.csv", "--out", tmp_path / "angles.csv"
    )
    assert code == 1
    assert_one_line_error(err, "1 of 26 poses, first at row 4", "leg 2 unreachable")
    assert doc["rows"] == 26 and doc["unreachable_rows"] == 1
    assert [sample["reachable"] for sample in doc["samples"]] == [row != 3 for row in range(26)]
    assert doc["samples"][3]["t_s"] == pytest.approx(0.06)
    expected = np.degrees(thesis.ik(trajectory.poses))
    written = np.genfromtxt(tmp_path / "angles.csv", delimiter=",", names=True)
    assert written.dtype.names == ("t_s", *(f"theta{leg}_deg" for leg in range(1, 7)), "reachable")
    np.testing.assert_array_equal(written["reachable"], [row != 3 for row in range(26)])
    assert np.isnan(written["theta2_deg"][3])
    # The CSV carries 15 significant digits, so IK of the poses read back agrees to ~1e-14.
    np.testing.assert_allclose(written["theta1_deg"][:3], expected[:3, 0], rtol=1e-12)

    # The reachable rows round-trip through fk as a trajectory.
    write_angle_csv(tmp_path / "good.csv", np.radians(expected), trajectory.times)
    code, doc, err = run_json(
        capsys, "fk", "--angles-csv", tmp_path / "good.csv", "--out", tmp_path / "fk.csv"
    )
    assert code == 0 and err == ""
    assert doc["failed_rows"] == 0 and doc["iterations_max"] <= 10
    got = np.array([sample["position_mm"] + sample["orientation_deg"] for sample in doc["samples"]])
    np.testing.assert_allclose(got[:, :3], trajectory.poses[:, :3] * 1e3, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got[:, 3:], np.degrees(trajectory.poses[:, 3:]), rtol=0, atol=1e-9)
    assert (tmp_path / "fk.csv").read_text().splitlines()[0].endswith(",iterations,converged")

    # A file with a NaN angle is refused with its line number.
    code, _, err = run(capsys, "fk", "--angles-csv", tmp_path / "angles.csv")
    assert code == 1
    assert_one_line_error(err, "angles.csv, line 5: column theta1: 'nan' is not finite")


def test_fk_failure_exits_1(capsys: pytest.CaptureFixture[str]) -> None:
    code, doc, err = run_json(capsys, "fk", "--angles", *["89"] * 6)
    assert code == 1
    assert doc["samples"][0]["status"] != "converged" and doc["samples"][0]["position_mm"] == [None] * 3
    assert_one_line_error(err, "forward kinematics failed for the angle set", "--guess")


@pytest.mark.parametrize(("angle", "shown"), [("370", "370 deg"), ("170", "170 deg"), ("-90.5", "-90.5 deg")])
def test_fk_refuses_angles_outside_the_joint_limits(
    capsys: pytest.CaptureFixture[str], angle: str, shown: str
) -> None:
    code, out, err = run(capsys, "fk", "--angles", "10", "-5", "0", angle, "5", "-10")
    assert code == 1 and out == ""
    assert_one_line_error(err, f"theta: leg 4: {shown} is outside its joint limits [-90, 90] deg")


def test_huge_finite_values_are_out_of_range_not_nan(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "ik", "--pose", "0", "0", "1e300", "0", "0", "0")
    assert code == 1
    assert_one_line_error(err, "component 2 (0-based) is 1e+297, out of range")
    assert "NaN" not in err and "non finite" not in err


def test_bad_csv_names_the_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(
        "# poses\nx_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,0,118.5,0,0,0\n0,zero,118.5,0,0,0\n"
    )
    code, out, err = run(capsys, "ik", "--poses-csv", path)
    assert code == 1 and out == ""
    assert_one_line_error(err, f"{path}, line 4: column y: 'zero' is not a number")


# --- workspace ------------------------------------------------------------------------------------

SMALL_GRID = ["--range-mm", "-30", "30", "-30", "30", "--resolution-mm", "5"]


def test_workspace_writes_figures_and_summary(
    capsys: pytest.CaptureFixture[str], thesis: Robot, tmp_path: Path
) -> None:
    argv = ["workspace", "--out", tmp_path, "--z-mm", "110", "118.5", "--orientation-deg", "0", "0", "5"]
    code, doc, err = run_json(capsys, *argv, *SMALL_GRID, "--max-condition", "4")
    assert code == 0 and err == ""
    expected = thesis.workspace(
        x_range=(-0.03, 0.03),
        y_range=(-0.03, 0.03),
        resolution=0.005,
        z_values=[0.110, 0.1185],
        orientation=np.radians([0, 0, 5]),
        max_condition=4.0,
    ).summary()
    assert doc["slices"] == json.loads(json.dumps(expected["slices"]))
    assert doc["max_condition"] == 4.0 and doc["slices"][0]["feasible_area_mm2"] > 0
    assert json.loads((tmp_path / "workspace.json").read_text()) == json.loads(json.dumps(expected))
    for name in ("workspace_slices.png", "workspace_conditioning.png"):
        assert_png(tmp_path / name)
    assert sorted(Path(path).name for path in doc["files"]) == [
        "workspace.json",
        "workspace_conditioning.png",
        "workspace_slices.png",
    ]


def test_workspace_text_and_a_conditioning_map_away_from_the_listed_heights(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, out, _ = run(capsys, "workspace", "--out", tmp_path, "--z-mm", "130", *SMALL_GRID)
    assert code == 0
    assert "feasible area (mm²)" in out and "130" in out and f"wrote {tmp_path / 'workspace.json'}" in out
    assert_png(tmp_path / "workspace_conditioning.png")


def test_workspace_with_bad_grid(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run(capsys, "workspace", "--out", tmp_path, "--range-mm", "10", "-10", "-10", "10")
    assert code == 1
    assert_one_line_error(err, "x_range")


# --- check -------------------------------------------------------------------------------------------


def test_check_a_thesis_trajectory(capsys: pytest.CaptureFixture[str], thesis: Robot) -> None:
    code, doc, err = run_json(
        capsys, "check", "--trajectory", "thesis-fk", "--duration", "2", "--rate-hz", "200"
    )
    assert code == 0 and err == ""
    trajectory = thesis_trajectory("thesis-fk", duration=2.0, rate_hz=200.0)
    report = thesis.check_trajectory(trajectory.poses, trajectory.times)
    assert doc["feasible"] is True and doc["samples"] == 401 and doc["first_failure"] is None
    assert doc["worst_margin"] == pytest.approx(report.worst_margin, rel=1e-15)
    assert doc["worst_condition"] == pytest.approx(report.worst_condition, rel=1e-15)
    assert doc["max_joint_speed_deg_s"] == pytest.approx(np.degrees(report.max_joint_speed), rel=1e-15)
    expected_theta = np.abs(np.degrees(thesis.ik(trajectory.poses))).max()
    assert doc["max_abs_theta_deg"] == pytest.approx(expected_theta, rel=1e-15)
    code, out, _ = run(capsys, "check", "--trajectory", "thesis-fk", "--duration", "2", "--rate-hz", "200")
    assert code == 0 and "feasible" in out and "max joint speed (deg/s)" in out


def test_check_an_infeasible_csv_trajectory(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    times = np.array([0.0, 0.1, 0.2, 0.3])
    poses = np.tile([0.0, 0.0, 0.1185, 0.0, 0.0, 0.0], (4, 1))
    poses[2, 0] = 0.07
    write_pose_csv(tmp_path / "t.csv", poses, times)
    code, doc, err = run_json(capsys, "check", "--trajectory", tmp_path / "t.csv")
    assert code == 1
    assert doc["feasible"] is False and doc["failing_samples"] == 1
    assert doc["first_failure"]["sample"] == 2 and doc["first_failure"]["reason"] == "unreachable"
    assert_one_line_error(err, "not feasible", "sample 2 (t = 0.2000 s), leg 2")


def test_check_joint_speed_limit_in_deg_per_s(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["check", "--trajectory", "thesis-experiment", "--duration", "1", "--max-joint-speed-deg-s", "5"]
    code, doc, err = run_json(capsys, *argv)
    assert code == 1 and doc["first_failure"]["reason"] == "joint_speed"
    assert_one_line_error(err, "faster than max_joint_speed", "deg/s")
    code, doc, _ = run_json(capsys, *argv[:-1], "100")
    assert code == 0 and doc["max_joint_speed_deg_s"] < 100


def test_check_refuses_unknown_trajectories_and_untimed_files(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, _, err = run(capsys, "check", "--trajectory", "thesis-lineer")
    assert code == 1
    assert_one_line_error(err, "unknown trajectory 'thesis-lineer'", "thesis-linear")
    write_pose_csv(tmp_path / "untimed.csv", np.tile([0.0, 0.0, 0.1185, 0.0, 0.0, 0.0], (2, 1)))
    code, _, err = run(capsys, "check", "--trajectory", tmp_path / "untimed.csv")
    assert code == 1
    assert_one_line_error(err, "no t_s column")


# --- demo --------------------------------------------------------------------------------------------


def test_demo(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, err = run(capsys, "demo", "--only", "twin", "--out", tmp_path)
    assert code == 0 and err == ""
    summary = json.loads((tmp_path / "summary.json").read_text())
    names = ["thesis-fk", "thesis-linear", "thesis-nonlinear", "thesis-experiment"]
    assert list(summary["trajectories"]) == names and summary["passed"] is True
    for name, result in summary["trajectories"].items():
        assert result["feasibility"]["feasible"] is True
        assert result["feasibility"]["samples"] == (20001 if name == "thesis-experiment" else 10001)
        assert result["feasibility"]["max_abs_theta_deg"] <= 64.0
        assert result["round_trip"]["max_position_error_m"] <= 1e-9
        assert result["round_trip"]["max_angle_error_rad"] <= 1e-9
        assert 0 < result["round_trip"]["ik_us_per_pose"] < 1e4
        assert_png(tmp_path / f"roundtrip_{name}.png")
        assert name in out
    for name in ("robot.png", "workspace_slices.png", "workspace_conditioning.png"):
        assert_png(tmp_path / name)
    assert sorted(Path(path).name for path in summary["files"]) == sorted(
        [f"roundtrip_{name}.png" for name in names]
        + [
            "robot.png",
            "workspace_slices.png",
            "workspace_conditioning.png",
            "workspace.json",
            "index.html",
            "summary.json",
        ]
    )
    assert out.startswith(f"report: {tmp_path / 'index.html'}\n")
    index = (tmp_path / "index.html").read_text(encoding="utf-8")
    assert 'href="simulation/report.html"' in index and 'href="simulation/thesis-ga-pid/report.html"' in index
    assert "measured now on this machine" in out
    assert out.rstrip().endswith(str(tmp_path / "summary.json"))


def test_demo_robot_part_runs_the_experiment_on_the_emulator_processes(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, out, _ = run(capsys, "demo", "--only", "robot", "--duration", "2", "--json", "--out", tmp_path)
    data = json.loads(out)
    experiment = data["experiment"]
    # Two seconds are too short for the bounds (the steady-state window is the last 0.5 s of a
    # transient): the exit code says so, and says only that.
    assert code == (0 if data["passed"] else 1)
    assert [run["controller"] for run in experiment["runs"]] == ["open-loop", "thesis-pi", "parapose-cascade"]
    for run_data in experiment["runs"]:
        # A run ends at its end, or (a host that takes the vCPUs away for 20 ms: steal) in a
        # controlled stop on missed replies; never otherwise.
        assert run_data["stop"]["name"] in ("finished", "actuator_missed_reply"), run_data["stop"]
        assert run_data["tracker"]["kind"] == "serial" and run_data["tracker"]["rejected_frames"] == 0
        if not run_data["stop"]["finished"]:
            continue
        assert run_data["tracker"]["frames"] > 40 and run_data["tracker_to_command"]["samples"] > 40
        metrics = run_data["metrics"]
        for against in ("metrics", "metrics_measured", "metrics_tracker"):
            assert all(math.isfinite(metrics[against][axis]["nitae"]) for axis in ("x", "y", "z"))
        folder = Path(run_data["out_dir"])
        for name in ("run.mcap", "report.json", "metrics.json", "truth.csv", "tracking.png", "error.png"):
            assert (folder / name).is_file(), name
    assert [ref["controller"] for ref in experiment["reference"]] == ["open-loop", "thesis-pi"]


# --- the installed script -------------------------------------------------------------------------


def test_installed_console_script_exit_codes_without_traceback() -> None:
    script = Path(sys.executable).with_name("parapose")
    unreachable = subprocess.run(
        [script, "ik", "--pose", *UNREACHABLE_MM_DEG], capture_output=True, text=True, timeout=60, check=False
    )
    assert unreachable.returncode == 1
    assert_one_line_error(unreachable.stderr, "leg 2 unreachable")
    usage = subprocess.run(
        [script, "ik", "--pose", "1", "2"], capture_output=True, text=True, timeout=60, check=False
    )
    assert usage.returncode == 2
    assert_one_line_error(usage.stderr, "expected 6 arguments")


@pytest.mark.parametrize(
    ("args", "suggested"),
    [
        (["simulat"], "simulate"),
        (["runlogg", "x"], "runlog"),
        (["robot", "shw", "thesis"], "show"),
        (["simulate", "thesis-linear", "--duraton", "3"], "--duration"),
        (["simulate", "thesis-linar"], "thesis-linear"),
        (["simulate", "thesis-linear", "--controller", "thesis-gapid"], "thesis-ga-pid"),
        (["ik", "--robot", "thesys", "--pose", "0", "0", "118.5", "0", "0", "0"], "thesis"),
    ],
)
def test_a_typo_gets_the_nearest_command_option_or_preset(
    capsys: pytest.CaptureFixture[str], args: list[str], suggested: str
) -> None:
    code, _, err = run(capsys, *args)
    assert code in (1, 2)
    assert_one_line_error(err, f"did you mean '{suggested}'?")


def test_no_suggestion_when_nothing_is_close(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "xyzzy")
    assert code == 2 and "did you mean" not in err
