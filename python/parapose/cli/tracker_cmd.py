"""``parapose tracker probe URL``: what a motion-capture tracker streams, before a run uses it."""

from __future__ import annotations

import argparse
import math
from typing import Any

from parapose.run.probe import TrackerProbe, probe_tracker

from .common import Report, add_common_arguments, finite_float, format_table

__all__ = ["register", "run_tracker_probe"]

_EPILOG = """\
URL names the tracker and its protocol (docs/trackers.md):
  natnet://HOST[:PORT]        OptiTrack Motive (NatNet command port, 1510)
  vrpn://NAME@HOST[:PORT]     a VRPN tracker device (3883)
  qtm://HOST[:PORT]           Qualisys Track Manager RT (22223)
It connects as a run would (the same driver), listens for --seconds and lists every rigid body
with its rate, jitter, latency and last position, the protocol version spoken, and what to fix
when something is wrong (nothing streamed, a body never tracked, a version mismatch, unicast vs
multicast). Exit 1 when no body is tracked or a fault was found.

examples:
  parapose tracker probe natnet://192.168.1.20
  parapose tracker probe vrpn://Tracker0@localhost:3883 --seconds 10 --json
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``tracker probe`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "tracker",
        help="probe a motion-capture tracker (NatNet, VRPN, QTM RT)",
        description="Look at a motion-capture tracker before a run uses it.",
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    probe = actions.add_parser(
        "probe",
        help="list the rigid bodies a tracker streams, with rate, jitter and latency",
        description="Connect to a motion-capture tracker, listen, and report what it streams.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    probe.add_argument("url", metavar="URL", help="the tracker, e.g. natnet://127.0.0.1")
    probe.add_argument(
        "--seconds",
        type=finite_float,
        default=3.0,
        metavar="S",
        help="how long to listen (0.1 to 600, default 3)",
    )
    add_common_arguments(probe, robot=False)
    probe.set_defaults(run=run_tracker_probe)


def _number(value: float | None, scale: float, digits: int) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value * scale:.{digits}f}"


def _text(report: TrackerProbe) -> str:
    rows = [
        [
            body.label,
            f"{body.frames_tracked}/{body.frames_seen}",
            _number(body.rate_hz, 1.0, 1),
            _number(body.interval_jitter_s, 1e3, 3),
            _number(body.latency_s, 1e3, 3),
            "-" if body.last_pose is None else ", ".join(f"{v * 1e3:.2f}" for v in body.last_pose[:3]),
        ]
        for body in report.bodies
    ]
    header = (
        f"{report.protocol} {report.version}: {report.frames} frames in {report.duration_s:g} s, "
        f"{report.refused} refused, {report.frame_gaps} lost on the way"
    )
    table = format_table(
        ["body", "tracked/seen", "rate Hz", "jitter ms", "latency ms", "last x, y, z mm"], rows, title=header
    )
    lines = [table, *(f"fix: {d}" for d in report.diagnoses)]
    lines.append("usable" if report.usable else "not usable as it is")
    return "\n".join(lines)


def run_tracker_probe(args: argparse.Namespace) -> Report:
    """Probe the tracker and report."""
    report = probe_tracker(args.url, args.seconds)
    failure = None if report.usable else "; ".join(report.diagnoses) or "no rigid body was tracked"
    return Report(data=report.to_dict(), text=_text(report), failure=failure)
