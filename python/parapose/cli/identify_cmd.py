"""``parapose identify``: record the experiments (on the robot of a run file, or synthetic); identify the
linear or the nonlinear model."""

from __future__ import annotations

import argparse
import functools
import math
import signal
import sys
from pathlib import Path
from typing import Any

from parapose.actuators import Servo
from parapose.actuators.model_file import load_actuator_models
from parapose.identify import (
    IdentificationResult,
    identifiable_combinations,
    identify_linear,
    identify_nonlinear,
    load_experiments,
    record_synthetic,
)
from parapose.identify.record import RecordResult, record_on_robot
from parapose.identify.results import PARAMETERS_FILE
from parapose.optimize.parallel import cluster

from .common import (
    Report,
    UsageError,
    add_cluster_arguments,
    add_common_arguments,
    add_ga_arguments,
    finite_float,
    format_table,
    integer,
    output_dir,
    seed,
)

__all__ = ["register"]

#: Thesis table 3.2 (linear model, pulse): max absolute and RMS error, deg, actuators 1-6.
THESIS_TABLE_3_2 = (
    (4.374, 0.5389),
    (5.77, 0.7834),
    (4.976, 0.6865),
    (6.52, 0.9032),
    (5.7, 0.8333),
    (6.82, 0.9479),
)
#: Thesis table 3.4 (nonlinear model): max absolute error, deg, (pulse, sine), actuators 1-6.
THESIS_TABLE_3_4 = ((2.3, 0.62), (2.415, 0.70), (2.7, 0.63), (2.84, 0.73), (2.2, 0.61), (4.34, 0.74))
#: Thesis table 3.5 (nonlinear model): RMS error, deg, (pulse, sine), actuators 1-6.
THESIS_TABLE_3_5 = (
    (0.7005, 0.3130),
    (0.5608, 0.2771),
    (0.5149, 0.2379),
    (0.5537, 0.3340),
    (0.4997, 0.2426),
    (0.5644, 0.3208),
)
#: Thesis table 3.3 point B, K1 … K8 (the nominal nonlinear model).
THESIS_POINT_B = (0.986, 0.3199, 0.119, 0.613, 18.791, 4.349, 4.965, 11.606)
#: The target of issue 4: validation RMS on the held-out input, deg, for every actuator.
VALIDATION_TARGET_DEG = 0.15

_EPILOG = """\
DATA is a folder of experiment CSV files (docs/experiment-file.md), one per experiment, named by
their file stem: 'identify record --synthetic' writes pulse.csv, sine.csv, validation.csv (held out)
and truth.toml (the hidden parameters). The linear GA fits the pulse (--fit) through the servo, the
nonlinear NSGA-II fits J1 = pulse and J2 = sine (--pulse, --sine) and is checked on --validate.
--out DIR receives result.json (everything; parapose.identify.load_identification reads it back),
parameters.toml (the models: a scenario's [actuators] models = "DIR/parameters.toml" simulates them)
and PNG figures. Errors are in deg, objectives (norms) in rad. Progress goes to stderr.

--fix: the parameters held fixed, NAME or NAME=VALUE (SI), comma-separated, or 'none' (fit all, as
the thesis did). Defaults: L,R (linear) and K6 (nonlinear): an angle record cannot determine them
(see parapose.identify.space); the output says what was fixed.

examples:
  parapose identify record --synthetic --out out/ident/data
  parapose identify linear out/ident/data --out out/ident/linear
  parapose identify nonlinear out/ident/data --out out/ident/nonlinear --workers 2
  parapose identify nonlinear out/ident/data --out out/quick --pop 60 --generations 20 --actuators 1 --json
"""


def _fixed(text: str) -> dict[str, float | None]:
    if text.strip().lower() == "none":
        return {}
    out: dict[str, float | None] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, _, value = part.partition("=")
        out[name.strip()] = finite_float(value) if value else None
    return out


