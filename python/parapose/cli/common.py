"""What every command shares: the parser class, the robot resolver, units at the edge, output.

The CLI speaks mm and degrees; everything behind it is SI. The conversions happen here, once.
Every command returns a :class:`Report`; :func:`parapose.cli.main.main` prints it as text or as one
JSON document (:func:`to_json`) and turns its ``failure`` into exit code 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import json
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from numpy.typing import ArrayLike, NDArray

from parapose.errors import RobotConfigError
from parapose.robot.kinds import all_preset_names, load_any_robot
from parapose.robot.robot import Robot
from parapose.robot.robot_file import preset_names
from parapose.robot.stewart import StewartRobot

__all__ = [
    "POSE_HELP",
    "POSE_METAVAR",
    "Parser",
    "Report",
    "UsageError",
    "add_cluster_arguments",
    "add_common_arguments",
    "add_ga_arguments",
    "add_pose_option",
    "finite_float",
    "format_table",
    "load_robot",
    "output_dir",
    "pose_from_cli",
    "pose_json",
    "pose_text",
    "pose_to_cli",
    "to_json",
    "to_jsonable",
]

POSE_METAVAR = ("X", "Y", "Z", "A", "B", "G")
POSE_HELP = (
    "x y z in mm, alpha beta gamma in deg (fixed-axis roll/pitch/yaw, R = Rz(gamma) Ry(beta) Rx(alpha))"
)


class UsageError(Exception):
    """The command line is wrong (exit code 2)."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are exceptions, so that ``main`` prints them as one line."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """Raise :class:`UsageError` naming the command whose help explains the usage, with the
        nearest sub-command, choice or option for a typo (``simulat`` -> did you mean 'simulate'?)."""
        raise UsageError(f"{message}{self._suggestion(message)} (see '{self.prog} --help')")

    def _suggestion(self, message: str) -> str:
        """``"; did you mean 'x'?"`` for the word ``message`` refuses, among what exists, or ``""``."""
        choice = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if choice is not None:
            word, allowed = choice.group(1), re.findall(r"'([^']*)'", choice.group(2))
        else:
            unknown = re.search(r"unrecognized arguments: (\S+)", message)
            if unknown is None or not unknown.group(1).startswith("-"):
                return ""
            word, allowed = unknown.group(1).split("=")[0], sorted(self._options())
        close = difflib.get_close_matches(word, allowed, n=1, cutoff=0.6)
        return f"; did you mean '{close[0]}'?" if close else ""

    def _options(self) -> set[str]:
        """The option strings of this parser and of its sub-commands' (argparse reports an unknown
        option of a sub-command from the top-level parser)."""
        options = set(self._option_string_actions)
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                for parser in action._name_parser_map.values():
                    options |= parser._options() if isinstance(parser, Parser) else set()
        return options


@dataclasses.dataclass(frozen=True)
class Report:
    """The outcome of a command.

    Attributes
    ----------
    data : dict
        The JSON document (``--json``), CLI units (mm, deg) with the unit in every key.
    text : str
        The same for people.
    failure : str or None
        Why the command exits with a non-zero code although it produced a result (an unreachable
        row, an infeasible trajectory, a run that stopped); None on success.
    exit_code : int
        The code it exits with when ``failure`` is set: 1, or 128 + the signal's number for a run a
        signal stopped (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP, as a shell reports a signal).
    """

    data: dict[str, Any]
    text: str
    failure: str | None = None
    exit_code: int = 1


# --- arguments -----------------------------------------------------------------------------------


def finite_float(text: str) -> float:
    """``argparse`` type: a finite float (NaN and inf are usage errors)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


def integer(text: str) -> int:
    """``argparse`` type: an integer (what :func:`count` and the seeds check the range of)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def count(text: str) -> int:
    """``argparse`` type: a whole number >= 1 (a population, a number of poses)."""
    value = integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} must be >= 1")
    return value


def seed(text: str) -> int:
    """``argparse`` type: a seed in ``[0, 2**32)`` (what NumPy's and the core's generators all take)."""
    value = integer(text)
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"{text} is outside [0, 2**32); give a seed >= 0")
    return value


