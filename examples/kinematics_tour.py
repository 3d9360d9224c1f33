"""A short tour of the Parapose Python API: IK, FK, conditioning, errors, a trajectory, files.

Everything in the Python API is SI: poses ``(x, y, z, alpha, beta, gamma)`` in m and rad with
``R = Rz(gamma) Ry(beta) Rx(alpha)``, actuator angles in rad, times in s.

Run::

    python examples/kinematics_tour.py --out out/examples
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import parapose
from parapose.files.posecsv import read_pose_csv, write_pose_csv
from parapose.sim.plots import robot_figure, save_figure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/examples"), help="output directory")
    out = parser.parse_args().out
    out.mkdir(parents=True, exist_ok=True)

    # The built-in robot of the thesis; its home pose gives zero actuator angles.
    robot = parapose.Robot.preset("thesis")
    print(robot, "home pose (m, rad):", robot.home)
    print("IK at home (rad):", robot.ik(robot.home))

    # A tilted pose: IK in closed form, FK by verified Newton-Raphson, and back.
    pose = np.array([0.010, -0.005, 0.125, np.radians(2.0), np.radians(-3.0), np.radians(4.0)])
    theta = robot.ik(pose)
    print("theta (deg):", np.round(np.degrees(theta), 4))
    print("FK(IK(pose)) - pose:", robot.fk(theta) - pose)
    print(f"condition number {robot.condition_number(pose):.3f},", robot.singularity(pose))

    # Poses the robot cannot reach raise a typed error naming the legs.
    try:
        robot.ik([0.07, 0.0, 0.1185, 0.0, 0.0, 0.0])
    except parapose.UnreachablePoseError as error:
        print(f"{error.code}: legs {error.legs[0]}")

    # A whole trajectory: check it before anything moves, then IK and chained FK as one batch each.
    trajectory = parapose.thesis_trajectory("thesis-experiment", duration=5.0, rate_hz=200.0)
    print(robot.check_trajectory(trajectory.poses, trajectory.times, max_joint_speed=np.radians(90.0)))
    poses = robot.fk(robot.ik(trajectory.poses))
    print(f"round trip over {len(poses)} samples: max |error| {np.abs(poses - trajectory.poses).max():.1e}")

    # Files: a pose CSV (mm and deg, units in the header) and a drawing of the robot.
    csv_path = write_pose_csv(out / "thesis-experiment.csv", trajectory.poses, trajectory.times)
    times, read_back = read_pose_csv(csv_path)
    assert times is not None and np.allclose(read_back, trajectory.poses, rtol=0, atol=1e-15)
    figure_path = save_figure(robot_figure(robot, pose), out / "robot_tilted.png")
    print("wrote", csv_path, "and", figure_path)


if __name__ == "__main__":
    main()
