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

import csv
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

_INPUT_COLUMNS: dict[str, tuple[InputKind, float]] = {
    "setpoint_deg": ("setpoint", math.pi / 180.0),
    "setpoint_rad": ("setpoint", 1.0),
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


def _header(path: str, line: int, row: list[str]) -> tuple[InputKind, float, list[tuple[str, float]]]:
    """Input kind and scale, and ``(actuator, scale)`` per angle column, from the header row."""
    names = [cell.strip() for cell in row]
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
        kind, scale = _INPUT_COLUMNS[first]
    elif _VOLTAGE.match(first):
        kind, scale = "voltage", 1.0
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
    angles: list[tuple[str, float]] = []
    for name in names[2:]:
        match = _ANGLE.match(name)
        if match is None:
            parts = name.split("_")
            unit = parts[1] if name.startswith("angle_") and len(parts) >= 3 else None
            problem = f"unknown unit {unit!r} in" if unit else "unknown"
            raise ExperimentFileError(
                path,
                line,
                f"{problem} column {name!r}; measured angles are angle_deg_<actuator> or "
                "angle_rad_<actuator>",
                code="unknown_unit" if unit else "unknown_column",
            )
        label = match.group(2)
        if any(label == other for other, _ in angles):
            raise ExperimentFileError(
                path,
                line,
                f"actuator {label!r} has two angle columns; give each one once",
                code="duplicate_column",
            )
        angles.append((label, math.pi / 180.0 if match.group(1) == "deg" else 1.0))
    return kind, scale, angles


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
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except OSError as error:
        raise ExperimentFileError(
            where, None, f"cannot read the file ({error.strerror})", code="unreadable"
        ) from None
    except UnicodeDecodeError:
        raise ExperimentFileError(
            where, None, "not a UTF-8 text file; give a CSV file (docs/experiment-file.md)", code="unreadable"
        ) from None
    header: list[str] | None = None
    header_line = 0
    rows: list[list[float]] = []
    lines: list[int] = []
    for number, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        if header is None:
            header, header_line = row, number
            kind, scale, angles = _header(where, number, row)
            continue
        if len(row) != len(header):
            raise ExperimentFileError(
                where, number, f"{len(row)} values, the header has {len(header)} columns", code="wrong_length"
            )
        values = []
        for cell, column in zip(row, header, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise ExperimentFileError(
                    where, number, f"{column.strip()} = {cell.strip()!r} is not a number", code="not_a_number"
                ) from None
            if not math.isfinite(value):
                raise ExperimentFileError(
                    where,
                    number,
                    f"{column.strip()} is {cell.strip()}; every value must be finite "
                    "(drop or repair the sample)",
                    code="non_finite",
                )
            values.append(value)
        if rows:
            step = values[0] - rows[-1][0]
            if step == 0.0:
                raise ExperimentFileError(
                    where, number, f"time {values[0]:g} s repeats the previous line's", code="duplicated_time"
                )
            if step < 0.0:
                raise ExperimentFileError(
                    where,
                    number,
                    f"time {values[0]:g} s is before the previous line's {rows[-1][0]:g} s; sort by time",
                    code="non_monotonic_time",
                )
        rows.append(values)
        lines.append(number)
    if header is None:
        raise ExperimentFileError(where, None, "no header: the file is empty", code="missing_columns")
    if len(rows) < MIN_SAMPLES:
        raise ExperimentFileError(
            where,
            header_line,
            f"{len(rows)} samples, an experiment needs at least {MIN_SAMPLES}",
            code="too_short",
        )
    if not EXPERIMENT_SAMPLES.contains(len(rows)):
        raise ExperimentFileError(
            where,
            header_line,
            f"{len(rows)} samples, more than the {EXPERIMENT_SAMPLES.maximum:.0e} an experiment may have; "
            "record a shorter experiment or at a lower rate",
            code="too_long",
        )
    data = np.array(rows, dtype=np.float64)
    time = data[:, 0]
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
        input=np.ascontiguousarray(data[:, 1] * scale),
        actuators=tuple(label for label, _ in angles),
        angles_rad=data[:, 2:] * np.array([s for _, s in angles]),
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