def probability(text: str) -> float:
    """``argparse`` type: a finite number in [0, 1] (a crossover or mutation rate)."""
    value = finite_float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is not a probability in [0, 1]")
    return value


def add_common_arguments(
    parser: argparse.ArgumentParser, *, robot: bool = True, any_kind: bool = False
) -> None:
    """Add ``--robot ROBOT`` (when ``robot``; ``any_kind``: the command takes a 6-UPS robot too) and
    ``--json`` to a command's parser."""
    if robot:
        names = all_preset_names() if any_kind else preset_names()
        kind = " of either kind" if any_kind else ""
        parser.add_argument(
            "--robot",
            default="thesis",
            metavar="ROBOT",
            help=f"preset name ({', '.join(names)}) or path to a .toml robot file{kind} (default: thesis)",
        )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON document on stdout and nothing else"
    )


def add_feasibility_limits(parser: argparse.ArgumentParser) -> None:
    """Add ``--min-margin`` and ``--max-condition``: the thresholds that make a pose feasible."""
    parser.add_argument(
        "--min-margin", type=finite_float, default=0.0, metavar="M", help="smallest leg margin (default 0)"
    )
    parser.add_argument(
        "--max-condition",
        type=finite_float,
        default=float("inf"),
        metavar="C",
        help="largest condition number (default: no limit)",
    )


def add_pose_option(parser: Any, flag: str, help_text: str = POSE_HELP) -> None:
    """Add ``flag X Y Z A B G`` to ``parser`` (or to a group of it): a pose in the CLI's units (mm,
    deg; :data:`POSE_HELP`), read by :func:`pose_from_cli`; ``help_text`` says which pose."""
    parser.add_argument(flag, nargs=6, type=finite_float, metavar=POSE_METAVAR, help=help_text)


def add_ga_arguments(
    parser: argparse.ArgumentParser,
    *,
    population: int,
    generations: int,
    crossover: float,
    mutation: float,
    seed_help: str,
) -> None:
    """Add the genetic algorithm's settings (``parapose.optimize.genetic``) with these defaults:
    ``--pop``, ``--generations``, ``--crossover`` (SBX, per mating), ``--mutation`` (per variable),
    ``--seed`` (its help ``seed_help``)."""
    parser.add_argument(
        "--pop", type=count, default=population, metavar="N", help=f"population size (default {population})"
    )
    parser.add_argument(
        "--generations",
        type=count,
        default=generations,
        metavar="N",
        help=f"generations (default {generations})",
    )
    parser.add_argument(
        "--crossover",
        type=probability,
        default=crossover,
        metavar="P",
        help=f"SBX crossover probability (default {crossover})",
    )
    parser.add_argument(
        "--mutation",
        type=probability,
        default=mutation,
        metavar="P",
        help=f"mutation probability per variable (default {mutation})",
    )
    parser.add_argument("--seed", type=seed, default=0, metavar="N", help=seed_help)


