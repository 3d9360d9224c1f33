"""``parapose tune``: GA tuning of a controller's gains on a scenario (thesis §4.2.1)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from parapose.optimize.parallel import cluster
from parapose.sim.metrics import AXES, UNITS
from parapose.tune.result import TuningResult
from parapose.tune.space import BASELINE, DEFAULT_BOUNDS, GAIN_UNITS, KINDS, OBJECTIVES
from parapose.tune.tuning import tune

from .common import (
    Report,
    UsageError,
    add_cluster_arguments,
    add_common_arguments,
    add_ga_arguments,
    finite_float,
    format_table,
    output_dir,
)

__all__ = ["register", "run_tune", "tuning_report"]

_AXIS_HEADERS = ("x (mm)", "y (mm)", "z (mm)", "alpha (deg)", "beta (deg)", "gamma (deg)")
_TO_CLI = (1.0, 1.0, 1.0, *(3 * [180.0 / math.pi]))

_DEFAULT_BOUNDS_TEXT = "; ".join(
    f"{kind}: "
    + ", ".join(f"{gain} {low:g}..{high:g} {GAIN_UNITS[gain]}" for gain, (low, high) in gains.items())
    for kind, gains in DEFAULT_BOUNDS.items()
)

_EPILOG = f"""\
SCENARIO is a scenario preset (parapose simulate --list) or a scenario .toml file. The GA (pymoo)
searches the controller's gains within the bounds (defaults: {_DEFAULT_BOUNDS_TEXT});
every generation's population runs in one call of the batch simulator (all cores), or on a Dask
cluster with --dask/--workers. Candidates whose run does not complete
(diverged, FK failure) get a large finite penalty. Objectives (x, y, z in mm, angles in deg):
{chr(10).join(f"  {name:5s} {text}" for name, text in OBJECTIVES.items())}
Thesis settings are the defaults: population 50, crossover 0.8, mutation 0.1, 150 generations.
The table compares the tuned controller with {BASELINE} (thesis table 4.4) on the same runs: the
objective, ITAE per axis (mm s², deg s²) and steady-state error (max |e| over the final window).
--out DIR (default out/tune/SCENARIO) receives tuning.json (result and history; reload with
parapose.tune.TuningResult.load), controller.toml (a controller file for
'parapose simulate SCENARIO --controller DIR/controller.toml') and convergence.png. Progress goes to
stderr. Exit code 1 when no candidate in the bounds completed the run.

