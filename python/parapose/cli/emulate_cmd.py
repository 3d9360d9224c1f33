"""``parapose emulate tracker`` and ``parapose emulate robot``: the hardware around the runtime, each
in its own process (real I/O)."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import signal
import sys
from typing import Any

from parapose.emulate import TrackerEmulator, TrackerEmulatorConfig

from .common import Report, UsageError, add_common_arguments, finite_float
from .emulate_robot_cmd import add_robot_parser

__all__ = ["register", "run_tracker"]

_TRACKER_EPILOG = """\
The true pose arrives as pose datagrams (docs/wire-formats.md) on UDP --source-port, one per tick of
the robot emulator. The tracker samples it at --rate, adds Gaussian noise, drops samples at --dropout,
and emits each one --latency-ms after its capture: as a 77-byte ASCII frame (thesis §5.2.2) on a new
pseudo-terminal (--pty, the default), or as a pose datagram to --udp HOST:PORT. The first two lines
say where, on stdout (on stderr with --json, so that stdout stays one JSON document): 'pty /dev/pts/N'
or 'udp HOST:PORT' (or 'natnet|vrpn|qtm HOST:PORT' with --protocol: a motion-capture server whose
bodies Platform and Base are the platform and the base, seen from a frame at --frame-transform), then
'source HOST:PORT'.
It runs until --duration, SIGINT, SIGTERM or SIGHUP, then prints what it did (with --json: the output,
the device, the source address and the counts).

--record-truth PATH writes every true pose received to a CSV (capture_ns = CLOCK_MONOTONIC of the
robot emulator, x y z in m, alpha beta gamma in rad; written in chunks and at exit, also on SIGTERM
and SIGINT), to score a run against the truth: parapose.run.metrics.run_metrics(log, truth=read_truth(PATH)).

examples:
  parapose emulate tracker --source-port 9001
  parapose emulate tracker --source-port 9001 --udp 127.0.0.1:9002 --noise-mm 0.03 --dropout 0.01
  parapose emulate tracker --source-port 9001 --record-truth truth.csv
  parapose emulate tracker --source-port 9001 --protocol qtm --port 22223 --rate 120 --latency-ms 4
"""


def _host_port(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise argparse.ArgumentTypeError(f"{text!r}: expected HOST:PORT, e.g. 127.0.0.1:9002")
    return host, int(port)


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``emulate tracker`` and ``emulate robot`` to the top-level sub-commands."""
    emulate = commands.add_parser("emulate", help="emulated hardware in its own process (tracker, robot)")
    actions = emulate.add_subparsers(dest="emulate_command", metavar="DEVICE", required=True)
    tracker = actions.add_parser(
        "tracker",
        help="a pose tracker: ASCII frames on a pseudo-terminal or pose datagrams over UDP",
        description="Emulate the C-Track: sample the robot emulator's true pose at the tracker's rate, with "
        "its latency, noise and dropouts, and emit it on a serial pseudo-terminal or over UDP.",
        epilog=_TRACKER_EPILOG,
    )
    tracker.add_argument(
        "--source-port", type=int, default=0, metavar="PORT", help="UDP port of the true pose"
    )
    output = tracker.add_mutually_exclusive_group()
    output.add_argument("--pty", action="store_true", help="ASCII frames on a new pseudo-terminal (default)")
    output.add_argument("--udp", type=_host_port, metavar="HOST:PORT", help="pose datagrams to HOST:PORT")
    tracker.add_argument(
        "--protocol",
        choices=("ctrack", "udp", "natnet", "vrpn", "qtm"),
        help="what to serve: ASCII frames (ctrack, --pty), pose datagrams (udp, --udp), or a motion-capture "
        "server: OptiTrack NatNet (natnet: unicast on --natnet-port, bodies Platform (1) and Base (2)), "
        "VRPN (vrpn: devices Platform, Base and Tracker0 on --port) or QTM RT (qtm: bodies Platform and "
        "Base on --port)",
    )
    tracker.add_argument("--natnet-port", type=int, default=1510, metavar="PORT", help="NatNet command port")
    tracker.add_argument(
        "--natnet-version", choices=("3.0", "3.1", "4.0", "4.1"), default="4.1", help="NatNet version (4.1)"
    )
    tracker.add_argument(
        "--port",
        type=int,
        metavar="PORT",
        help="the VRPN or QTM server's port (3883, 22223; 0: any free one)",
    )
    tracker.add_argument(
        "--frame-transform",
        type=finite_float,
        nargs=6,
        default=[0.0] * 6,
        metavar=("X_MM", "Y_MM", "Z_MM", "A_DEG", "B_DEG", "G_DEG"),
        help="T, the robot's base in the tracker's frame: a motion-capture server serves Platform = T·pose, "
        "Base = T",
    )
    tracker.add_argument("--rate", type=finite_float, default=29.0, metavar="HZ", help="samples/s (29)")
    tracker.add_argument("--latency-ms", type=finite_float, default=35.0, metavar="MS", help="latency (35)")
    tracker.add_argument(
        "--noise-mm", type=finite_float, default=0.03, metavar="MM", help="σ on x, y, z (0.03)"
    )
    tracker.add_argument(
        "--noise-mrad", type=finite_float, default=0.05, metavar="MRAD", help="σ on the angles (0.05)"
    )
    tracker.add_argument(
        "--dropout", type=finite_float, default=0.0, metavar="P", help="loss probability (0)"
    )
    tracker.add_argument("--seed", type=int, default=0, help="seed of the noise and dropouts (0)")
    tracker.add_argument(
        "--angle-unit", choices=("rad", "deg"), default="rad", help="angle unit of the ASCII fields (rad)"
    )
    tracker.add_argument("--duration", type=finite_float, metavar="S", help="stop after S seconds")
    tracker.add_argument(
        "--record-truth", metavar="PATH", help="write every true pose received to this CSV (m, rad)"
    )
    tracker.add_argument(
        "--realtime",
        action="store_true",
        help=f"run under SCHED_FIFO (priority {_REALTIME_PRIORITY}) so that other work on the machine does "
        "not delay the frames beyond --latency-ms; a refusal is reported, not fatal",
    )
    add_common_arguments(tracker, robot=False)
    tracker.set_defaults(run=run_tracker)
    add_robot_parser(actions)


