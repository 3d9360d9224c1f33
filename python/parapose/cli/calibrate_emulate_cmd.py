"""``parapose calibrate emulate``: the whole calibration loop on the emulator processes through the
runtime (or on the digital twin in process): plan, drive, calibrate, validate, compare the experiment
runs before and after."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import Any

from parapose.calibrate import (
    THESIS_TABLE_5_5_MM,
    write_measurements_csv,
)
from parapose.calibrate.drive import EMULATOR_DRIVE, DriveSettings
from parapose.calibrate.emulate import emulate_calibration, experiment_rows
from parapose.calibrate.emulators import RuntimeSettings
from parapose.calibrate.figures import pose_error_figure, singular_value_figure
from parapose.calibrate.validation import ROWS_HEADER
from parapose.robot.robot_file import preset_names
from parapose.sim.plots import save_figure

from .common import (
    Report,
    UsageError,
    add_common_arguments,
    count,
    finite_float,
    format_table,
    load_robot,
    output_dir,
    seed,
)

__all__ = ["register_emulate", "run_emulate"]

_EMULATE_EPILOG = """\
The whole loop, by default on the emulators through the real runtime (what a user sees before touching
hardware): plan --n poses and --validation-n held-out ones on --robot (the controller's model, default
the ruler model thesis-ruler), start the robot emulator (SCENARIO's plant, default thesis-experiment:
the thesis-as-built robot with seeded potentiometer zero offsets, nonlinear motors) and the tracker
emulator (29 Hz, 35 ms, σ 0.03 mm, serial frames on a pseudo-terminal), write the tour (a jerk-limited
move from home to each pose, a --dwell, back) as a CSV trajectory and a run file, run it with the
runtime (open-loop: the ruler's IK of each pose, held by the actuators' servo; actuators over UDP),
read the measurements from its run.mcap (the tracker samples taken while the joints held still,
averaged per pose), calibrate, run SCENARIO's trajectory for --experiment-s with the ruler and with
the calibrated robot file (each --controller, default thesis-pi and parapose-cascade), and
when the emulators have stopped validate the calibrated model against the true pose (the tracker
emulator's truth recording) on the held-out poses and score the experiment runs against it.
Progress lines go to stderr. The runs are in DIR/tour/ and DIR/experiment-CONTROLLER-MODEL/ (run.toml,
run.mcap, report.json); DIR/truth.csv is the true pose.

With --twin the same loop runs on the digital twin in process (fast; no emulator processes): the
twin's mean potentiometer angles and tracker pose at the end of each dwell are the measurements, and
the experiment is simulated.

Both write DIR/calibrated.toml (a robot file), DIR/calibrated.frames.toml, DIR/data.csv,
DIR/validation.csv, DIR/residuals.png, DIR/singular_values.png, and with --json the figures:
validation max/RMS before/after beside the thesis's table 5.5 (0.6/0.6/0.4 mm), the experiment's
steady-state error (mm, true pose) per controller and model.

examples:
  parapose calibrate emulate --out out/cal-emulate
  parapose calibrate emulate --n 20 --validation-n 8 --experiment-s 10 --out out/cal-quick
  parapose calibrate emulate --twin --out out/cal-twin
"""


def register_emulate(actions: argparse._SubParsersAction[Any]) -> None:
    parser = actions.add_parser(
        "emulate",
        help="the whole loop on the emulators through the runtime (or --twin): plan, drive, record, "
        "calibrate, validate, compare",
        description="Calibrate the emulated as-built robot end to end and show the before/after errors.",
        epilog=_EMULATE_EPILOG,
    )
    parser.add_argument(
        "--scenario", default="thesis-experiment", help="the plant's scenario (thesis-experiment)"
    )
    parser.add_argument(
        "--robot", default="thesis-ruler", metavar="ROBOT", help="the nominal model (default thesis-ruler)"
    )
    parser.add_argument(
        "--n", type=count, metavar="N", help="calibration poses (30 on the emulators, 60 on the twin)"
    )
    parser.add_argument(
        "--validation-n", type=count, metavar="N", help="held-out poses (10 on the emulators, 30 on the twin)"
    )
    parser.add_argument("--seed", type=seed, default=1, help="seed of the plans and the tracker noise (1)")
    parser.add_argument(
        "--dwell",
        type=finite_float,
        metavar="S",
        help="dwell at each pose, s (default 2.0 on the emulators, 0.8 on the twin)",
    )
    parser.add_argument(
        "--controller",
        action="append",
        metavar="NAME",
        help="controller of the experiment runs, repeatable (default thesis-pi and parapose-cascade); "
        "on the emulators the tour is driven open-loop",
    )
    parser.add_argument(
        "--experiment-s",
        type=finite_float,
        default=15.0,
        metavar="S",
        help="length of the experiment runs on the emulators, s (15; 0: no experiment runs)",
    )
    parser.add_argument("--twin", action="store_true", help="run on the digital twin in process (fast)")
    parser.add_argument("--out", default="out/cal-emulate", metavar="DIR", help="output directory")
    add_common_arguments(parser, robot=False)
    parser.set_defaults(run=run_emulate)


def _say(message: str) -> None:
    print(f"calibrate emulate: {message}", file=sys.stderr, flush=True)


def run_emulate(args: argparse.Namespace) -> Report:
    """Plan, drive the emulators (or the twin), calibrate, validate, compare the experiment runs."""
    dwell = args.dwell if args.dwell is not None else (0.8 if args.twin else EMULATOR_DRIVE.dwell_s)
    if not 0.1 <= dwell <= 10:
        raise UsageError("--dwell must be in [0.1, 10] s (see 'parapose calibrate emulate --help')")
    if not 0 <= args.experiment_s <= 120:
        raise UsageError("--experiment-s must be in [0, 120] s (0: no experiment runs)")
    out = output_dir(args.out)
    drive = dataclasses.replace(
        DriveSettings() if args.twin else EMULATOR_DRIVE, dwell_s=dwell, average_s=dwell / 2
    )
    controllers = tuple(args.controller or ["thesis-pi", "parapose-cascade"])
    nominal = args.robot if args.robot in preset_names() else load_robot(args.robot)
    n = args.n if args.n is not None else (60 if args.twin else 30)
    validation_n = args.validation_n if args.validation_n is not None else (30 if args.twin else 10)
    run = emulate_calibration(
        args.scenario,
        nominal,
        n=n,
        validation_n=validation_n,
        seed=args.seed,
        drive=drive,
        controllers=controllers,
        progress=_say,
        emulators=not args.twin,
        out_dir=out,
        runtime=RuntimeSettings(),
        experiment_s=args.experiment_s,
    )
    result, validation = run.result, run.validation
    where = "twin" if args.twin else "emulators"
    robot_out = out / "calibrated.toml"
    robot_out.write_text(result.to_toml(), encoding="utf-8")
    frames_out = out / "calibrated.frames.toml"
    frames_out.write_text(result.frames_toml(), encoding="utf-8")
    write_measurements_csv(out / "data.csv", run.data)
    write_measurements_csv(out / "validation.csv", run.held_out)
    figures = [
        save_figure(singular_value_figure(result.identifiability), out / "singular_values.png"),
        save_figure(
            pose_error_figure(
                validation.before, validation.after, f"held-out poses on the {where}, true pose"
            ),
            out / "residuals.png",
        ),
    ]
    experiment = experiment_rows(run)
    data = {
        "scenario": args.scenario,
        "on": where,
        "nominal": result.nominal.name,
        "calibration_poses": run.data.samples,
        "validation_poses": run.held_out.samples,
        "converged": result.converged,
        "identifiability": result.identifiability.summary(),
        "validation": validation.summary(),
        "thesis_table_5_5_max_mm": list(THESIS_TABLE_5_5_MM),
        "experiment_steady_state_mm": [
            {"controller": c, "model": m, "x": x, "y": y, "z": z} for c, m, x, y, z in experiment
        ],
        "files": [robot_out, frames_out, out / "data.csv", out / "validation.csv", *figures],
    }
    if not args.twin:  # the runs (run file, MCAP log, report) and the true pose
        data["files"] += [out / "truth.csv", *sorted(out.glob("*/run.toml")), *sorted(out.glob("*/run.mcap"))]
    text = "\n\n".join(
        [
            format_table(
                ROWS_HEADER,
                validation.rows(),
                title=(
                    f"{args.scenario} {where}: {validation.samples} held-out poses, model vs the true pose "
                    f"(before: {result.nominal.name}; after: calibrated from {run.data.samples} poses):"
                ),
            ),
            format_table(
                ("controller", "model", "x (mm)", "y (mm)", "z (mm)"),
                [[c, m, round(x, 4), round(y, 4), round(z, 4)] for c, m, x, y, z in experiment],
                title=f"{args.scenario} on the {where}, steady-state error (true pose):",
            ),
            f"files written to {out}/",
        ]
    )
    failure = None if result.converged else f"the solver did not converge ({result.message})"
    return Report(data, text, failure)