def add_cluster_arguments(parser: argparse.ArgumentParser) -> None:
    """Add where populations are evaluated (``parapose.optimize.parallel.cluster``): ``--dask
    ADDRESS`` or ``--workers N`` (a local cluster), at most one; default in process."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--dask", metavar="ADDRESS", help="evaluate populations on this Dask scheduler (tcp://host:8786)"
    )
    where.add_argument("--workers", type=count, metavar="N", help="start a local Dask cluster of N workers")


def load_robot(name_or_path: str) -> Robot:
    """The 6-RSS robot named by a CLI argument: a preset name, else a path to a ``.toml`` robot file.

    Raises
    ------
    RobotConfigError
        Unknown preset (with the available names), missing or malformed file; ``wrong_kind``: a
        6-UPS robot, which this command does not take yet.
    """
    robot = load_any_robot(name_or_path)
    if isinstance(robot, StewartRobot):
        raise RobotConfigError(
            f'robot {name_or_path!r} is a 6-UPS (kind = "ups") robot; this command takes 6-RSS robots '
            f'({", ".join(preset_names())} or a kind = "rss" file) for now; robot show|export, workspace, '
            "check, ik, fk and calibrate take either kind",
            code="wrong_kind",
        )
    return robot


def output_dir(path: str | os.PathLike[str]) -> Path:
    """Create (with parents) and return the output directory ``path``."""
    out = Path(path)
    out.mkdir(parents=True, exist_ok=True)
    return out


# --- units at the edge -----------------------------------------------------------------------------


def pose_from_cli(values: ArrayLike) -> NDArray[np.float64]:
    """Poses (..., 6) from mm and deg to m and rad, converted as :mod:`parapose.files.posecsv` reads them."""
    pose = np.array(values, dtype=np.float64)
    pose[..., :3] /= 1e3
    pose[..., 3:] = np.radians(pose[..., 3:])
    return pose


def pose_to_cli(poses: ArrayLike) -> NDArray[np.float64]:
    """Poses (..., 6) from m and rad to mm and deg."""
    pose = np.array(poses, dtype=np.float64)
    pose[..., :3] *= 1e3
    pose[..., 3:] = np.degrees(pose[..., 3:])
    return pose


def pose_json(pose: ArrayLike) -> dict[str, list[float]]:
    """A pose (6,) m and rad as ``{"position_mm": [x, y, z], "orientation_deg": [alpha, beta, gamma]}``."""
    values = pose_to_cli(pose)
    return {"position_mm": values[:3].tolist(), "orientation_deg": values[3:].tolist()}


def pose_text(pose: ArrayLike) -> str:
    """A pose (6,) m and rad as ``(x, y, z) mm, (alpha, beta, gamma) deg`` with 4 decimals."""
    values = np.round(pose_to_cli(pose), 4) + 0.0  # + 0.0 turns -0.0 into 0.0
    return f"({', '.join(f'{v:g}' for v in values[:3])}) mm, ({', '.join(f'{v:g}' for v in values[3:])}) deg"


# --- output ------------------------------------------------------------------------------------------


def to_jsonable(value: Any) -> Any:
    """``value`` with NumPy arrays and scalars, tuples, paths and dataclasses turned into JSON types.

    Non-finite floats (inf at a singularity, NaN for an unreachable leg) become ``None``.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_jsonable(dataclasses.asdict(value))
    if isinstance(value, dict):
        return {str(key): to_jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [to_jsonable(item) for item in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def to_json(value: Any) -> str:
    """One JSON document (indented) of ``value``, via :func:`to_jsonable`."""
    return json.dumps(to_jsonable(value), indent=2, allow_nan=False)


_SIGNIFICANT_DIGITS = 10
"""Digits of a float cell; callers round to the precision they mean."""


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (float, np.floating)):
        return f"{value + 0.0:.{_SIGNIFICANT_DIGITS}g}"  # + 0.0 turns -0.0 into 0.0
    if isinstance(value, (list, tuple, np.ndarray)):
        return "(" + ", ".join(_cell(item) for item in value) + ")"
    return str(value)


def format_table(
    header: Sequence[str] | None, rows: Sequence[Sequence[Any]], title: str | None = None
) -> str:
    """A plain-text table: with a header, the first column left-aligned and the others right-aligned.

    Parameters
    ----------
    header : sequence of str, or None
        Column titles (with units); None for a key/value block (all columns left-aligned).
    rows : sequence of sequences
        Cells: strings as given, floats with up to 10 significant digits (round them first),
        sequences as ``(a, b, c)``, None as ``-``, booleans as yes/no.
    title : str, optional
        A line above the table.
    """
    lines = [[_cell(cell) for cell in row] for row in rows]
    if header is not None:
        lines.insert(0, list(header))
    widths = [max(len(line[col]) for line in lines if col < len(line)) for col in range(max(map(len, lines)))]

    def align(col: int, cell: str) -> str:
        return cell.ljust(widths[col]) if col == 0 or header is None else cell.rjust(widths[col])

    rendered = ["  ".join(align(col, cell) for col, cell in enumerate(line)).rstrip() for line in lines]
    if header is not None:
        rendered.insert(1, "  ".join("-" * width for width in widths))
    return "\n".join(([title] if title else []) + rendered)
