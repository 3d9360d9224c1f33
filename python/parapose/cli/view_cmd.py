"""``parapose view``: serve a run's MCAP log over the live view's Foxglove WebSocket, for a replay
in Foxglove with the robot drawn (docs/live-view.md)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from parapose.run.log import read_run_log
from parapose.run.view_keys import DEFAULT_ADDRESS, ViewSettings, parse_address, replay_log, start_view

from .common import Report, UsageError, add_common_arguments, finite_float, load_robot

__all__ = ["live_settings", "register", "run_view"]

_EPILOG = f"""\
LOG is the .mcap file the runtime wrote for one run (docs/run-log.md). Connect Foxglove to the address
printed (Open connection > Foxglove WebSocket), then import docs/foxglove/parapose-layout.json for the
arranged view. The robot is the log's model robot (its 'model' metadata) unless --robot names another.

examples:
  parapose view out/run/run.mcap
  parapose view run.mcap --address 127.0.0.1:0 --speed 0.5 --repeat 3
  (default address {DEFAULT_ADDRESS})
"""


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    """``--address HOST:PORT`` and ``--scene-rate HZ`` (as the run file's ``[view]``)."""
    parser.add_argument(
        "--address",
        default=DEFAULT_ADDRESS,
        metavar="HOST:PORT",
        help=f"listen here (default {DEFAULT_ADDRESS}; port 0: any)",
    )
    parser.add_argument(
        "--scene-rate",
        type=finite_float,
        default=30.0,
        metavar="HZ",
        help="scene rate, (0, 60] Hz (default 30)",
    )


def live_settings(args: argparse.Namespace) -> ViewSettings:
    """The view's settings from ``--address`` and ``--scene-rate``."""
    address = parse_address(args.address)
    if address is None:
        raise UsageError(f"--address {args.address!r} is not HOST:PORT with a port 0-65535")
    if not 0 < args.scene_rate <= 60:
        raise UsageError(f"--scene-rate {args.scene_rate:g} is not in (0, 60] Hz")
    return ViewSettings(host=address[0], port=address[1], scene_rate_hz=args.scene_rate)


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``view`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "view",
        help="replay a run's MCAP log in Foxglove over the live view's WebSocket",
        description="Serve a run's log over the Foxglove WebSocket protocol: the robot and the plots.",
        epilog=_EPILOG,
    )
    parser.add_argument("log", metavar="LOG", help="the .mcap log of the run")
    parser.add_argument(
        "--robot", metavar="ROBOT", help="preset or robot .toml (default the log's model robot)"
    )
    add_view_arguments(parser)
    parser.add_argument(
        "--speed", type=finite_float, default=1.0, metavar="X", help="× real time (default 1)"
    )
    parser.add_argument("--repeat", type=int, default=1, metavar="N", help="play it N times (default 1)")
    add_common_arguments(parser, robot=False)
    parser.set_defaults(run=run_view)


def run_view(args: argparse.Namespace) -> Report:
    """Read the log, serve it ``--repeat`` times, report what the view did."""
    if not args.speed > 0:
        raise UsageError(f"--speed {args.speed:g} must be > 0")
    if args.repeat < 1:
        raise UsageError(f"--repeat {args.repeat} must be >= 1")
    settings = live_settings(args)
    log = read_run_log(args.log, strict=False)
    robot = load_robot(args.robot or log.metadata.get("model", "thesis"))
    server = start_view(robot, settings)
    port = server.port
    print(f"live view of {log.path}: ws://{settings.host}:{port}", file=sys.stderr)
    for _ in range(args.repeat):
        replay_log(server, log, args.speed)
    stats = server.close()
    data = {"log": log.path, "ticks": len(log), "port": port, "view": stats}
    text = f"served {len(log)} ticks of {log.path} {args.repeat}× ({stats['scenes']} scenes)"
    return Report(data, text)
