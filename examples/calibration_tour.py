"""Geometric calibration in Python: plan poses, measure a known truth, fit, validate, write the robot.

The nominal model is the thesis's "ruler" robot (``thesis-ruler``: L_AT 165 mm, L_BT 40 mm); the
truth is ``thesis-as-built`` (the C-Track's per-leg lengths) with potentiometer zero offsets of up
to 0.5 deg, seen by a tracker with 0.03 mm / 0.05 mrad noise in a frame that is not the base frame.
SI units throughout (m, rad). See docs/calibration.md.

Run::

    python examples/calibration_tour.py --out out/examples
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import parapose
from parapose import calibrate as cal
from parapose.calibrate.figures import pose_error_figure
from parapose.sim.plots import save_figure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/examples"), help="output directory")
    out = parser.parse_args().out
    out.mkdir(parents=True, exist_ok=True)

    ruler = parapose.Robot.preset("thesis-ruler")
    truth, offsets = cal.with_zero_offsets(parapose.Robot.preset("thesis-as-built"), 0.5, seed=0)
    print("truth zero offsets (deg):", np.round(np.degrees(offsets), 3))

    # 40 calibration poses and 20 held-out ones, chosen for the ruler model (greedy D-optimal).
    plan = cal.plan_poses(ruler, 40, seed=1, candidates=1000)
    held_out = cal.plan_poses(ruler, 20, seed=2, candidates=1000)
    print(f"plan: condition number {plan.identifiability.condition:.0f}, fixed {plan.identifiability.fixed}")

    # What the tracker would read: the truth driven to the plan's angles, a tracker 0.4 m away.
    # (The thesis's hand calibration reached 0.6 / 0.6 / 0.4 mm, table 5.5.)
    tracker = np.array([0.4, -0.2, 0.15, 0.0, 0.0, np.radians(90.0)])
    data = cal.synthesize(truth, plan.angles, noise_mm=0.03, tracker_pose=tracker, seed=1)
    check = cal.synthesize(truth, held_out.angles, noise_mm=0.03, tracker_pose=tracker, seed=2)

    result = cal.calibrate(ruler, data.angles, data.poses)
    validation = result.validate(check)
    for axis, before, after in zip("xyz", validation.before.max_abs, validation.after.max_abs, strict=False):
        print(f"max error {axis}: {before * 1e3:.3f} mm before, {after * 1e3:.4f} mm after calibration")
    print("tracker frame found (mm):", np.round(result.tracker_pose[:3] * 1e3, 3))

    (out / "calibrated.toml").write_text(result.to_toml())
    robot = parapose.Robot.from_toml(out / "calibrated.toml")  # a normal robot file
    print("calibrated L_AT (mm):", np.round(robot.coupler_lengths * 1e3, 3))
    save_figure(
        pose_error_figure(validation.before, validation.after, "held-out pose errors"),
        out / "calibration.png",
    )


if __name__ == "__main__":
    main()
