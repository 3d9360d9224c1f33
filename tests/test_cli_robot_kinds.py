"""The robot commands on both kinds through the CLI: ``robot show|list``, ``workspace``, ``check``,
``ik``, ``fk`` of a 6-UPS robot (joint values in mm, units in the headers) beside the 6-RSS, and the
bad robot files and trajectories refused naming the leg, the sample and the limit."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
import tomllib

from parapose import Robot, StewartRobot
from parapose.files.posecsv import read_strut_csv, write_pose_csv, write_strut_csv
from test_cli import assert_one_line_error, run, run_json

HEXAPOD = "linuxcnc-hexapod"


@pytest.fixture(scope="module")
def hexapod() -> StewartRobot:
    return StewartRobot.preset(HEXAPOD)


def _robot_file(tmp_path: Path, change: Callable[[dict[str, Any]], object], preset: str = HEXAPOD) -> Path:
    """The preset's robot file with ``change`` applied, written to ``tmp_path``."""
    robot = StewartRobot.preset(preset) if preset == HEXAPOD else Robot.preset(preset)
    doc = tomllib.loads(robot.to_toml())
    change(doc)
    path = tmp_path / "robot.toml"
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return path


# --- bad robot files, before anything moves ------------------------------------------------------


def test_a_file_mixing_kinds_is_refused_naming_the_leg_and_key(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    crank_in_strut_file = _robot_file(tmp_path, lambda doc: doc["legs"][2].update(l_at_mm=160.0))
    for command in (["robot", "show", crank_in_strut_file], ["ik", "--robot", crank_in_strut_file, "--pose"]):
        argv = command + (["0", "0", "508", "0", "0", "0"] if command[0] == "ik" else [])
        code, out, err = run(capsys, *argv)
        assert code != 0 and out == ""
        assert_one_line_error(err, "legs[2] (leg 3)", "'l_at_mm'", 'kind = "rss"')
    strut_in_crank_file = _robot_file(
        tmp_path, lambda doc: doc["legs"][4].update(stroke_mm=[600, 900]), preset="thesis"
    )
    code, _, err = run(capsys, "workspace", "--robot", strut_in_crank_file, "--out", tmp_path / "ws")
    assert code != 0
    assert_one_line_error(err, "legs[4] (leg 5)", "'stroke_mm'", 'kind = "ups"')


@pytest.mark.parametrize(
    ("change", "fragments"),
    [
        (
            lambda doc: doc["legs"][3].update(stroke_mm=[605.56, 705.56]),
            ("legs[3].stroke_mm (leg 4)", "the home pose needs a joint value of 755.5"),
        ),
        (
            lambda doc: doc["legs"].__setitem__(4, doc["legs"][1]),
            ("leg 5 has the same base joint and platform joint as leg 2",),
        ),
        (
            lambda doc: [
                leg.update(
                    platform_joint_mm=[0.0, 0.0, 0.0], base_joint_mm=[*leg["base_joint_mm"][:2], index]
                )
                for index, leg in enumerate(doc["legs"])
            ],
            ("home",),
        ),
    ],
    ids=["struts_cannot_reach_home", "repeated_leg", "singular_home"],
)
def test_bad_geometry_is_refused_by_every_command(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, change: Any, fragments: tuple[str, ...]
) -> None:
    path = _robot_file(tmp_path, change)
    for argv in (
        ["robot", "show", path],
        ["check", "--robot", path, "--trajectory", "thesis-fk"],
        ["fk", "--robot", path, "--struts-mm", *["755.56"] * 6],
    ):
        code, out, err = run(capsys, *argv)
        assert code != 0 and out == "", argv
        assert_one_line_error(err, *fragments)


# --- show and list -------------------------------------------------------------------------------


def test_show_gives_each_kind_its_columns_with_units(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "robot", "show", HEXAPOD)
    assert code == 0
    assert "strut (mm)" in out and "base cone (deg)" in out and "stroke (mm)" in out
    assert "ups (joint values in mm)" in out and "theta" not in out
    code, out, _ = run(capsys, "robot", "show", "thesis")
    assert code == 0 and "theta (deg)" in out and "rss (joint values in deg)" in out and "strut" not in out
    code, doc, _ = run_json(capsys, "robot", "show", HEXAPOD)
    assert doc["robot"]["kind"] == "ups"
    assert doc["at_pose"]["margins"] == pytest.approx([1.0] * 6, abs=1e-4)


def test_show_of_a_stewart_file_of_any_name(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, hexapod: StewartRobot
) -> None:
    path = tmp_path / "my-hexapod.toml"
    path.write_text(hexapod.to_toml(), encoding="utf-8")
    code, doc, _ = run_json(capsys, "robot", "show", path)
    assert code == 0 and doc["robot"]["kind"] == "ups" and doc["robot"]["source"] == str(path)


# --- ik and fk -----------------------------------------------------------------------------------


def test_ik_of_a_stewart_gives_struts_in_mm(
    capsys: pytest.CaptureFixture[str], hexapod: StewartRobot, tmp_path: Path
) -> None:
    pose_mm_deg = [5.0, -10.0, 520.0, 1.0, -2.0, 3.0]
    pose = np.array([*np.array(pose_mm_deg[:3]) / 1e3, *np.radians(pose_mm_deg[3:])])
    code, doc, err = run_json(capsys, "ik", "--robot", HEXAPOD, "--pose", *pose_mm_deg)
    assert code == 0 and err == "" and doc["joint_unit"] == "mm"
    (sample,) = doc["samples"]
    np.testing.assert_allclose(sample["joints_mm"], hexapod.ik(pose) * 1e3, rtol=1e-15)
    assert sample["leg_status"] == ["ok"] * 6
    code, out, _ = run(capsys, "ik", "--robot", HEXAPOD, "--pose", *pose_mm_deg)
    assert "q1 (mm)" in out and "q6 (mm)" in out and "theta" not in out
    poses_csv, struts_csv = tmp_path / "poses.csv", tmp_path / "struts.csv"
    write_pose_csv(poses_csv, np.vstack([hexapod.home, pose]))
    code, _, _ = run(capsys, "ik", "--robot", HEXAPOD, "--poses-csv", poses_csv, "--out", struts_csv)
    assert code == 0 and struts_csv.read_text().startswith("q1_mm,")
    _, struts = read_strut_csv(struts_csv)
    np.testing.assert_allclose(struts, hexapod.ik(np.vstack([hexapod.home, pose])), rtol=1e-14)


def test_ik_names_the_leg_and_the_limit(capsys: pytest.CaptureFixture[str]) -> None:
    code, doc, _ = run_json(capsys, "ik", "--robot", HEXAPOD, "--pose", 0, 0, 508, 0, 0, 40)
    assert code == 1 and doc["unreachable_rows"] == 1
    assert doc["samples"][0]["leg_status"][:2] == ["platform_cone", "outside_stroke"]
    code, _, err = run(capsys, "ik", "--robot", HEXAPOD, "--pose", 0, 0, 508, 0, 0, 40)
    assert_one_line_error(
        err,
        "leg 1 platform joint tilted 37.342 deg, past its cone limit 30 deg",
        "leg 2 needs a strut of 911.985 mm, outside its stroke [605.56, 905.56] mm",
    )


def test_fk_of_struts_inverts_ik(
    capsys: pytest.CaptureFixture[str], hexapod: StewartRobot, tmp_path: Path
) -> None:
    poses = hexapod.home + np.array([[0.0] * 6, [0.01, -0.02, 0.03, 0.02, -0.01, 0.05]])
    struts = hexapod.ik(poses)
    code, doc, _ = run_json(capsys, "fk", "--robot", HEXAPOD, "--struts-mm", *(struts[1] * 1e3))
    assert code == 0 and doc["samples"][0]["status"] == "converged"
    (sample,) = doc["samples"]
    np.testing.assert_allclose(sample["position_mm"], poses[1, :3] * 1e3, atol=1e-6)
    np.testing.assert_allclose(sample["orientation_deg"], np.degrees(poses[1, 3:]), atol=1e-8)
    path = tmp_path / "struts.csv"
    write_strut_csv(path, struts, times_s=[0.0, 0.1])
    code, doc, _ = run_json(capsys, "fk", "--robot", HEXAPOD, "--struts-csv", path)
    assert code == 0 and doc["failed_rows"] == 0 and doc["samples"][1]["t_s"] == 0.1
    assert doc["samples"][1]["joints_mm"] == pytest.approx(struts[1] * 1e3, rel=1e-14)


def test_fk_refuses_a_reading_past_the_stroke_and_the_other_kinds_options(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, err = run(capsys, "fk", "--robot", HEXAPOD, "--struts-mm", 960, 760, 750, 750, 755, 755)
    assert code == 1 and out == ""
    assert_one_line_error(err, "row 1, leg 1: 960.000 mm is outside its stroke [605.56, 905.56] mm")
    code, _, err = run(capsys, "fk", "--robot", HEXAPOD, "--angles", 1, 2, 3, 4, 5, 6)
    assert code == 2
    assert_one_line_error(err, "has struts (6-UPS): give --struts-mm")
    code, _, err = run(capsys, "fk", "--struts-mm", *["755"] * 6)
    assert code == 2
    assert_one_line_error(err, "has cranks (6-RSS): give --angles")


# --- check and workspace -------------------------------------------------------------------------


def _rising(hexapod: StewartRobot, tmp_path: Path, rise_m: float, yaw_rad: float = 0.0) -> Path:
    """A 2 s pose CSV that lifts the platform ``rise_m`` and turns it ``yaw_rad`` from home."""
    times = np.arange(0.0, 2.0, 0.01)
    poses = np.tile(hexapod.home, (times.size, 1))
    poses[:, 2] += rise_m * times / times[-1]
    poses[:, 5] += yaw_rad * times / times[-1]
    path = tmp_path / "trajectory.csv"
    write_pose_csv(path, poses, times_s=times)
    return path


def test_check_names_the_sample_the_leg_and_the_stroke(
    capsys: pytest.CaptureFixture[str], hexapod: StewartRobot, tmp_path: Path
) -> None:
    path = _rising(hexapod, tmp_path, 0.4)
    code, doc, _ = run_json(capsys, "check", "--robot", HEXAPOD, "--trajectory", path)
    assert code == 1 and doc["kind"] == "ups" and not doc["feasible"]
    first = doc["first_failure"]
    assert (first["reason"], first["leg"]) == ("outside_stroke", 1)
    assert first["limit"] == pytest.approx(0.90556, rel=1e-12)
    # The first failing sample is the first where a strut of the NumPy closed form |p + R a - B|
    # passes the stroke end (the preset has no strut offsets and no rotation here).
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    tips = table[:, None, 1:4] / 1e3 + hexapod.platform_joints[None, :, :]
    lengths = np.linalg.norm(tips - hexapod.base_joints[None, :, :], axis=2)
    assert first["sample"] == int(np.flatnonzero((lengths > hexapod.strokes[:, 1]).any(axis=1))[0])
    code, _, err = run(capsys, "check", "--robot", HEXAPOD, "--trajectory", path)
    assert_one_line_error(err, f"sample {first['sample']}, leg 1", "past its stroke end 905.560 mm")


def test_check_names_the_cone_limit_and_a_feasible_trajectory_passes(
    capsys: pytest.CaptureFixture[str], hexapod: StewartRobot, tmp_path: Path
) -> None:
    code, doc, _ = run_json(
        capsys, "check", "--robot", HEXAPOD, "--trajectory", _rising(hexapod, tmp_path, 0.0, 0.7)
    )
    assert code == 1 and doc["first_failure"]["reason"] in ("base_cone", "platform_cone")
    assert doc["first_failure"]["limit"] == pytest.approx(np.radians(30.0), rel=1e-12)
    code, doc, err = run_json(
        capsys,
        "check",
        "--robot",
        HEXAPOD,
        "--trajectory",
        _rising(hexapod, tmp_path, 0.05),
        "--max-joint-speed-mm-s",
        100,
    )
    assert code == 0 and err == "" and doc["feasible"]
    # The rise is 50 mm in 1.99 s; a strut leaning off the vertical by acos(z / |strut|) lengthens slower.
    table = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1)
    tips = table[:, None, 1:4] / 1e3 + hexapod.platform_joints[None, :, :]
    lengths_mm = np.linalg.norm(tips - hexapod.base_joints[None, :, :], axis=2) * 1e3
    speeds = np.abs(np.diff(lengths_mm, axis=0)) / np.diff(table[:, 0])[:, None]
    assert doc["max_joint_speed_mm_s"] == pytest.approx(speeds.max(), rel=1e-3)
    code, _, err = run(
        capsys, "check", "--robot", HEXAPOD, "--trajectory", "thesis-fk", "--max-joint-speed-deg-s", 5
    )
    assert code == 2
    assert_one_line_error(err, "give --max-joint-speed-mm-s")


def test_workspace_of_a_stewart(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "ws"
    code, doc, err = run_json(
        capsys,
        "workspace",
        "--robot",
        HEXAPOD,
        "--out",
        out,
        "--range-mm",
        -300,
        300,
        -300,
        300,
        "--resolution-mm",
        20,
        "--z-mm",
        508,
    )
    assert code == 0 and err == ""
    (piece,) = doc["slices"]
    assert 0 < piece["feasible_area_mm2"] < 600 * 600
    assert piece["best_condition"] == pytest.approx(1.623, abs=1e-3)
    assert json.loads((out / "workspace.json").read_text())["slices"][0]["z_mm"] == 508
    assert (out / "workspace_slices.png").is_file()
