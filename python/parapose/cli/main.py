"""The ``parapose`` command: argument parsing, dispatch, output and exit codes.

Exit codes: 0 success; 1 a Parapose error (unknown robot, bad file, unreachable pose, infeasible
trajectory, failed round trip, ...); 2 a usage error (wrong options or values). Every error is one
line ``parapose: error: <message>`` on stderr. With ``--json`` stdout carries one JSON document only.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .common import Parser, Report

__all__ = ["COMMAND_MODULES", "build_parser", "main"]

_DESCRIPTION = """\
Parapose: kinematics and closed-loop simulation of 6-RSS parallel robots.

At the command line lengths are mm and angles degrees; a pose is x y z (mm) alpha beta gamma (deg),
fixed-axis roll/pitch/yaw with R = Rz(gamma) Ry(beta) Rx(alpha). ROBOT is a preset name (e.g.
thesis) or the path of a .toml robot file (docs/robot-file.md).
"""

_EPILOG = """\
examples:
  parapose robot show thesis --out out/robot
  parapose ik --pose 0 0 118.5 0 0 0
  parapose fk --angles 10 -5 0 0 5 -10
  parapose workspace --out out/workspace
  parapose check --trajectory thesis-experiment
  parapose simulate thesis-nonlinear --compare open-loop,thesis-ga-pid
  parapose tune thesis-nonlinear --controller pid --out out/tune
  parapose demo --out out/demo
  parapose calibrate plan --robot thesis-ruler --n 60 --out plan.csv
  parapose identify record --synthetic --out out/ident/data
  parapose runlog run.mcap --truth truth.csv

Run 'parapose COMMAND --help' for a command's options and units.
"""


# Each command name and the module that registers it, in the order `--help` lists them. A command
# line names one command, and only its module is imported: a `python -m parapose emulate robot`
# child does not pay for calibration's SciPy and Matplotlib (about a second of CPU each start).
# `tests/test_cli_commands.py` checks this table against what each module registers.
COMMAND_MODULES: dict[str, str] = {
    "robot": "robot_cmd",
    "ik": "kinematics_cmd",
    "fk": "kinematics_cmd",
    "workspace": "workspace_cmd",
    "check": "check_cmd",
    "simulate": "simulate_cmd",
    "identify": "identify_cmd",
    "tune": "tune_cmd",
    "calibrate": "calibrate_cmd",
    "emulate": "emulate_cmd",
    "tracker": "tracker_cmd",
    "stream": "stream_cmd",
    "run": "run_cmd",
    "runlog": "runlog_cmd",
    "view": "view_cmd",
    "demo": "demo_cmd",
}


def _command_of(argv: Sequence[str]) -> str | None:
    """The command an argument list names (its first non-option word), if it is one of ours."""
    word = next((arg for arg in argv if not arg.startswith("-")), None)
    return word if word in COMMAND_MODULES else None


def build_parser(argv: Sequence[str] | None = None) -> Parser:
    """The parser of the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments to be parsed: when they name a command, only that command is registered
        (its module alone imported); otherwise (none given, ``--help``, an unknown word) every
        command is, so the listing and the "invalid choice" error name them all.
    """
    # Imported here, not at the top: `main` catches a Ctrl-C during these (slow) imports.
    import importlib

    from parapose import __version__

    from .common import Parser

    chosen = None if argv is None else _command_of(argv)
    names = [chosen] if chosen is not None else list(COMMAND_MODULES)
    modules = dict.fromkeys(COMMAND_MODULES[name] for name in names)
    parser = Parser(prog="parapose", description=_DESCRIPTION, epilog=_EPILOG)
    parser.add_argument("--version", action="version", version=f"parapose {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in modules:
        importlib.import_module(f"{__package__}.{module}").register(commands)
    return parser


def _fail(message: str, code: int) -> int:
    one_line = "; ".join(part.strip() for part in message.splitlines() if part.strip())
    # The terminal may be gone (SIGHUP, a dropped SSH session): the exit code still says it.
    with contextlib.suppress(OSError):
        print(f"parapose: error: {one_line}", file=sys.stderr)
    return code


def _emit(report: Report, as_json: bool) -> None:
    from .common import to_json

    print(to_json(report.data) if as_json else report.text)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``parapose`` command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code: 0 success, 1 Parapose error, 2 usage error, 130 interrupted (Ctrl-C, at any
        moment from the imports on: one line on stderr, no traceback); a run that a signal stopped
        exits with 128 + the signal's number (130 SIGINT, 143 SIGTERM, 129 SIGHUP) after its controlled
        stop and its results.
    """
    try:
        return _run(argv)
    except KeyboardInterrupt:
        return _fail("interrupted", 130)


@contextlib.contextmanager
def _ctrl_c_held() -> Iterator[None]:
    """Hold a Ctrl-C that comes while the commands' modules import, and raise it once they have.

    An extension module interrupted in its initialisation reports the interrupt as an ``ImportError``
    (NumPy: "PyCapsule_Import could not import module"), which would read as a broken install; the
    imports take about a second, so the interrupt waits that long at most. Outside the main thread
    (where no handler can be set) nothing is held.
    """
    received: list[int] = []
    try:
        previous = signal.signal(signal.SIGINT, lambda number, _frame: received.append(number))
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if received:
        raise KeyboardInterrupt


def _run(argv: Sequence[str] | None) -> int:
    """:func:`main` without the Ctrl-C handling: imports, parses, dispatches, prints."""
    with _ctrl_c_held():
        from parapose.errors import ParaposeError

        from .common import UsageError

        arguments = sys.argv[1:] if argv is None else list(argv)
        parser = build_parser(arguments)
    try:
        args = parser.parse_args(arguments)
        report: Report = args.run(args)
        _emit(report, args.json)
    except BrokenPipeError:  # the reader of stdout went away (`parapose ... | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except SystemExit as done:  # --help and --version
        return done.code if isinstance(done.code, int) else 0
    except UsageError as error:
        return _fail(str(error), 2)
    except ParaposeError as error:
        return _fail(str(error), 1)
    except MemoryError:
        return _fail("out of memory; shorten the run (duration_s) or lower its rate", 1)
    except OSError as error:
        return _fail(f"{error.filename or ''}: {error.strerror or error}".lstrip(": "), 1)
    except Exception as error:  # a bug: still one line, but say so
        return _fail(f"internal error ({type(error).__name__}: {error}); this is a bug, please report it", 1)
    return 0 if report.failure is None else _fail(report.failure, report.exit_code)
