"""Actuator model files: per-actuator motor (and servo) parameters as TOML, SI units.

Written by ``parapose identify`` (the identified models, ``parameters.toml``) and ``identify record``
(the hidden truth, ``truth.toml``); read by :func:`load_actuator_models` and by scenario files
(``[actuators] models = "parameters.toml"``, docs/scenario-file.md)::

    kind = "nonlinear"               # or "linear"
    sign_epsilon_rad_s = 0.001       # nonlinear only: the smoothing of sgn(ω)
    lead_mm_per_rev = 40.0           # optional: a screw to the joint (or ratio = motor turns per joint turn)

    [[actuator]]
    label = "1"
    K1 = 0.986                       # linear: K, J, b, L, R
    ...
    [actuator.servo]                 # optional: the actuator's PD servo
    kp_v_per_rad = 8.46373
    kd_v_s_per_rad = 0.86471

Parameter names and units are those of :class:`~parapose.actuators.LinearMotor` and
:class:`~parapose.actuators.NonlinearMotor`; every model is validated when read.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from ..errors import InvalidInputError
from ..files.tables import Table, parse_toml, read_text
from ..files.units import ONE
from . import LinearMotor, NonlinearMotor, Servo

__all__ = [
    "ActuatorModels",
    "load_actuator_models",
    "read_transmission",
    "servo_dict",
    "write_actuator_models",
]

Motor = LinearMotor | NonlinearMotor


@dataclass(frozen=True)
class ActuatorModels:
    """Per-actuator models read from or written to an actuator model file.

    Attributes
    ----------
    kind : {"linear", "nonlinear"}
        The model of every actuator.
    labels : tuple of str
        Actuator labels, in file order.
    motors : tuple of LinearMotor or NonlinearMotor
        One per label.
    servos : tuple of (Servo or None)
        One per label: the actuator's servo if the file gives it.
    transmission : dict
        Between each motor and its joint: ``{"lead_mm_per_rev": ...}`` (a screw), ``{"ratio": ...}``
        (a gearbox) or ``{}`` (a direct drive, the thesis's cranks); docs/design.md §3b.
    """

    kind: str
    labels: tuple[str, ...]
    motors: tuple[Motor, ...]
    servos: tuple[Servo | None, ...]
    transmission: dict[str, float] = field(default_factory=dict)


def servo_dict(servo: Servo) -> dict[str, float]:
    """A servo as its ``[actuator.servo]`` table of an actuator model file, and as the servo settings
    of an identification result: SI, the unit in the key."""
    return {
        "kp_v_per_rad": servo.kp,
        "kd_v_s_per_rad": servo.kd,
        "voltage_limit_v": servo.voltage_limit,
        "derivative_filter_tau_s": servo.derivative_filter_tau,
    }


def write_actuator_models(
    path: str | os.PathLike[str],
    labels: Sequence[str],
    motors: Sequence[Motor],
    servos: Sequence[Servo | None] | None = None,
    comments: Sequence[str] = (),
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write an actuator model file; ``extra`` adds top-level keys (e.g. what was fixed)."""
    if not motors or len(labels) != len(motors):
        raise InvalidInputError("write_actuator_models: give one label per motor (at least one)")
    kind = motors[0].kind
    if any(motor.kind != kind for motor in motors):
        raise InvalidInputError("write_actuator_models: every actuator must have the same model kind")
    document: dict[str, Any] = {"kind": kind}
    if isinstance(motors[0], NonlinearMotor):
        document["sign_epsilon_rad_s"] = motors[0].sign_epsilon
    document.update(extra or {})
    rows = []
    for index, (label, motor) in enumerate(zip(labels, motors, strict=True)):
        row: dict[str, Any] = {"label": str(label)}
        row.update({name: float(value) for name, value in zip(motor.names, motor.to_array(), strict=True)})
        servo = servos[index] if servos is not None else None
        if servo is not None:
            row["servo"] = servo_dict(servo)
        rows.append(row)
    document["actuator"] = rows
    header = "".join(f"# {line}\n" for line in comments)
    out = Path(path)
    out.write_text(header + tomli_w.dumps(document), encoding="utf-8")
    return out


def _fail(path: str, message: str, code: str = "actuator_models") -> InvalidInputError:
    return InvalidInputError(f"{path}: {message}", code=code)


def load_actuator_models(path: str | os.PathLike[str]) -> ActuatorModels:
    """Read and validate an actuator model file (see the module documentation).

    Raises
    ------
    InvalidInputError
        Unreadable file, TOML syntax, unknown kind, a missing, unknown or invalid parameter.
    """
    where = os.fspath(path)

    def refusal(code: str, message: str) -> InvalidInputError:
        return _fail(where, message, code)

    # A missing file keeps its code ``unreadable`` (scenarios pass it on as the models key's code).
    text = read_text(path, "actuator model", refusal, encoding="utf-8-sig", missing_code="unreadable")
    document = parse_toml(text, refusal)
    kind = document.get("kind")
    if kind not in ("linear", "nonlinear"):
        raise _fail(where, f'kind is {kind!r}; give kind = "linear" or "nonlinear"')
    cls: type[LinearMotor] | type[NonlinearMotor] = LinearMotor if kind == "linear" else NonlinearMotor
    rows = document.get("actuator")
    if not isinstance(rows, list) or not rows:
        raise _fail(where, "no [[actuator]] tables; give one per actuator")
    epsilon = document.get("sign_epsilon_rad_s", NonlinearMotor().sign_epsilon)
    transmission = _file_transmission(document, where)
    labels, motors, servos = [], [], []
    for index, row in enumerate(rows):
        if not isinstance(row, dict):
            raise _fail(where, f"actuator {index + 1}: expected a table ([[actuator]]), got {row!r}")
        label = str(row.get("label", index + 1))
        if label in labels:
            raise _fail(where, f"actuator {label} is given twice; give each actuator one [[actuator]] table")
        missing = [name for name in cls.names if name not in row]
        unknown = sorted(set(row) - {*cls.names, "label", "servo"})
        if missing or unknown:
            detail = f"missing {', '.join(missing)}" if missing else f"unknown keys {', '.join(unknown)}"
            raise _fail(where, f"actuator {label}: {detail} (a {kind} motor has {', '.join(cls.names)})")
        values = [row[name] for name in cls.names]
        try:
            motor: Motor = (
                LinearMotor.from_array(values)
                if kind == "linear"
                else NonlinearMotor.from_array(values, sign_epsilon=epsilon)
            )
            servo_row = row.get("servo")
            if servo_row is not None and not isinstance(servo_row, dict):
                problem = f"servo must be a table ([actuator.servo]), got {servo_row!r}"
                raise _fail(where, f"actuator {label}: {problem}")
            servo = (
                None
                if servo_row is None
                else Servo(
                    kp=servo_row["kp_v_per_rad"],
                    kd=servo_row["kd_v_s_per_rad"],
                    voltage_limit=servo_row.get("voltage_limit_v", Servo().voltage_limit),
                    derivative_filter_tau=servo_row.get(
                        "derivative_filter_tau_s", Servo().derivative_filter_tau
                    ),
                )
            )
        except InvalidInputError as error:
            raise _fail(where, f"actuator {label}: {error}", error.code) from None
        except KeyError as error:
            raise _fail(where, f"actuator {label}: servo needs {error.args[0]}") from None
        labels.append(label)
        motors.append(motor)
        servos.append(servo)
    return ActuatorModels(kind, tuple(labels), tuple(motors), tuple(servos), transmission)


def _file_transmission(document: Mapping[str, Any], where: str) -> dict[str, float]:
    """The file's ``lead_mm_per_rev`` or ``ratio`` (at most one, a finite number other than 0)."""
    given = {key: document[key] for key in ("lead_mm_per_rev", "ratio") if key in document}
    if len(given) > 1:
        raise _fail(where, "give either lead_mm_per_rev (a screw) or ratio (a gearbox), not both")
    for key, value in given.items():
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or value == 0
        ):
            raise _fail(where, f"{key} = {value!r}: give a finite number other than 0 (e.g. 40 mm/rev)")
    return {key: float(value) for key, value in given.items()}


def read_transmission(table: Table, models: ActuatorModels | None = None) -> dict[str, float]:
    """``[actuators] lead_mm_per_rev`` (a screw) or ``ratio`` (a gearbox), at most one; neither: the
    ``models`` file's, else a direct drive (docs/scenario-file.md; docs/design.md §3b "Actuator")."""
    if table.has("lead_mm_per_rev") and table.has("ratio"):
        raise table.error("ratio", "conflicting_keys", "give either lead_mm_per_rev or ratio, not both")
    for key in ("lead_mm_per_rev", "ratio"):
        if table.has(key):
            value = table.number(key, ONE, fix="give a finite number other than 0 (negative reverses)")
            if value == 0.0:
                raise table.error(
                    key, "out_of_range", "0 drives nothing; give e.g. 40 (mm/rev) or 10 (ratio)"
                )
            return {key: value}
    return {} if models is None else dict(models.transmission)
