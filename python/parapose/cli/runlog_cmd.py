"""``parapose runlog``: what a run of the runtime did, from its MCAP log: the stop, the ticks, the tracker
samples, and the metrics against the estimate, the tracker and (with a truth recording) the true pose."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from parapose.emulate.truth import read_truth
from parapose.run.log import RunLog, read_run_log
from parapose.run.metrics import RunMetrics, run_metrics
from parapose.sim.metrics import AXES

from .common import Report, UsageError, add_common_arguments, finite_float, format_table

__all__ = ["register", "run_runlog"]

_EPILOG = """\
LOG is the .mcap file the runtime wrote for one run (docs/run-log.md). The metrics are those of
'parapose simulate' (x, y, z in mm, angles in rad, lag in s) over the running phase, against
  the true pose  with --truth CSV (the --record-truth file of 'parapose emulate tracker'),
  the estimate   the runtime's /platform/pose,
  the tracker    the accepted tracker samples at their capture instant (arrival - tracker_latency_s).
A log that was cut (no footer, no /stop) is read as far as it is readable and the problems are listed;
--strict makes that an error (exit 1).

examples:
  parapose runlog run.mcap
  parapose runlog run.mcap --truth truth.csv --json
"""

_SHOWN = ("rms", "max_abs", "steady_state", "lag_s")


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``runlog`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "runlog",
        help="summary and metrics of a run from its MCAP log",
        description="Read the runtime's MCAP log of one run: stop, ticks, tracker samples and the metrics.",
        epilog=_EPILOG,
    )
    parser.add_argument("log", metavar="LOG", help="the .mcap log of the run")
    parser.add_argument("--truth", metavar="CSV", help="truth recording of the robot emulator (m, rad)")
    parser.add_argument(
        "--steady-state-fraction",
        type=finite_float,
        default=0.25,
        metavar="F",
        help="last fraction of the running phase for steady_state (0.25)",
    )
    parser.add_argument("--strict", action="store_true", help="refuse a log that is incomplete")
    add_common_arguments(parser, robot=False)
    parser.set_defaults(run=run_runlog)


def _table(title: str, metrics: dict[str, dict[str, float]]) -> str:
    rows = [[axis, *(round(metrics[axis][name], 6) for name in _SHOWN)] for axis in AXES]
    return format_table(["axis (mm | rad)", *_SHOWN], rows, title=title)


_FLAGS = {"fault": 1, "at_limit": 2, "stopped": 4}
"""The actuator state's status bits (docs/wire-formats.md)."""


def _flag_ticks(log: RunLog) -> dict[str, int] | None:
    """How many logged ticks had each actuator status bit set (None: the log has no flags)."""
    if log.actuator_flags is None:
        return None
    return {name: int(np.count_nonzero(log.actuator_flags & bit)) for name, bit in _FLAGS.items()}


def _flags_text(counts: dict[str, int] | None) -> str:
    if counts is None:
        return "not logged (an older log)"
    return ", ".join(f"{name} {count}" for name, count in counts.items())


def run_runlog(args: argparse.Namespace) -> Report:
    """Read the log (and the truth) and report."""
    if not 0 < args.steady_state_fraction <= 1:
        raise UsageError("--steady-state-fraction must be in (0, 1] (see 'parapose runlog --help')")
    log = read_run_log(args.log, strict=args.strict)
    truth = None if args.truth is None else read_truth(args.truth)
    metrics: RunMetrics = run_metrics(log, truth, steady_state_fraction=args.steady_state_fraction)
    stop = log.stop
    summary: dict[str, Any] = {
        "log": log.path,
        "ticks": len(log),
        "running_ticks": metrics.ticks,
        "duration_s": metrics.duration_s,
        "tracker_samples": len(log.tracker),
        "tracker_accepted": int(log.tracker.accepted.sum()),
        "stop": None if stop is None else {key: stop.get(key) for key in ("code", "name", "message", "tick")},
        "clock_offset_source": log.clock_offset_source,
        "problems": list(log.problems),
        "metadata": log.metadata,
        "actuator_flag_ticks": _flag_ticks(log),
    }
    stop_text = "none (the run was cut)" if stop is None else f"{stop.get('name')}: {stop.get('message')}"
    lines = [
        format_table(
            None,
            [
                ["log", log.path],
                ["stop", stop_text],
                ["ticks logged (running)", f"{len(log)} ({metrics.ticks})"],
                ["running time, s", round(metrics.duration_s, 6)],
                ["tracker samples (accepted)", f"{len(log.tracker)} ({summary['tracker_accepted']})"],
                ["ticks with actuator flags", _flags_text(summary["actuator_flag_ticks"])],
            ],
        )
    ]
    lines += [f"problem: {problem}" for problem in log.problems]
    for title, values in (
        ("against the true pose", metrics.metrics),
        ("against the estimate", metrics.metrics_measured),
        ("against the tracker samples", metrics.metrics_tracker),
    ):
        if values is not None:
            lines.append(_table(title, values))
    if metrics.notes:
        lines.append("\n".join(f"note: {note}" for note in metrics.notes))
    document = metrics.to_dict()
    keys = ("metrics", "metrics_measured", "metrics_tracker", "notes", "units")
    data = {
        **summary,
        "tracker_samples_used": metrics.tracker_samples,
        **{key: document[key] for key in keys},
    }
    return Report(data, "\n\n".join(lines))
