"""Recorded actuator experiments: the CSV format of docs/experiment-file.md and its validating loader.

One file is one experiment: one input signal applied to one or more actuators and each actuator's
measured angle, on one equally spaced time grid::

    # any comment lines first (e.g. where and when it was recorded)
    t_s,setpoint_deg,angle_deg_1,angle_deg_2,angle_deg_3
    0.000,0.0,0.012,-0.031,0.004
    0.001,0.0,0.020,-0.011,0.009
    ...

- ``t_s``: time, s, strictly increasing in equal steps.
- the input, its unit in the name: ``setpoint_deg`` / ``setpoint_rad`` (an angle setpoint through the
  actuators' built-in PD servo) or ``voltage_V`` (armature voltage, open loop).
- one ``angle_deg_<actuator>`` or ``angle_rad_<actuator>`` column per actuator (``<actuator>`` a label,
  e.g. ``1`` … ``6``): the measured shaft angle.

Inside, everything is SI (rad, V, s). Every refusal is an :class:`ExperimentFileError` with the line
number and what to change.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import ExperimentFileError, IdentificationError
from ..files.csv import Fail, check_time_step, check_width, number_cell, read_rows
from ..files.units import DEG, RAD, UNITS_OF, Unit, V
from ..ranges import EXPERIMENT_RATE_HZ, EXPERIMENT_SAMPLES

__all__ = [
    "MIN_SAMPLES",
    "Experiment",
    "as_experiments",
    "common_actuators",
    "load_experiment",
    "load_experiments",
    "pick",
    "write_experiment",
]

#: Fewest samples an experiment may have (a response needs a few hundred to say anything).
MIN_SAMPLES = 20

InputKind = Literal["setpoint", "voltage"]

#: Equal spacing tolerance of the time column, relative to the mean step.
_SPACING_RTOL = 1e-4

_INPUT_COLUMNS: dict[str, tuple[InputKind, Unit]] = {
    "setpoint_deg": ("setpoint", DEG),
    "setpoint_rad": ("setpoint", RAD),
}
_VOLTAGE = re.compile(r"^voltage_v$", re.IGNORECASE)
_ANGLE = re.compile(r"^angle_(deg|rad)_(.+)$")

#: Smallest span of a measured angle that counts as a response, rad (0.2°: four times the
#: potentiometer noise of the synthetic data, far below any useful experiment).
MIN_RESPONSE_SPAN_RAD = math.radians(0.2)


@dataclass(frozen=True)
class Experiment:
    """One recorded experiment, SI units.

    Attributes
    ----------
    name : str
        Its name (the file's stem): ``pulse``, ``sine``, ``validation`` for ``identify record``'s.
    time_s : ndarray, shape (N,)
        Equally spaced sample times, s.
    input_kind : {"setpoint", "voltage"}
        An angle setpoint through the servo, or an open-loop armature voltage.
    input : ndarray, shape (N,)
        The input, rad (setpoint) or V (voltage), held over each sample.
    actuators : tuple of str
        The actuator labels, in column order.
    angles_rad : ndarray, shape (N, A)
        The measured angles, rad, one column per actuator.
    source : str
        Where it came from (a path, or ``"synthetic"``).
    """

    name: str
    time_s: NDArray[np.float64]
    input_kind: InputKind
    input: NDArray[np.float64]
    actuators: tuple[str, ...]
    angles_rad: NDArray[np.float64]
    source: str = field(default="", compare=False)

    @property
    def dt_s(self) -> float:
        """The sample period, s."""
        return float((self.time_s[-1] - self.time_s[0]) / (self.time_s.size - 1))

    @property
    def samples(self) -> int:
        """Number of samples N."""
        return int(self.time_s.size)

    def column(self, actuator: str) -> int:
        """The column of ``actuator`` in :attr:`angles_rad`."""
        try:
            return self.actuators.index(actuator)
        except ValueError:
            raise IdentificationError(
                f"experiment {self.name!r} has no actuator {actuator!r}; it has {', '.join(self.actuators)}",
                code="unknown_actuator",
            ) from None

    def measured(self, actuator: str) -> NDArray[np.float64]:
        """The measured angle of ``actuator``, rad, shape (N,), C-contiguous."""
        return np.ascontiguousarray(self.angles_rad[:, self.column(actuator)])

    def rest_samples(self) -> int:
        """Number of leading samples before the input first changes (at least 1)."""
        changed = np.flatnonzero(self.input != self.input[0])
        return int(changed[0]) if changed.size else self.samples

    def initial_angle(self, actuator: str) -> float:
        """The model's initial angle, rad: the mean measured angle while the input has not yet changed
        (so potentiometer noise does not shift the whole simulated response); sample 0 if it changes
        at once."""
        return float(np.mean(self.measured(actuator)[: max(1, self.rest_samples())]))

    def check_excitation(self, actuator: str) -> None:
        """Refuse an experiment that cannot identify anything: a constant input, or a measured angle
        of ``actuator`` that does not move (span below :data:`MIN_RESPONSE_SPAN_RAD`)."""
        if np.ptp(self.input) == 0.0:
            raise IdentificationError(
                f"experiment {self.name!r}: the input is constant ({self.input[0]:g}); a fit needs an "
                "input that excites the actuator (a pulse, a sine)",
                code="no_excitation",
            )
        span = float(np.ptp(self.measured(actuator)))
        if span < MIN_RESPONSE_SPAN_RAD:
            raise IdentificationError(
                f"experiment {self.name!r}, actuator {actuator}: the measured angle spans only "
                f"{math.degrees(span):.3g} deg (less than {math.degrees(MIN_RESPONSE_SPAN_RAD):g} deg): the "
                "actuator did not respond; check the wiring and the input amplitude",
                code="no_excitation",
            )


def _fail(path: str) -> Fail:
    """The :class:`ExperimentFileError` of the readers of :mod:`parapose.files.csv`."""
    return lambda code, line, problem: ExperimentFileError(path, line, problem, code=code)


def _header(path: str, line: int, names: tuple[str, ...]) -> tuple[InputKind, Unit, list[tuple[str, Unit]]]:
    """Input kind and unit, and ``(actuator, unit)`` per angle column, from the header row."""
    if len(names) < 3:
        raise ExperimentFileError(
            path,
            line,
            f"the header has {len(names)} column(s) ({','.join(names)}); expected t_s, the input "
            "(setpoint_deg, setpoint_rad or voltage_V) and at least one angle_deg_<actuator> column",
            code="missing_columns",
        )
    if names[0] != "t_s":
        hint = " (time must be in seconds: t_s)" if names[0].startswith("t_") else ""
        raise ExperimentFileError(
            path, line, f"the first column is {names[0]!r}, expected t_s{hint}", code="missing_columns"
        )
    first = names[1]
    if first in _INPUT_COLUMNS:
        kind, unit = _INPUT_COLUMNS[first]
    elif _VOLTAGE.match(first):
        kind, unit = "voltage", V
    elif first.startswith(("setpoint_", "voltage_")):
        raise ExperimentFileError(
            path,
            line,
            f"unknown unit in input column {first!r}; use setpoint_deg, setpoint_rad or voltage_V",
            code="unknown_unit",
        )
    else:
        raise ExperimentFileError(
            path,
            line,
            f"the second column is {first!r}, expected the input: setpoint_deg, setpoint_rad or voltage_V",
            code="missing_columns",
        )
    angles: list[tuple[str, Unit]] = []
    for name in names[2:]:
        match = _ANGLE.match(name)
        if match is None:
            parts = name.split("_")
            written = parts[1] if name.startswith("angle_") and len(parts) >= 3 else None
            problem = f"unknown unit {written!r} in" if written else "unknown"
            raise ExperimentFileError(
                path,
                line,
                f"{problem} column {name!r}; measured angles are angle_deg_<actuator> or "
                "angle_rad_<actuator>",
                code="unknown_unit" if written else "unknown_column",
            )
        label = match.group(2)
        if any(label == other for other, _ in angles):
            raise ExperimentFileError(
                path,
                line,
                f"actuator {label!r} has two angle columns; give each one once",
                code="duplicate_column",
            )
        angles.append((label, UNITS_OF["angle"][match.group(1)]))
    return kind, unit, angles


def load_experiment(path: str | os.PathLike[str], name: str | None = None) -> Experiment:
    """Read and validate an experiment CSV file (docs/experiment-file.md).

    Raises
    ------
    ExperimentFileError
        With the line number: a missing or unknown column or unit, a row of the wrong length, a
        cell that is not a finite number, a time that repeats, decreases or is unequally spaced
        (``unequal_spacing``), a sample rate outside 1 Hz – 100 kHz (``out_of_range``), fewer than
        :data:`MIN_SAMPLES` samples (``too_short``) or more than 10⁷ (``too_long``).
    """
    where = os.fspath(path)
    fail = _fail(where)
    rows = read_rows(path, fail, missing_code="unreadable")
    if not rows:
        raise ExperimentFileError(where, None, "no header: the file is empty", code="missing_columns")
    header, data = rows[0], rows[1:]
    kind, unit, angles = _header(where, header.line, header.cells)
    values: list[list[float]] = []
    for row in data:
        check_width(row, len(header.cells), fail)
        values.append(
            [
                number_cell(cell, f"{column} = {cell!r}", row.line, fail)
                for cell, column in zip(row.cells, header.cells, strict=True)
            ]
        )
        if len(values) > 1:
            check_time_step(values[-2][0], values[-1][0], row.line, fail)
    lines = [row.line for row in data]
    header_line = header.line
    if len(values) < MIN_SAMPLES:
        raise ExperimentFileError(
            where,
            header_line,
            f"{len(values)} samples, an experiment needs at least {MIN_SAMPLES}",
            code="too_short",
        )
    if not EXPERIMENT_SAMPLES.contains(len(values)):
        raise ExperimentFileError(
            where,
            header_line,
            f"{len(values)} samples, more than the {EXPERIMENT_SAMPLES.maximum:.0e} an experiment may have; "
            "record a shorter experiment or at a lower rate",
            code="too_long",
        )
    table = np.array(values, dtype=np.float64)
    time = table[:, 0]
    steps = np.diff(time)
    dt = (time[-1] - time[0]) / (time.size - 1)
    if not EXPERIMENT_RATE_HZ.contains(1.0 / dt):
        raise ExperimentFileError(
            where,
            lines[1],
            f"t_s: a time step of {dt:g} s is a sample rate of {1.0 / dt:g} Hz; give samples at a rate "
            f"{EXPERIMENT_RATE_HZ.describe(unit='Hz')}",
            code="out_of_range",
        )
    worst = int(np.argmax(np.abs(steps - dt)))
    if abs(steps[worst] - dt) > _SPACING_RTOL * dt:
        raise ExperimentFileError(
            where,
            lines[worst + 1],
            f"time step {steps[worst]:g} s differs from the mean step {dt:g} s; the samples must be equally "
            "spaced (resample the recording onto a uniform grid)",
            code="unequal_spacing",
        )
    return Experiment(
        name=name or Path(path).stem,
        time_s=np.ascontiguousarray(time),
        input_kind=kind,
        input=np.ascontiguousarray(unit.to_si(table[:, 1])),
        actuators=tuple(label for label, _ in angles),
        angles_rad=np.column_stack(
            [angle_unit.to_si(table[:, 2 + i]) for i, (_, angle_unit) in enumerate(angles)]
        ),
        source=where,
    )


def load_experiments(directory: str | os.PathLike[str]) -> dict[str, Experiment]:
    """Every ``*.csv`` experiment of ``directory``, by name (file stem), sorted by name."""
    folder = Path(directory)
    if not folder.is_dir():
        raise IdentificationError(
            f"{folder}: not a directory; DATA is a folder of experiment CSV files "
            "(e.g. written by 'parapose identify record --synthetic --out DIR')",
            code="no_data",
        )
    files = sorted(folder.glob("*.csv"))
    if not files:
        raise IdentificationError(f"{folder}: no experiment .csv files in it", code="no_data")
    return {path.stem: load_experiment(path) for path in files}


def write_experiment(
    experiment: Experiment, path: str | os.PathLike[str], comments: tuple[str, ...] = ()
) -> Path:
    """Write ``experiment`` as CSV (time s, input deg or V, angles deg) with ``comments`` on top."""
    out = Path(path)
    if experiment.input_kind == "setpoint":
        input_name, input_values = "setpoint_deg", np.degrees(experiment.input)
    else:
        input_name, input_values = "voltage_V", experiment.input
    header = ["t_s", input_name, *(f"angle_deg_{label}" for label in experiment.actuators)]
    table = np.column_stack([experiment.time_s, input_values, np.degrees(experiment.angles_rad)])
    lines = [f"# {comment}" for comment in comments]
    lines.append(",".join(header))
    lines.extend(",".join(f"{value:.9g}" for value in row) for row in table)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


def as_experiments(data: Mapping[str, Experiment] | str | os.PathLike[str]) -> dict[str, Experiment]:
    """The experiments of ``data``: a mapping of name to :class:`Experiment` as given, or a folder of
    experiment CSV files (:func:`load_experiments`)."""
    if isinstance(data, (str, os.PathLike)):
        return load_experiments(data)
    return dict(data)


def pick(experiments: dict[str, Experiment], name: str, role: str) -> Experiment:
    """The experiment called ``name`` (used as ``role``, e.g. "the pulse response J1")."""
    if name not in experiments:
        raise IdentificationError(
            f"no experiment {name!r} for {role}; the data has {', '.join(sorted(experiments)) or 'none'} "
            "(name the file NAME.csv, or choose another with the command's option)",
            code="missing_experiment",
        )
    return experiments[name]


def common_actuators(experiments: list[Experiment], chosen: list[str] | None) -> list[str]:
    """The actuators to identify: ``chosen`` (each must be in every experiment) or those of the first
    experiment that every other one has too."""
    shared = [label for label in experiments[0].actuators if all(label in e.actuators for e in experiments)]
    if chosen is None:
        if not shared:
            raise IdentificationError(
                "the experiments have no actuator in common: "
                + "; ".join(f"{e.name}: {', '.join(e.actuators)}" for e in experiments),
                code="unknown_actuator",
            )
        return shared
    repeated = sorted({label for label in chosen if chosen.count(label) > 1})
    if repeated:
        raise IdentificationError(
            f"actuator(s) {', '.join(repeated)} chosen more than once; name each actuator once",
            code="duplicate_actuator",
        )
    for label in chosen:
        if label not in shared:
            raise IdentificationError(
                f"actuator {label!r} is not in every experiment; available: {', '.join(shared) or 'none'}",
                code="unknown_actuator",
            )
    return list(chosen)
