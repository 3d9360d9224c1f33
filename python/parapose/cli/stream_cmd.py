"""``parapose stream ADDRESS``: stream pose setpoints to a running Parapose (docs/cooperation.md)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parapose.errors import InvalidInputError
from parapose.files.posecsv import read_pose_csv
from parapose.run.setpoint_stream import SetpointStream, parse_address, play_poses

from .common import Report, add_common_arguments, pose_from_cli

__all__ = ["register", "run_stream"]

_EPILOG = """\
ADDRESS is the runtime's setpoint receiver, HOST[:PORT] (port 47200 by default).
From a pose CSV (docs/experiment-file.md units: t_s, x_mm ... gamma_deg; with t_s the poses are
sent at their times, stamped with them; without, as fast as read), or from stdin ('-'): one pose a
line, 'x y z alpha beta gamma' in mm and degrees (spaces or commas), each sent as it is read.

examples:
  parapose stream 127.0.0.1:47200 --csv path.csv
  my_planner | parapose stream 192.168.1.30 --csv -
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``stream`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "stream",
        help="stream pose setpoints over UDP to a running Parapose",
        description="Send pose setpoints (setpoint datagrams) to a runtime that follows a stream.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("address", metavar="ADDRESS", help="HOST[:PORT] of the runtime's receiver")
    parser.add_argument("--csv", required=True, metavar="FILE", help="a pose CSV file, or '-' for stdin")
    add_common_arguments(parser, robot=False)
    parser.set_defaults(run=run_stream)


def _stdin_poses() -> Iterator[NDArray[np.float64]]:
    for number, line in enumerate(sys.stdin, start=1):
        text = line.split("#", 1)[0].replace(",", " ").split()
        if not text:
            continue
        try:
            values = [float(v) for v in text]
        except ValueError:
            raise InvalidInputError(f"stdin line {number}: {line.strip()!r} is not 6 numbers") from None
        if len(values) != 6 or not np.all(np.isfinite(values)):
            raise InvalidInputError(
                f"stdin line {number}: expected 6 finite numbers, x y z (mm) alpha beta gamma (deg)"
            )
        yield pose_from_cli(values)


def run_stream(args: argparse.Namespace) -> Report:
    """Send the poses and report how many."""
    address = parse_address(args.address)
    with SetpointStream(address) as stream:
        if args.csv == "-":
            sent = play_poses(stream, _stdin_poses())
        else:
            times_s, poses = read_pose_csv(args.csv)
            relative = None if times_s is None else times_s - times_s[0]
            sent = play_poses(stream, poses, relative)
    data = {"address": f"{address[0]}:{address[1]}", "setpoints_sent": sent}
    return Report(data=data, text=f"{sent} setpoints sent to {data['address']}")