examples:
  parapose tune thesis-nonlinear --controller pid
  parapose tune thesis-nonlinear --objective itae --pop 20 --generations 30 --seed 2 --json
  parapose tune thesis-nonlinear --kd 0 1 --duration 5 --workers 2 --out out/tuned
  parapose simulate thesis-nonlinear --compare thesis-ga-pid,out/tune/thesis-nonlinear/controller.toml
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``tune`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "tune",
        help="tune a controller's gains on a scenario with a GA (thesis §4.2.1)",
        description="Tune the gains of the joint-space controller on a scenario with a genetic algorithm.",
        epilog=_EPILOG,
    )
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario preset or .toml file")
    add_common_arguments(parser, robot=False)
    parser.add_argument(
        "--controller",
        default="pid",
        choices=[*KINDS, "pi"],
        help="controller kind to tune: pid (Kp, Ki, Kd shared by the six joints, default) or "
        "filtered-pi / pi (Kp, Ki; per joint with --per-joint)",
    )
    parser.add_argument(
        "--objective", default="l2", metavar="NAME", help=f"{' | '.join(OBJECTIVES)} (default l2)"
    )
    add_ga_arguments(
        parser, population=50, generations=150, crossover=0.8, mutation=0.1, seed_help="GA seed (default 0)"
    )
    for gain, unit in GAIN_UNITS.items():
        parser.add_argument(
            f"--{gain}",
            type=finite_float,
            nargs=2,
            metavar=("LOW", "HIGH"),
            help=f"bounds of {gain.capitalize()}, {unit} (default: see below)",
        )
    parser.add_argument("--per-joint", action="store_true", help="one gain set per joint (filtered-pi only)")
    parser.add_argument(
        "--duration", type=finite_float, metavar="S", help="length of each run, s (default the scenario's)"
    )
    parser.add_argument(
        "--baseline",
        default=BASELINE,
        metavar="NAME",
        help=f"controller to compare with (default {BASELINE})",
    )
    parser.add_argument("--out", metavar="DIR", help="output folder (default out/tune/SCENARIO)")
    add_cluster_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(run=run_tune)


# --- the report ----------------------------------------------------------------------------------------


def _cell(value: float | None, digits: int = 4) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value + 0.0:.{digits}g}"


def _gains_text(gains: dict[str, Any]) -> str:
    def one(value: Any) -> str:
        if isinstance(value, list):
            return "(" + ", ".join(f"{item:.4g}" for item in value) + ")"
        return f"{value:.4g}"

    return ", ".join(f"{gain} {one(value)} {GAIN_UNITS[gain]}" for gain, value in gains.items())


def _rows(result: TuningResult) -> list[tuple[Any, ...]]:
    """Tuned and baseline: objective, total ITAE, then ITAE and steady state per axis."""
    rows = []
    for label, value, metrics, status in (
        ("tuned", result.objective_value, result.metrics, result.status),
        (result.baseline, result.baseline_value, result.baseline_metrics, result.baseline_status),
    ):
        itae = [metrics[axis]["itae"] * _TO_CLI[i] for i, axis in enumerate(AXES)]
        steady = [metrics[axis]["steady_state"] * _TO_CLI[i] for i, axis in enumerate(AXES)]
        total = sum(itae)
        rows.append((label, _cell(value), _cell(total), *(_cell(v, 3) for v in itae), status))
        rows.append(("  steady state", "", "", *(_cell(v, 3) for v in steady), ""))
    return rows


def tuning_report(result: TuningResult, files: list[Path]) -> Report:
    """The text and JSON of a tuning run (JSON: the result's document and the files)."""
    unit = "mm" if result.objective == "l2" else "mm s²"
    settings = result.settings
    head = (
        f"scenario {result.scenario}: {result.kind} tuned by GA, objective {result.objective} ({unit}), "
        f"{settings['duration_s']:g} s runs\n"
        f"population {settings['population']}, {settings['generations']} generations, crossover "
        f"{settings['crossover']:g}, mutation {settings['mutation']:g}, seed {settings['seed']}: "
        f"{result.history[-1]['evaluations']} runs in {result.wall_time_s:.1f} s\n"
        f"best gains: {_gains_text(result.gains)}"
    )
    header = ("controller", f"{result.objective} ({unit})", "ITAE total", *_AXIS_HEADERS, "status")
    table = format_table(
        header, _rows(result), title="tuned vs baseline (ITAE in mm s² / deg s², steady state in mm / deg):"
    )
    beats = result.beats_baseline
    verdict = (
        f"tuned beats {result.baseline}: objective {'yes' if beats['objective'] else 'no'}, "
        f"ITAE total {'yes' if beats['itae'] else 'no'}, ITAE on every axis "
        f"{'yes' if beats['itae_every_axis'] else 'no'}"
    )
    parts = [head, table, verdict]
    if files:
        parts.append("files written:\n" + "\n".join(f"  {path}" for path in files))
    failure = (
        None
        if result.stable
        else "no candidate within the bounds completed the run (all diverged or failed); lower the upper "
        "bounds (e.g. --kd 0 3) or widen the search towards smaller gains"
    )
    return Report({**result.to_dict(), "units": UNITS, "files": files}, "\n\n".join(parts), failure)


def run_tune(args: argparse.Namespace) -> Report:
    """Run the GA and write the result folder."""
    if args.pop < 2:
        raise UsageError(
            f"--pop {args.pop}: a GA needs a population of at least 2 (see 'parapose tune --help')"
        )
    if args.objective not in OBJECTIVES:
        raise UsageError(
            f"--objective: unknown objective {args.objective!r}; use one of {', '.join(OBJECTIVES)}"
        )
    bounds = {gain: getattr(args, gain) for gain in GAIN_UNITS if getattr(args, gain) is not None}
    with cluster(args.dask, args.workers) as client:
        result = tune(
            args.scenario,
            args.controller,
            objective=args.objective,
            population=args.pop,
            generations=args.generations,
            crossover=args.crossover,
            mutation=args.mutation,
            seed=args.seed,
            bounds=bounds,
            per_joint=args.per_joint,
            duration=args.duration,
            baseline=args.baseline,
            client=client,
            progress=not args.no_progress,
        )
    out = output_dir(args.out or Path("out") / "tune" / result.scenario)
    return tuning_report(result, result.save(out))
