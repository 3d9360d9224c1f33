"""Calibration benchmark: the IK closure residual against the FK residual, and one whole calibration.

Run ``python benches/bench_calibrate.py [--quick] [--json PATH]``. Nominal ``thesis-ruler``, truth
``thesis-as-built`` with 0.5 deg zero offsets, a 60-pose D-optimal plan, 0.03 mm tracker noise,
in one process:

1. One residual evaluation over the 60 measurements (what the solver does ~2 x 56 times per
   iteration): parapose's closure residual (closed-form IK of the candidate geometry at the measured
   pose, ``MeasurementModel.residuals``; the frames-moved case, without its cache of the platform
   poses) against the FK residual a user would otherwise write (FK of the candidate geometry from
   the measured angles, Rust Newton solves, then the frames and the pose difference). Both rebuild
   the candidate robot, as they must at every evaluation.
2. One whole ``calibrate`` (frame registration, identifiability, least squares, two robust passes).

Figures are medians of wall time; the machine may be shared (its load is printed). Note that
OpenBLAS's own threads slow the solver's SVDs badly on a loaded 2-core machine; set
``OPENBLAS_NUM_THREADS=1`` there. This is not a test.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import parapose
from parapose import calibrate as cal
from parapose.calibrate.frames import pose_error
from parapose.calibrate.model import MeasurementModel

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchutil import machine, median_seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results as JSON")
    args = parser.parse_args(argv)
    repeats, calibrations = (20, 1) if args.quick else (200, 3)

    ruler = parapose.Robot.preset("thesis-ruler")
    truth, _ = cal.with_zero_offsets(parapose.Robot.preset("thesis-as-built"), 0.5, seed=0)
    plan = cal.plan_poses(ruler, 60, seed=1)
    data = cal.synthesize(truth, plan.angles, noise_mm=0.03, seed=1)
    space = cal.ParameterSpace(ruler)
    tracker, target = cal.register_frames(ruler, data.angles, data.poses)
    values = space.with_frames(space.values(), tracker, target)
    model = MeasurementModel(space, data.angles, data.poses)
    model.set_weights(values)
    nudged = values.copy()
    nudged[0] += 1e-9  # alternate the frames so that every closure evaluation recomputes the poses

    def closure() -> None:
        model.residuals(nudged)
        model.residuals(values)

    def fk_residual() -> None:
        for x in (nudged, values):
            pose_error(model.predict(x), data.poses)

    closure_s = median_seconds(closure, repeats)[0] / 2
    fk_s = median_seconds(fk_residual, repeats)[0] / 2
    whole_s = median_seconds(lambda: cal.calibrate(ruler, data.angles, data.poses), calibrations)[0]
    results = {
        "machine": machine(),
        "measurements": data.samples,
        "closure_residual_s": closure_s,
        "fk_residual_s": fk_s,
        "fk_over_closure": fk_s / closure_s,
        "calibrate_s": whole_s,
    }
    print(f"residual over {data.samples} measurements: closure (IK) {closure_s * 1e6:.0f} us, "
          f"FK {fk_s * 1e6:.0f} us: FK / closure = {fk_s / closure_s:.2f}")  # fmt: skip
    print(f"one calibrate(): {whole_s:.2f} s (median of {calibrations})")
    print(f"machine load {results['machine']['load_average_1_5_15']}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