def _add_run_arguments(
    parser: argparse.ArgumentParser, population: int, crossover: float, mutation: float
) -> None:
    parser.add_argument("data", metavar="DATA", help="folder of experiment CSV files")
    parser.add_argument(
        "--out", metavar="DIR", required=True, help="write result.json, parameters.toml, figures"
    )
    parser.add_argument("--actuators", metavar="A,B", help="actuator labels to identify (default all)")
    add_ga_arguments(
        parser,
        population=population,
        generations=100,
        crossover=crossover,
        mutation=mutation,
        seed_help="seed; actuator i runs with seed + i (default 0)",
    )
    parser.add_argument("--fix", type=_fixed, metavar="SPEC", help="parameters held fixed (see below)")
    parser.add_argument(
        "--bounds-factor",
        type=finite_float,
        default=3.0,
        metavar="F",
        help="search [nominal/F, nominal*F] (default 3)",
    )
    parser.add_argument(
        "--validate", default="validation", metavar="NAME", help="held-out experiment (default validation)"
    )
    add_cluster_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    parser.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    add_common_arguments(parser, robot=False)


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``identify`` and its sub-commands."""
    parser = commands.add_parser(
        "identify",
        help="actuator identification: synthetic data, linear (GA) or nonlinear (NSGA-II) model fits",
        description="Identify the actuators' models from recorded pulse and sine responses (thesis ch. 3).",
        epilog=_EPILOG,
    )
    steps = parser.add_subparsers(dest="step", metavar="STEP", required=True)
    record = steps.add_parser(
        "record",
        help="record the experiments on the robot of a run file, or synthetic ones of the digital twin",
        description="Record pulse, sine and held-out validation responses: on the robot of RUN.toml "
        "through its actuator driver (joint by joint or together, about the current angles, every sample "
        "checked before motion), or with --synthetic of six actuators with their own hidden parameters "
        "(potentiometer noise), the truth written beside them.",
        epilog=_EPILOG,
    )
    record.add_argument(
        "run_file", nargs="?", metavar="RUN.toml", help="the robot's run file (docs/run-file.md)"
    )
    record.add_argument("--synthetic", action="store_true", help="from the digital twin (no RUN.toml)")
    record.add_argument(
        "--out", metavar="DIR", required=True, help="folder for the CSV files (and truth.toml)"
    )
    record.add_argument(
        "--joints", metavar="LIST", default="1,2,3,4,5,6", help="robot: the joints, e.g. 1,3 (default all)"
    )
    record.add_argument(
        "--retries",
        type=integer,
        default=2,
        metavar="N",
        help="robot: take a run again up to N times when more than 0.2%% of its replies were missing "
        "(skipped ticks, missed replies; default 2)",
    )
    record.add_argument(
        "--together", action="store_true", help="robot: move the joints together (default one at a time)"
    )
    record.add_argument(
        "--scale",
        type=finite_float,
        default=1.0,
        metavar="FACTOR",
        help="robot: the thesis amplitudes (30 deg pulse, 20 deg sine, 15 deg chirp + 10 deg step) times it",
    )
    record.add_argument(
        "--fit-amplitude",
        action="store_true",
        help="robot: reduce an experiment's amplitude to what the joint limits, the closed chain and the "
        "joint speed allow (default: refuse)",
    )
    record.add_argument(
        "--model",
        choices=["linear", "nonlinear"],
        default="nonlinear",
        help="the twin's motor model (default nonlinear)",
    )
    record.add_argument(
        "--spread",
        type=finite_float,
        default=3.0,
        metavar="PERCENT",
        help="actuator parameter spread, %% (default 3)",
    )
    record.add_argument(
        "--noise-deg",
        type=finite_float,
        default=0.05,
        metavar="DEG",
        help="potentiometer noise sigma, deg (default 0.05)",
    )
    record.add_argument(
        "--seed", type=seed, default=0, metavar="N", help="seed of the spread and the noise (default 0)"
    )
    add_common_arguments(record, robot=False)
    record.set_defaults(run=_run_record)
    linear = steps.add_parser(
        "linear",
        help="GA fit of the linear model and the servo's Kp, Kd to the pulse response (thesis §3.3.1)",
        description="Fit the linear BLDC model and the servo gains to a pulse response with a GA "
        "(defaults: population 200, crossover 0.6, mutation 0.01), objective ||theta_r - theta_a||_2.",
        epilog=_EPILOG,
    )
    _add_run_arguments(linear, 200, 0.6, 0.01)
    linear.add_argument("--fit", default="pulse", metavar="NAME", help="experiment fitted (default pulse)")
    linear.add_argument("--polish", action="store_true", help="refine the GA's best by least squares")
    linear.set_defaults(run=_run_linear)
    nonlinear = steps.add_parser(
        "nonlinear",
        help="NSGA-II fit of the nonlinear model on J1 (pulse) and J2 (sine), Pareto points A, B, C (§3.3.2)",
        description="Fit K1..K8 of the nonlinear model with NSGA-II on two objectives (defaults: population "
        "250, crossover 0.8, mutation 0.1); report the Pareto front, points A, B, C, and the held-out check.",
        epilog=_EPILOG,
    )
    _add_run_arguments(nonlinear, 250, 0.8, 0.1)
    nonlinear.add_argument(
        "--pulse", default="pulse", metavar="NAME", help="experiment of J1 (default pulse)"
    )
    nonlinear.add_argument("--sine", default="sine", metavar="NAME", help="experiment of J2 (default sine)")
    nonlinear.add_argument(
        "--no-polish", action="store_true", help="keep B as found (no least-squares refinement)"
    )
    nonlinear.add_argument(
        "--servo-from",
        metavar="DIR",
        help="use each actuator's servo (kp, kd) of a linear identification's DIR/parameters.toml "
        "(as the thesis did; default the table 3.1 servo)",
    )
    nonlinear.set_defaults(run=_run_nonlinear)


# --- record -------------------------------------------------------------------------------------------


def _run_record(args: argparse.Namespace) -> Report:
    if args.synthetic == (args.run_file is not None):
        raise UsageError("give RUN.toml (record on its robot) or --synthetic (the digital twin), not both")
    if args.run_file is not None:
        return _record_on_robot(args)
    if not 0.0 <= args.spread <= 30.0:
        raise UsageError(f"--spread {args.spread:g}: give a percentage within [0, 30]")
    if args.noise_deg < 0:
        raise UsageError(f"--noise-deg {args.noise_deg:g}: must be >= 0")
    out = output_dir(args.out)
    record = record_synthetic(
        out, kind=args.model, spread=args.spread / 100.0, noise_deg=args.noise_deg, seed=args.seed
    )
    files = sorted(str(path) for path in out.iterdir() if path.suffix in (".csv", ".toml"))
    data = {
        "out": str(out),
        "files": files,
        "model": args.model,
        "noise_deg": args.noise_deg,
        "seed": args.seed,
        "experiments": {
            name: {
                "samples": e.samples,
                "dt_s": e.dt_s,
                "input": e.input_kind,
                "actuators": list(e.actuators),
            }
            for name, e in record.experiments.items()
        },
    }
    rows = [
        [name, e.samples, e.dt_s, e.input_kind, ",".join(e.actuators)]
        for name, e in record.experiments.items()
    ]
    text = format_table(["experiment", "samples", "dt (s)", "input", "actuators"], rows, title=f"wrote {out}")
    return Report(data, text + f"\nhidden truth: {out / 'truth.toml'}")


def _joint_list(text: str) -> list[int]:
    try:
        return [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise UsageError(f"--joints {text!r}: give joint numbers separated by commas, e.g. 1,3") from None


def _record_on_robot(args: argparse.Namespace) -> Report:
    from parapose.run import load_run_file  # the run layer: only for a recording on the robot

    run = load_run_file(args.run_file)
    out = output_dir(args.out)

    def say(line: str) -> None:  # progress on stderr (stdout carries the report, or the --json document)
        print(line, file=sys.stderr, flush=True)

    result = record_on_robot(
        run,
        out,
        joints=_joint_list(args.joints),
        together=args.together,
        scale=args.scale,
        fit_amplitude=args.fit_amplitude,
        retries=args.retries,
        on_progress=say,
    )
    return _record_report(result)


def _record_report(result: RecordResult) -> Report:
    data = {
        "out": str(result.out_dir),
        "start_angles_deg": [math.degrees(a) for a in result.start_rad],
        "experiments": {
            e.name: {
                "scale": e.scale,
                "joints": [[j + 1 for j in group] for group in e.groups],
                "samples": int(e.time_s.size),
                "file": str(result.written[e.name]) if e.name in result.written else None,
                "ticks_interpolated": result.interpolated.get(e.name),
            }
            for e in result.planned
        },
        "runs": [str(path) for path in result.runs],
        "interrupted": result.interrupted,
        "stop": result.stop,
    }
    rows = [
        [
            e.name,
            f"{e.scale:.3g}",
            " ".join(",".join(str(j + 1) for j in g) for g in e.groups),
            str(result.written.get(e.name, "not written")),
        ]
        for e in result.planned
    ]
    text = format_table(
        ["experiment", "scale", "runs (joints)", "file"], rows, title=f"recorded into {result.out_dir}"
    )
    if result.interrupted is None:
        return Report(data, text)
    stop = result.stop or {}
    failure = (
        f"{result.interrupted} stopped ({stop.get('name')}): its CSV not written; the completed ones kept"
    )
    exit_code = 1 if result.signal is None else 128 + signal.Signals[result.signal].value
    return Report(data, text, failure, exit_code)


# --- identification -----------------------------------------------------------------------------------


def _common(args: argparse.Namespace) -> dict[str, Any]:
    progress = None if args.no_progress else functools.partial(_bar, file=sys.stderr, leave=False)
    return {
        "actuators": args.actuators.split(",") if args.actuators else None,
        "population": args.pop,
        "generations": args.generations,
        "crossover": args.crossover,
        "mutation": args.mutation,
        "seed": args.seed,
        "fixed": args.fix,
        "bounds_factor": args.bounds_factor,
        "progress": progress,
        "data_name": str(args.data),
    }


def _bar(**kwargs: Any) -> Any:
    from tqdm import tqdm

    return tqdm(**kwargs)


def _truth_check(result: IdentificationResult, data_dir: Path) -> dict[str, Any] | None:
    """Relative errors of the identifiable combinations against ``truth.toml`` when the data has one
    of the same model kind (synthetic data)."""
    path = data_dir / "truth.toml"
    if not path.is_file():
        return None
    truth = load_actuator_models(path)
    if truth.kind != result.kind:
        return None
    out = {}
    for fit in result.actuators:
        if fit.actuator not in truth.labels:
            continue
        index = truth.labels.index(fit.actuator)
        motor, servo = truth.motors[index], truth.servos[index]
        values = dict(zip(motor.names, (float(v) for v in motor.to_array()), strict=True))
        if result.kind == "linear" and servo is not None:
            values.update(kp=servo.kp, kd=servo.kd)
        combos = identifiable_combinations(result.kind, values)
        out[fit.actuator] = {
            name: abs(fit.combinations[name] / value - 1.0) for name, value in combos.items() if value != 0
        }
    return out


def _parameter_rows(result: IdentificationResult) -> tuple[list[str], list[list[Any]]]:
    names = list(result.actuators[0].parameters)
    rows = [[fit.actuator, *(round(fit.parameters[n], 6) for n in names)] for fit in result.actuators]
    return ["actuator", *names], rows


def _error_rows(
    result: IdentificationResult, thesis: tuple[tuple[float, float], ...] | None
) -> list[list[Any]]:
    rows = []
    for index, fit in enumerate(result.actuators):
        row: list[Any] = [fit.actuator]
        for name in result.fitted + ([result.validation] if result.validation else []):
            error = fit.errors[name]
            row += [round(error["max_abs_deg"], 4), round(error["rms_deg"], 4)]
        if thesis is not None:
            row += list(thesis[index]) if index < len(thesis) else [None, None]
        rows.append(row)
    return rows


def _report(result: IdentificationResult, args: argparse.Namespace, out: Path) -> Report:
    truth = _truth_check(result, Path(args.data))
    data: dict[str, Any] = {
        "out": str(out),
        "parameters_file": str(out / PARAMETERS_FILE),
        **result.to_dict(),
    }
    if truth is not None:
        data["truth_relative_error"] = truth
    header, rows = _parameter_rows(result)
    parts = [
        format_table(header, rows, title=f"identified {result.kind} models (SI), {PARAMETERS_FILE} in {out}")
    ]
    combo_names = list(result.actuators[0].combinations)
    parts.append(
        format_table(
            ["actuator", *combo_names],
            [
                [fit.actuator, *(round(fit.combinations[n], 6) for n in combo_names)]
                for fit in result.actuators
            ],
            title="identifiable combinations (what the data determines)",
        )
    )
    experiments = result.fitted + ([result.validation] if result.validation else [])
    error_header = ["actuator"]
    for name in experiments:
        tag = " held out" if name == result.validation else ""
        error_header += [f"{name}{tag} max (deg)", f"{name}{tag} RMS (deg)"]
    if result.kind == "linear":
        parts.append(
            format_table(
                [*error_header, "thesis 3.2 max (deg)", "thesis 3.2 RMS (deg)"],
                _error_rows(result, THESIS_TABLE_3_2),
                title="errors of the identified linear model (thesis table 3.2 beside)",
            )
        )
    else:
        point_names = [name for name in ("A", "B", "C", "B_polished") if name in result.actuators[0].points]
        k_names = list(result.actuators[0].parameters)
        point_rows = [
            [
                fit.actuator,
                name,
                *(round(v, 4) for v in fit.points[name]["objectives_rad"]),
                *(round(fit.points[name]["parameters"][k], 4) for k in k_names),
            ]
            for fit in result.actuators
            for name in point_names
        ]
        parts.append(
            format_table(
                ["actuator", "point", "J1 (rad)", "J2 (rad)", *k_names],
                point_rows,
                title="Pareto points A (best J2), B (trade-off), C (best J1), as table 3.3; thesis B: "
                + ", ".join(f"{v:g}" for v in THESIS_POINT_B),
            )
        )
        parts.append(
            format_table(
                [*error_header, "thesis 3.5 pulse RMS (deg)", "thesis 3.5 sine RMS (deg)"],
                _error_rows(result, THESIS_TABLE_3_5),
                title="errors of the identified nonlinear model (thesis table 3.5 beside; table 3.4 max: "
                + ", ".join(f"{a:g}/{b:g}" for a, b in THESIS_TABLE_3_4)
                + " deg)",
            )
        )
    if result.validation:
        worst = max(fit.errors[result.validation]["rms_deg"] for fit in result.actuators)
        line = f"held-out {result.validation!r}: worst RMS {worst:.4f} deg"
        data["validation_worst_rms_deg"] = worst
        if result.kind == "nonlinear":
            verdict = "meets" if worst <= VALIDATION_TARGET_DEG else "misses"
            line += f" ({verdict} the {VALIDATION_TARGET_DEG} deg target; thesis table 3.5: 0.24-0.70 deg)"
            data["validation_target_deg"] = VALIDATION_TARGET_DEG
            data["validation_meets_target"] = worst <= VALIDATION_TARGET_DEG
        parts.append(line)
    if truth is not None:
        worst_truth = max((max(v.values()) for v in truth.values() if v), default=math.nan)
        parts.append(
            f"against truth.toml: largest relative error of an identifiable combination {worst_truth:.3g} "
            "(a combination the experiments barely excite, e.g. the Stribeck K3, K4, can be far off "
            "while the responses fit to the noise level)"
        )
    seconds = sum(fit.seconds for fit in result.actuators)
    evaluations = sum(fit.evaluations for fit in result.actuators)
    parts.append(f"{evaluations} model evaluations in {seconds:.1f} s")
    parts.extend(f"note: {note}" for note in result.notes)
    return Report(data, "\n\n".join(parts))


def _run(args: argparse.Namespace, identify: Any, extra: dict[str, Any]) -> Report:
    experiments = load_experiments(args.data)
    out = output_dir(args.out)
    with cluster(args.dask, args.workers) as client:
        result = identify(
            experiments, client=client, validate=args.validate or None, **_common(args), **extra
        )
    result.save(out, figures=not args.no_figures)
    return _report(result, args, out)


def _run_linear(args: argparse.Namespace) -> Report:
    return _run(args, identify_linear, {"fit": args.fit, "polish_best": args.polish})


def _servos_from(directory: str | None) -> dict[str, Servo] | None:
    if directory is None:
        return None
    path = Path(directory) / PARAMETERS_FILE if Path(directory).is_dir() else Path(directory)
    models = load_actuator_models(path)
    servos = {label: servo for label, servo in zip(models.labels, models.servos, strict=True) if servo}
    if not servos:
        raise UsageError(f"--servo-from {directory}: {path} gives no servo for any actuator")
    return servos


def _run_nonlinear(args: argparse.Namespace) -> Report:
    extra = {
        "pulse": args.pulse,
        "sine": args.sine,
        "polish_b": not args.no_polish,
        "servo": _servos_from(args.servo_from),
    }
    return _run(args, identify_nonlinear, extra)
