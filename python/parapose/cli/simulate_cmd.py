"""``parapose simulate``: one closed-loop run, a comparison of controllers, or the list of presets."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

from parapose.robot.robot import Robot
from parapose.run.view_keys import DEFAULT_ADDRESS, ViewSettings, parse_address, replay_simulation, start_view
from parapose.sim.controller_file import list_controllers
from parapose.sim.metrics import AXES, UNITS
from parapose.sim.result import SimulationResult
from parapose.sim.scenario import Reference, Scenario, list_scenarios, load_scenario
from parapose.sim.simulation import compare, save_comparison, simulate

from .common import (
    Report,
    UsageError,
    add_common_arguments,
    finite_float,
    format_table,
    integer,
    output_dir,
    to_json,
)

__all__ = ["MetricRow", "comparison_report", "comparison_table", "register", "run_comparison", "run_simulate"]

_DEFAULT_CONTROLLER = "thesis-ga-pid"
_AXIS_HEADERS = ("x (mm)", "y (mm)", "z (mm)", "alpha (deg)", "beta (deg)", "gamma (deg)")
_TO_CLI = (1.0, 1.0, 1.0, *(3 * [180.0 / math.pi]))
"""Per axis, the metric units (mm, rad) to the CLI's (mm, deg)."""

_EPILOG = f"""\
SCENARIO is a preset (parapose simulate --list) or a scenario .toml file (docs/scenario-file.md);
NAME a controller preset or a controller .toml file ([controller] kind = "pid", kp = ..., SI).
Default controller: {_DEFAULT_CONTROLLER}. Errors are of the true pose and of the measured pose
(tracker, noise): steady state = max |e| over the final window (default the last 25 %), nITAE =
ITAE / T^2 (|e|/2 for a constant error, whatever the duration T), lag from the cross-correlation.
Tables: x, y, z in mm, angles in deg; JSON: mm and rad (see "units"), NaN as null.
--out DIR writes metrics.json, tracking.png, error.png, signals.npz (SI) and signals.csv (mm, deg, V);
with --compare it writes compare.json, compare.png and DIR/<controller>/ (metrics and figures), and
without --out compare.json goes to out/compare/SCENARIO/. Exit code 1 when a single run does not
complete (its results are still printed and written) or the scenario, controller or trajectory is
refused (an infeasible trajectory names its first failing sample and leg).

examples:
  parapose simulate --list
  parapose simulate thesis-nonlinear --controller thesis-ga-pid --out out/sim
  parapose simulate thesis-linear --compare open-loop,thesis-pid --json
  parapose simulate my-scenario.toml --controller tuned.toml --duration 5 --seed 3
"""


