"""``parapose robot export``: the MJCF simulated by MuJoCo and the URDF read by yourdfpy, both checked
against Parapose's own kinematics (docs/robot-export.md)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import yourdfpy

from parapose.cli.main import main
from parapose.errors import UnreachablePoseError
from parapose.robot.export import urdf_joint_positions
from parapose.robot.export_xml import export_robot
from parapose.robot.robot import Robot

TOLERANCE_M = 1e-6
"""The agreement asked of the exported models with Parapose's FK, m."""
RAMP_STEPS = 1000
"""MuJoCo steps (1 ms) over which the crank setpoints move to the next pose (a step would fling the
platform into another assembly mode)."""
MAX_SETTLE_STEPS = 20000
"""Most steps the constraint solver gets to come to rest (it needs about 1000 on the thesis robot)."""
OFFSETS = [
    np.zeros(6),
    np.array([0.010, -0.005, 0.008, 0.03, -0.02, 0.05]),
    np.array([-0.015, 0.012, -0.006, -0.04, 0.03, -0.08]),
]
"""Poses relative to home (m, rad)."""


def _mujoco(robot: Robot, gravity: bool = False) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(export_robot(robot, "mjcf"))
    if not gravity:
        model.opt.gravity[:] = 0.0
    return model, mujoco.MjData(model)


def _site(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    return np.array(data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)])


@pytest.mark.parametrize("name", ["thesis", "thesis-as-built"])
def test_the_mjcf_settles_on_the_pose_of_parapose_fk(name: str) -> None:
    robot = Robot.preset(name)
    model, data = _mujoco(robot)
    assert (model.nu, model.neq, model.njnt) == (6, 6, 13)  # 6 cranks, 6 couplers, the platform
    platform = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "platform")
    for offset in OFFSETS:
        theta = robot.ik(robot.home + offset)
        pose = robot.fk(theta)  # Parapose's FK of the actuated joints' angles
        start = data.ctrl.copy()
        for step in range(1, RAMP_STEPS + 1):
            data.ctrl[:] = start + (theta - start) * step / RAMP_STEPS
            mujoco.mj_step(model, data)
        for _ in range(MAX_SETTLE_STEPS):
            mujoco.mj_step(model, data)
            if np.abs(data.qvel).max() < 1e-9:
                break
        assert np.abs(data.qvel).max() < 1e-9  # at rest
        assert np.linalg.norm(data.xpos[platform] - pose[:3]) < TOLERANCE_M
        for leg, point in enumerate(robot.platform_points(pose), 1):
            assert np.linalg.norm(_site(model, data, f"platform_joint_{leg}") - point) < TOLERANCE_M
            assert np.linalg.norm(_site(model, data, f"coupler_{leg}_end") - point) < TOLERANCE_M
        cranks = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"crank_{leg}") for leg in range(1, 7)]
        np.testing.assert_allclose(data.qpos[model.jnt_qposadr[cranks]], theta, atol=1e-6)


def test_the_mjcf_simulates_under_gravity_with_its_loops_closed() -> None:
    robot = Robot.preset("thesis")
    model, data = _mujoco(robot, gravity=True)
    data.ctrl[:] = robot.ik(robot.home)
    for _ in range(2000):
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all()
    platform = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "platform")
    assert np.linalg.norm(data.xpos[platform] - robot.home[:3]) < 1e-3  # the crank servos hold it up
    for leg in range(1, 7):  # and the loops stay closed to a few µm
        gap = _site(model, data, f"coupler_{leg}_end") - _site(model, data, f"platform_joint_{leg}")
        assert np.linalg.norm(gap) < 1e-5


@pytest.mark.parametrize("name", ["thesis", "thesis-as-built"])
def test_the_urdf_tree_reaches_the_platform_joints_of_parapose(tmp_path: Path, name: str) -> None:
    robot = Robot.preset(name)
    path = tmp_path / "robot.urdf"
    path.write_text(export_robot(robot, "urdf"), encoding="utf-8")
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    types = [joint.type for joint in urdf.robot.joints]
    assert (types.count("revolute"), types.count("continuous"), types.count("floating")) == (6, 18, 1)
    for leg in range(6):
        limit = urdf.joint_map[f"crank_{leg + 1}"].limit
        np.testing.assert_allclose([limit.lower, limit.upper], robot.joint_limits[leg])
        marker = urdf.get_transform(f"platform_joint_{leg + 1}", "platform")[:3, 3]
        np.testing.assert_allclose(marker, robot.platform_joints[leg], atol=1e-12)
    for offset in OFFSETS:
        pose = robot.home + offset
        urdf.update_cfg(urdf_joint_positions(robot, pose))
        for leg, point in enumerate(robot.platform_points(pose), 1):
            end = urdf.get_transform(f"coupler_{leg}_end", "base")[:3, 3]
            assert np.linalg.norm(end - point) < TOLERANCE_M


def test_urdf_joint_positions_refuse_an_unreachable_pose() -> None:
    robot = Robot.preset("thesis")
    with pytest.raises(UnreachablePoseError):
        urdf_joint_positions(robot, robot.home + np.array([0, 0, 0.5, 0, 0, 0]))


def test_the_command_writes_a_file_or_prints_the_text(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "deep" / "thesis.xml"
    assert main(["robot", "export", "thesis", "--format", "mjcf", "--out", str(out)]) == 0
    assert mujoco.MjModel.from_xml_path(str(out)).nu == 6
    capsys.readouterr()
    assert main(["robot", "export", "thesis", "--format", "urdf"]) == 0
    text = capsys.readouterr().out
    assert text.startswith('<?xml version="1.0"?>\n<robot name="thesis">')
    assert "coupler_1_end = platform_joint_1" in text
    assert main(["robot", "export", "thesis", "--format", "sdf"]) == 2
    assert "invalid choice: 'sdf'" in capsys.readouterr().err