_REALTIME_PRIORITY = 70
"""The tracker emulator's SCHED_FIFO priority: below the runtime's loop and the robot emulator (80)."""


def _realtime() -> str:
    """SCHED_FIFO for this process: ``"granted"`` or ``"refused (...)"``."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(_REALTIME_PRIORITY))
    except (OSError, AttributeError) as error:
        return f"refused ({error})"
    return "granted"


def run_tracker(args: argparse.Namespace) -> Report:
    """Run the emulated tracker until the duration, SIGINT or SIGTERM."""
    if args.duration is not None and args.duration <= 0:
        raise UsageError("--duration must be > 0 (see 'parapose emulate tracker --help')")
    if args.protocol == "udp" and not args.udp:
        raise UsageError("--protocol udp needs --udp HOST:PORT")
    major, minor = (int(part) for part in args.natnet_version.split("."))
    config = TrackerEmulatorConfig(
        source_port=args.source_port,
        output="pty" if args.protocol == "ctrack" else args.protocol or ("udp" if args.udp else "pty"),
        natnet_port=args.natnet_port,
        natnet_version=(major, minor),
        server_port=3883 if args.port is None else args.port,
        qtm_port=22223 if args.port is None else args.port,
        frame_transform=tuple(v * 1e-3 for v in args.frame_transform[:3])
        + tuple(math.radians(v) for v in args.frame_transform[3:]),
        udp_target=args.udp,
        rate_hz=args.rate,
        latency_s=args.latency_ms * 1e-3,
        position_sigma_m=args.noise_mm * 1e-3,
        angle_sigma_rad=args.noise_mrad * 1e-3,
        dropout=args.dropout,
        seed=args.seed,
        angle_unit=args.angle_unit,
    )
    sched_fifo = _realtime() if args.realtime else "not_requested"
    stopping = False

    def stop(*_: object) -> None:
        nonlocal stopping
        stopping = True

    # SIGTERM, SIGINT and SIGHUP (a closed terminal) end the loop, so the `with` below closes the
    # emulator and the truth recording is written to its end.
    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)}
    try:
        with TrackerEmulator(config, record_truth=args.record_truth) as emulator:
            if emulator.natnet_address is not None:
                where = "natnet {}:{}".format(*emulator.natnet_address)
            elif emulator.vrpn is not None:
                where = "vrpn {}:{}".format(*emulator.vrpn.address)
            elif emulator.qtm is not None:
                where = "qtm {}:{}".format(*emulator.qtm.address)
            else:
                where = f"pty {emulator.device}" if emulator.device else f"udp {args.udp[0]}:{args.udp[1]}"
            host, port = emulator.source_address
            print(
                where,
                f"source {host}:{port}",
                sep="\n",
                file=sys.stderr if args.json else sys.stdout,
                flush=True,
            )
            emulator.run(args.duration, should_stop=lambda: stopping)
            stats = dataclasses.asdict(emulator.stats)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    text = "tracker emulator stopped: " + ", ".join(
        f"{key.replace('_', ' ')} {value}" for key, value in stats.items()
    )
    text += f"; SCHED_FIFO {sched_fifo}"
    data = {
        "output": config.output,
        "device": emulator.device,
        "source": f"{host}:{port}",
        "stats": stats,
        "sched_fifo": sched_fifo,
        "truth": None if emulator.truth is None else str(emulator.truth.path),
        "truth_rows": None if emulator.truth is None else emulator.truth.rows,
    }
    if emulator.truth is not None:
        text += f"\ntrue poses recorded: {emulator.truth.rows} in {emulator.truth.path}"
    return Report(data, text)