def _seed(text: str) -> int:
    """``argparse`` type: an integer seed in ``[0, 2**64)``."""
    value = integer(text)
    if not 0 <= value < 2**64:
        raise argparse.ArgumentTypeError(f"{text} is outside [0, 2**64)")
    return value


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``simulate`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "simulate",
        help="closed-loop simulation of a scenario: one controller, a comparison, or --list",
        description="Run the digital twin on a scenario with a controller, or compare controllers.",
        epilog=_EPILOG,
    )
    parser.add_argument("scenario", nargs="?", metavar="SCENARIO", help="scenario preset or .toml file")
    add_common_arguments(parser, robot=False)
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--controller", metavar="NAME", help=f"controller (default {_DEFAULT_CONTROLLER})")
    which.add_argument("--compare", metavar="A,B,...", help="comma-separated controllers to compare")
    which.add_argument("--list", action="store_true", help="list the scenario and controller presets")
    parser.add_argument(
        "--duration", type=finite_float, metavar="S", help="run length, s (default the scenario's)"
    )
    parser.add_argument("--seed", type=_seed, metavar="N", help="noise seed (default the scenario's)")
    parser.add_argument("--out", metavar="DIR", help="write metrics, figures and signals to DIR")
    parser.add_argument(
        "--live",
        nargs="?",
        const=DEFAULT_ADDRESS,
        metavar="HOST:PORT",
        help=f"then show the run in Foxglove at real time over the live view (default {DEFAULT_ADDRESS})",
    )
    parser.set_defaults(run=run_simulate)


# --- text ----------------------------------------------------------------------------------------------


def _defined(value: float | None) -> float | None:
    """``value``, None when undefined (NaN)."""
    return value if value is not None and math.isfinite(value) else None


def _cli_value(value: float | None, axis: int) -> float | None:
    """A metric (mm or rad) in CLI units (mm or deg); None when undefined."""
    defined = _defined(value)
    return None if defined is None else defined * _TO_CLI[axis]


def _cell(value: float | None) -> str:
    """Three significant digits, ``-`` when undefined."""
    return "-" if value is None else f"{value + 0.0:.3g}"


def _metrics_table(metrics: dict[str, dict[str, float]], title: str) -> str:
    """The metrics of one run, one row per axis (mm or deg)."""
    keys = ("steady_state", "nitae", "itae", "rms", "max_abs")
    rows = [
        (
            _AXIS_HEADERS[axis],
            *(_cell(_cli_value(metrics[name][key], axis)) for key in keys),
            _cell(_defined(metrics[name]["lag_s"])),
        )
        for axis, name in enumerate(AXES)
    ]
    header = ("axis", "steady state", "nITAE", "ITAE (·s²)", "RMS", "max |e|", "lag (s)")
    return format_table(header, rows, title=title)


def _status_cell(result: SimulationResult) -> str:
    return "completed" if result.completed else f"{result.status} at {result.stop_time_s:.3f} s"


def reference_json(reference: Reference) -> dict[str, Any]:
    """A published row in the metric units (mm, rad), values not published as None."""

    def per_axis(values: tuple[float, ...]) -> dict[str, float | None]:
        scaled = [value * 1e3 if axis < 3 else value for axis, value in enumerate(values)]
        return {name: _defined(value) for name, value in zip(AXES, scaled, strict=True)}

    return {
        "label": reference.label,
        "controller": reference.controller,
        "against": reference.against,
        "steady_state": per_axis(reference.steady_state),
        "nitae": per_axis(reference.nitae),
        "itae": per_axis(reference.itae),
    }


MetricRow = tuple[str, dict[str, dict[str, float]] | None, str]
"""One controller's row of a comparison table: its label, its metrics (None: none) and its status."""

_METRIC_TITLES = {
    "steady_state": "steady-state error (max |e| over the final window)",
    "nitae": "normalised ITAE",
    "itae": "ITAE (mm·s² | deg·s²)",
}


def comparison_table(
    entries: Sequence[MetricRow], references: Sequence[Reference], metric: str, pose: str
) -> str:
    """One thesis-style table: a row per entry, then the published rows; a column per axis (mm, deg)."""
    rows: list[tuple[Any, ...]] = []
    for label, metrics, status in entries:
        if metrics is None:
            cells = ["-"] * len(AXES)
        else:
            cells = [_cell(_cli_value(metrics[name][metric], axis)) for axis, name in enumerate(AXES)]
        rows.append((label, *cells, status))
    for reference in references:
        published = reference_json(reference)[metric]
        if any(value is not None for value in published.values()):
            cells = [_cell(_cli_value(published[name], axis)) for axis, name in enumerate(AXES)]
            rows.append((reference.label, *cells, "published"))
    title = f"{_METRIC_TITLES[metric]}, {pose}:"
    return format_table(("controller", *_AXIS_HEADERS, "status"), rows, title=title)


def comparison_report(
    scenario: Scenario, results: Sequence[SimulationResult], files: Sequence[Path]
) -> tuple[dict[str, Any], str]:
    """The JSON document and the thesis-style tables of a comparison (published figures beside).

    Returns
    -------
    data : dict
        ``{"scenario", "description", "duration_s", "seed", "runs": [result JSON], "reference":
        [...], "units", "files"}``.
    text : str
        Steady-state error and normalised ITAE tables of the true pose (and of the measured pose
        when the scenario has a tracker or noise), one row per controller.
    """
    data = {
        "scenario": scenario.name,
        "description": scenario.description,
        "duration_s": results[0].duration_s,
        "seed": results[0].seed,
        "runs": [result.to_dict() for result in results],
        "reference": [reference_json(reference) for reference in scenario.references],
        "units": UNITS,
        "files": list(files),
    }
    views = [False, True] if scenario.measurement_differs else [False]
    tables = [
        comparison_table(
            [(r.controller, r.metrics_measured if measured else r.metrics, _status_cell(r)) for r in results],
            [r for r in scenario.references if (r.against == "measured") == measured],
            metric,
            "measured pose" if measured else "true pose",
        )
        for measured in views
        for metric in ("steady_state", "nitae")
    ]
    head = (
        f"scenario {scenario.name}: {scenario.description}\n"
        f"{results[0].duration_s:g} s at {1 / scenario.step_s:g} Hz, noise seed {results[0].seed}"
    )
    return data, "\n\n".join([head, *tables])


def _progress(index: int, count: int, result: SimulationResult, seconds: float) -> None:
    """One line on stderr per finished run of a comparison."""
    print(
        f"[{index}/{count}] {result.scenario.name} / {result.controller}: {_status_cell(result)} "
        f"({(result.samples_run - 1) * result.scenario.step_s:g} s simulated in {seconds:.2f} s)",
        file=sys.stderr,
        flush=True,
    )


def run_comparison(
    scenario: Scenario,
    controllers: Sequence[str],
    out: Path,
    *,
    duration: float | None = None,
    seed: int | None = None,
    figures: bool = True,
    figures_of: Collection[str] | None = None,
    progress: bool = True,
) -> tuple[dict[str, Any], str]:
    """Run and tabulate a comparison; write ``compare.json`` into ``out``.

    With ``figures`` also ``compare.png`` and ``<controller>/metrics.json`` (and the figures of
    the controllers in ``figures_of``, default all; :func:`parapose.sim.simulation.save_comparison`).
    ``progress`` prints one line per finished run on stderr.
    """
    results = compare(
        scenario, controllers, duration=duration, seed=seed, progress=_progress if progress else None
    )
    directory = output_dir(out)
    files = save_comparison(results, directory, figures_of=figures_of) if figures else []
    summary = directory / "compare.json"
    data, text = comparison_report(scenario, results, [*files, summary])
    summary.write_text(to_json(data) + "\n", encoding="utf-8")
    return data, text


# --- the command ----------------------------------------------------------------------------------------


def _list_report() -> Report:
    scenarios, controllers = list_scenarios(), list_controllers()
    text = "\n\n".join(
        [
            format_table(None, list(scenarios.items()), title="scenario presets (or a scenario .toml file):"),
            format_table(
                None, list(controllers.items()), title="controller presets (or a controller .toml file):"
            ),
        ]
    )
    return Report({"scenarios": scenarios, "controllers": controllers}, text)


def _single_report(result: SimulationResult, files: list[Path]) -> Report:
    scenario = result.scenario
    head = (
        f"scenario {scenario.name}, controller {result.controller}: {result.message}\n"
        f"{result.duration_s:g} s at {1 / scenario.step_s:g} Hz, noise seed {result.seed}"
    )
    parts = [head, _metrics_table(result.metrics, "errors of the true pose (x, y, z in mm, angles in deg):")]
    if scenario.measurement_differs:
        parts.append(_metrics_table(result.metrics_measured, "errors of the measured pose:"))
    if files:
        parts.append("files written:\n" + "\n".join(f"  {path}" for path in files))
    failure = None if result.completed else f"the run did not complete: {result.message}"
    return Report({**result.to_dict(), "files": files}, "\n\n".join(parts), failure)


def run_simulate(args: argparse.Namespace) -> Report:
    """``--list``, a comparison (``--compare``) or one run."""
    if args.list:
        if args.scenario is not None:
            raise UsageError("--list takes no SCENARIO")
        return _list_report()
    if args.scenario is None:
        raise UsageError("give a SCENARIO (a preset or a .toml file), or --list")
    scenario = load_scenario(args.scenario)
    if args.compare is not None:
        controllers = [name.strip() for name in args.compare.split(",") if name.strip()]
        if not controllers:
            raise UsageError("--compare needs at least one controller, e.g. open-loop,thesis-ga-pid")
        out = Path(args.out) if args.out else Path("out") / "compare" / scenario.name
        data, text = run_comparison(
            scenario, controllers, out, duration=args.duration, seed=args.seed, figures=args.out is not None
        )
        return Report(data, f"{text}\n\nfiles written:\n" + "\n".join(f"  {path}" for path in data["files"]))
    result = simulate(scenario, args.controller or _DEFAULT_CONTROLLER, args.duration, args.seed)
    files = result.save(output_dir(args.out)) if args.out else []
    if args.live is not None:
        _show_live(result, args.live)
    return _single_report(result, files)


def _show_live(result: SimulationResult, address: str) -> None:
    """Serve the simulation over the live view at real time (the plant's model robot drawn)."""
    parsed = parse_address(address)
    if parsed is None:
        raise UsageError(f"--live {address!r} is not HOST:PORT with a port 0-65535")
    plant = result.scenario.plant
    if not isinstance(plant, Robot):
        raise UsageError(f"--live draws 6-RSS robots; {plant.name!r} is a 6-UPS one (drop --live)")
    server = start_view(plant, ViewSettings(host=parsed[0], port=parsed[1]))
    print(f"live view: ws://{parsed[0]}:{server.port} (Foxglove: Open connection)", file=sys.stderr)
    replay_simulation(server, result)
    server.close()
