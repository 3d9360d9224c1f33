"""``parapose robot export`` of a 6-UPS robot: prismatic struts between a universal joint (two
revolute joints) and a spherical one (the loop closure); the MJCF simulated by MuJoCo and the URDF
read by yourdfpy, both checked against Parapose's strut kinematics (docs/robot-export.md)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import yourdfpy

from parapose.cli.main import main
from parapose.robot.export import urdf_joint_positions
from parapose.robot.export_xml import export_robot
from parapose.robot.stewart import StewartRobot

TOLERANCE_M = 1e-6
"""The agreement asked of the exported models with Parapose's FK, m (as for the 6-RSS)."""
RAMP_STEPS = 1000
SETTLE_STEPS = 6000
OFFSETS = [
    np.zeros(6),
    np.array([0.030, -0.020, 0.040, 0.05, -0.03, 0.10]),
    np.array([-0.050, 0.040, -0.030, -0.06, 0.04, -0.12]),
]
"""Poses relative to home (m, rad), within the strokes and the 30 deg cones."""


def _site(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    return np.array(data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)])


@pytest.mark.parametrize("name", ["linuxcnc-hexapod", "linuxcnc-hexapod-as-built"])
def test_the_mjcf_settles_on_the_pose_of_parapose_fk(name: str) -> None:
    robot = StewartRobot.preset(name)
    model = mujoco.MjModel.from_xml_string(export_robot(robot, "mjcf"))
    model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    assert (model.nu, model.neq, model.njnt) == (6, 6, 19)  # 6 struts, 12 universal axes, the platform
    platform = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "platform")
    struts = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"strut_{leg}") for leg in range(1, 7)]
    data.ctrl[:] = robot.ik(robot.home)
    for offset in OFFSETS:
        pose = robot.home + offset
        readings = robot.ik(pose)
        start = data.ctrl.copy()
        for step in range(1, RAMP_STEPS + 1):
            data.ctrl[:] = start + (readings - start) * step / RAMP_STEPS
            mujoco.mj_step(model, data)
        for _ in range(SETTLE_STEPS):
            mujoco.mj_step(model, data)
        # qpos of a slide with ref = the home reading is the reading itself (docs/robot-export.md)
        np.testing.assert_allclose(data.qpos[model.jnt_qposadr[struts]], readings, atol=1e-6)
        # Parapose's FK of those readings is where MuJoCo's platform comes to rest
        fk = robot.fk(data.qpos[model.jnt_qposadr[struts]])
        assert np.linalg.norm(data.xpos[platform] - fk[:3]) < TOLERANCE_M
        for leg, point in enumerate(robot.platform_points(fk), 1):
            assert np.linalg.norm(_site(model, data, f"platform_joint_{leg}") - point) < TOLERANCE_M
            assert np.linalg.norm(_site(model, data, f"strut_{leg}_end") - point) < TOLERANCE_M


@pytest.mark.parametrize("name", ["linuxcnc-hexapod", "linuxcnc-hexapod-as-built"])
def test_the_urdf_tree_reaches_the_platform_joints_of_parapose(tmp_path: Path, name: str) -> None:
    robot = StewartRobot.preset(name)
    path = tmp_path / "robot.urdf"
    path.write_text(export_robot(robot, "urdf"), encoding="utf-8")
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    types = [joint.type for joint in urdf.robot.joints]
    assert (types.count("prismatic"), types.count("revolute"), types.count("floating")) == (6, 12, 1)
    for leg in range(6):
        limit = urdf.joint_map[f"strut_{leg + 1}"].limit
        np.testing.assert_allclose([limit.lower, limit.upper], robot.strokes[leg])
        cone = urdf.joint_map[f"strut_{leg + 1}_u1"].limit
        np.testing.assert_allclose(
            [cone.lower, cone.upper], [-robot.cone_limits[leg, 0], robot.cone_limits[leg, 0]]
        )
    for offset in OFFSETS:
        pose = robot.home + offset
        values = urdf_joint_positions(robot, pose)
        np.testing.assert_array_equal([values[f"strut_{leg}"] for leg in range(1, 7)], robot.ik(pose))
        urdf.update_cfg(values)
        for leg, point in enumerate(robot.platform_points(pose), 1):
            end = urdf.get_transform(f"strut_{leg}_end", "base")[:3, 3]
            assert np.linalg.norm(end - point) < TOLERANCE_M


def test_the_command_exports_a_stewart(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "hexapod.xml"
    assert main(["robot", "export", "linuxcnc-hexapod", "--format", "mjcf", "--out", str(out)]) == 0
    assert mujoco.MjModel.from_xml_path(str(out)).nu == 6
    capsys.readouterr()
    assert main(["robot", "export", "linuxcnc-hexapod", "--format", "urdf"]) == 0
    text = capsys.readouterr().out
    assert "strut_1_end = platform_joint_1" in text and "strut_i: the strut reading q_i (m)" in text
