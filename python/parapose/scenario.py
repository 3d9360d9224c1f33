"""Simulation scenarios and controller files (TOML): parsing, validation, presets.

A **scenario** (``docs/scenario-file.md``) is the data of one closed-loop experiment of the digital
twin: the plant robot and the controller's model robot, the trajectory, the plant's six actuators,
the pose feedback (ideal or a tracker), measurement noise, step pose disturbances, the simulation
step, the metrics window, the seed, and optionally the thesis's published figures to compare with.
Files give units in every key (``latency_ms``, ``offset_mm``); :class:`Scenario` holds SI values.
Presets live in ``parapose/scenarios/*.toml``: :func:`list_scenarios`, :meth:`Scenario.preset`.

A **controller** is a preset of the core (:func:`list_controllers`), a TOML file with a
``[controller]`` table (``kind = "pid"``, ``kp = …``: the core's controller configuration, SI, as the
tuner writes it), or the same table as a dict; :func:`load_controller` resolves any of them and has
the core validate it.

Every refusal is a :class:`ScenarioError` with a stable ``code`` (``toml_syntax``, ``unknown_key``,
``missing_key``, ``wrong_type``, ``wrong_length``, ``non_finite``, ``out_of_range``,
``unknown_choice``, ``unknown_preset``, ``unknown_robot``, ``unknown_controller``,
``invalid_controller``, ``file_not_found``, ``unreadable``, ``bad_trajectory``), the ``field`` as
written in the file (``"feedback.latency_ms"``, ``"disturbances[1].time_s"``) and a message that
says what to change.
"""

from __future__ import annotations

import difflib
import math
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .actuator_models import ActuatorModels, load_actuator_models
from .actuators import MAX_SPREAD
from .config import preset_names
from .errors import InvalidInputError, ParaposeError, RobotConfigError
from .ranges import (
    LATENCY_S,
    MAX_SIMULATION_SAMPLES,
    RUN_DURATION_S,
    SIMULATION_STEP_S,
    TRACKER_RATE_HZ,
    Range,
    too_many_samples,
)
from .robot.robot import Robot
from .sim.trajectory import Trajectory, load_trajectory_csv, thesis_names, thesis_trajectory

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib  # type: ignore[import-not-found, unused-ignore]

__all__ = [
    "ControllerConfig",
    "Disturbance",
    "Reference",
    "Scenario",
    "ScenarioError",
    "TrackerFeedback",
    "controller_preset_names",
    "list_controllers",
    "list_scenarios",
    "load_controller",
    "load_scenario",
]


class ScenarioError(ParaposeError, ValueError):
    """A scenario or controller (file, preset or dict) is malformed or refers to something unknown.

    Attributes
    ----------
    field : str or None
        The offending key as written in the file, e.g. ``"feedback.latency_ms"``.
    source : str or None
        The file or preset the scenario or controller came from.
    """

    code = "scenario"

    def __init__(
        self, message: str, *, field: str | None = None, source: str | None = None, code: str | None = None
    ) -> None:
        super().__init__((f"{source}: " if source else "") + message, code=code)
        self.field = field
        self.source = source


# --- reading TOML tables key by key ---------------------------------------------------------------


@dataclass(frozen=True)
class _Unit:
    """A file unit: its name (as in the key) and the conversion of a value to SI."""

    name: str
    to_si: Callable[[float], float]


_ONE = _Unit("", float)
_S = _Unit("s", float)
_HZ = _Unit("Hz", float)
_MS = _Unit("ms", lambda value: value / 1e3)
_MM = _Unit("mm", lambda value: value / 1e3)
_MRAD = _Unit("mrad", lambda value: value / 1e3)
_MM2 = _Unit("mm²", lambda value: value / 1e6)
_MRAD2 = _Unit("mrad²", lambda value: value / 1e6)
_DEG = _Unit("deg", math.radians)
_PERCENT = _Unit("%", lambda value: value / 100.0)

_REQUIRED: Any = object()
"""Default of a key that must be given."""

_TOML_TYPES = {bool: "a boolean", str: "a string", int: "an integer", float: "a number", list: "an array"}


def _kind(value: object) -> str:
    """The TOML type of ``value`` for messages ("a string ('x')", "a table")."""
    if isinstance(value, dict):
        return "a table"
    return f"{_TOML_TYPES.get(type(value), type(value).__name__)} ({value!r})"


def _suggestion(word: str, allowed: list[str]) -> str:
    """``"; did you mean 'x'?"`` for the allowed word closest to ``word``, else ``""``."""
    close = difflib.get_close_matches(word, allowed, n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


class _Table:
    """A TOML table read key by key: typed getters that name the field, :meth:`finish` refuses the rest.

    A getter returns its ``default`` unchanged (already SI) when the key is absent, and raises
    ``missing_key`` when there is no default.
    """

    def __init__(self, value: object, path: str, source: str, header: str = "") -> None:
        self.path, self.source = path, source
        if not isinstance(value, dict):
            raise self.error("", "wrong_type", f"expected a table, got {_kind(value)}; write it as {header}")
        self._values: dict[str, Any] = value
        self._read: list[str] = []

    def field(self, key: str) -> str:
        """The dotted path of ``key`` in the file."""
        return f"{self.path}.{key}" if self.path and key else self.path or key

    def error(self, key: str, code: str, problem: str) -> ScenarioError:
        """A :class:`ScenarioError` about ``key`` of this table."""
        field = self.field(key)
        return ScenarioError(
            f"{field or 'file'}: {problem}", field=field or None, source=self.source, code=code
        )

    def has(self, key: str) -> bool:
        """Whether the table sets ``key``."""
        return key in self._values

    def _get(self, key: str, default: Any, fix: str) -> tuple[bool, Any]:
        """``(present, value)``; ``missing_key`` when absent without a default."""
        self._read.append(key)
        if key in self._values:
            return True, self._values[key]
        if default is _REQUIRED:
            unread = [name for name in self._values if name not in self._read]
            close = difflib.get_close_matches(key, unread, n=1, cutoff=0.5)
            found = f"; the table has '{close[0]}': did you mean '{key}'?" if close else ""
            raise self.error(key, "missing_key", "missing" + (f"; {fix}" if fix else "") + found)
        return False, default

    def text(
        self, key: str, default: Any = _REQUIRED, choices: list[str] | None = None, fix: str = ""
    ) -> Any:
        """A string (one of ``choices`` when given)."""
        present, value = self._get(key, default, fix)
        if not present:
            return value
        if not isinstance(value, str):
            raise self.error(
                key, "wrong_type", f'expected a string, got {_kind(value)}; write it in quotes: "..."'
            )
        if choices is not None and value not in choices:
            listed = ", ".join(f'"{choice}"' for choice in choices)
            raise self.error(
                key, "unknown_choice", f"{value!r} is not one of {listed}{_suggestion(value, choices)}"
            )
        return value

    def boolean(self, key: str, default: bool) -> bool:
        """``true`` or ``false``."""
        present, value = self._get(key, default, "")
        if present and not isinstance(value, bool):
            raise self.error(key, "wrong_type", f"expected true or false, got {_kind(value)}")
        return bool(value)

    def integer(self, key: str, default: int, *, within: Range | None = None) -> int:
        """An integer in ``[0, 2**64)`` (a seed), or in ``within`` (a count)."""
        present, value = self._get(key, default, "")
        if present and (isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**64):
            raise self.error(key, "wrong_type", f"expected an integer in [0, 2**64), got {_kind(value)}")
        if present and within is not None and not within.contains(value):
            raise self.error(
                key, "out_of_range", f"{value} is out of range; give an integer {within.describe()}"
            )
        return int(value)

    def _number(self, key: str, value: object, unit: _Unit, what: str) -> float:
        """A finite number (not a boolean) in file units."""
        phrase = f" ({unit.name})" if unit.name else ""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, "wrong_type", f"{what} must be a number{phrase}, got {_kind(value)}")
        if not math.isfinite(value):
            raise self.error(key, "non_finite", f"{what} is {value}; give a finite number{phrase}")
        return float(value)

    def number(
        self,
        key: str,
        unit: _Unit,
        default: Any = _REQUIRED,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
        within: Range | None = None,
        fix: str = "",
    ) -> float:
        """A finite number, range-checked in file units (``minimum``, ``maximum``, ``positive``) or
        against a sizing range of :mod:`parapose.ranges` (SI, ``within``), returned in SI."""
        present, value = self._get(key, default, fix)
        if not present:
            return float(value)
        number = self._number(key, value, unit, "value")
        if within is not None and not within.contains(unit.to_si(number)):
            with_unit = f" {unit.name}" if unit.name else ""
            limits = within.describe(1.0 / unit.to_si(1.0), unit.name)
            raise self.error(
                key, "out_of_range", f"{number:g}{with_unit} is out of range; give a value {limits}"
            )
        if (
            (positive and number <= 0)
            or (minimum is not None and number < minimum)
            or (maximum is not None and number > maximum)
        ):
            rules = ["> 0" if positive else "", "" if minimum is None else f">= {minimum:g}"]
            rules.append("" if maximum is None else f"<= {maximum:g}")
            rule = " and ".join(part for part in rules if part)
            with_unit = f" {unit.name}" if unit.name else ""
            raise self.error(
                key, "out_of_range", f"{number:g}{with_unit} is out of range; give {rule}{with_unit}"
            )
        return unit.to_si(number)

    def numbers(self, key: str, length: int, unit: _Unit, default: Any = _REQUIRED) -> tuple[float, ...]:
        """An array of exactly ``length`` finite numbers in file units, returned in SI."""
        present, value = self._get(key, default, "")
        if not present:
            return tuple(value)
        if not isinstance(value, list):
            raise self.error(
                key, "wrong_type", f"expected an array of {length} numbers ({unit.name}), got {_kind(value)}"
            )
        if len(value) != length:
            raise self.error(
                key, "wrong_length", f"has {len(value)} values, needs exactly {length} ({unit.name})"
            )
        return tuple(
            unit.to_si(self._number(key, item, unit, f"element {i}")) for i, item in enumerate(value)
        )

    def table(self, key: str, required: bool = False) -> _Table:
        """The sub-table ``[path.key]`` (an empty one when absent and not ``required``)."""
        header = f"[{self.field(key)}]"
        _, value = self._get(key, _REQUIRED if required else {}, f"add a {header} table")
        return _Table(value, self.field(key), self.source, header)

    def tables(self, key: str) -> list[_Table]:
        """The array of tables ``[[path.key]]`` (empty when absent)."""
        _, value = self._get(key, [], "")
        header = f"[[{self.field(key)}]]"
        if not isinstance(value, list):
            raise self.error(
                key, "wrong_type", f"expected an array of tables, got {_kind(value)}; write {header}"
            )
        return [_Table(item, f"{self.field(key)}[{i}]", self.source, header) for i, item in enumerate(value)]

    def raw(self) -> dict[str, Any]:
        """The whole table as parsed (for a consumer that checks its keys itself)."""
        self._read.extend(self._values)
        return dict(self._values)

    def finish(self, problem: str | None = None) -> None:
        """Refuse the first key no getter read (``unknown_key``: ``problem``, or the closest known key)."""
        for key in self._values:
            if key not in self._read:
                hint = _suggestion(key, self._read) or f"; known keys: {', '.join(self._read)}"
                raise self.error(key, "unknown_key", problem or f"unknown key{hint}")


def _parse_toml(text: str, source: str) -> _Table:
    """The document's root table; a syntax error names tomllib's line and column."""
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(
            f"invalid TOML: {error}; fix the syntax there (see https://toml.io)",
            source=source,
            code="toml_syntax",
        ) from None
    return _Table(document, "", source)


def _read_text(path: str | os.PathLike[str], what: str) -> str:
    """The UTF-8 text of a scenario or controller file."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(
            f"{what} file not found; check the path", source=str(path), code="file_not_found"
        ) from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(
            f"cannot read the {what} file ({error}); give a readable UTF-8 TOML file",
            source=str(path),
            code="unreadable",
        ) from None


def _looks_like_path(text: str) -> bool:
    return text.endswith(".toml") or os.sep in text or "/" in text or Path(text).is_file()


# --- scenario parts --------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrackerFeedback:
    """The pose tracker the controller reads (the thesis's C-Track: 29 Hz, 35 ms, σ 0.03 mm / 0.05 mrad).

    Attributes
    ----------
    rate_hz : float
        Frame rate, Hz.
    latency_s : float
        Delay from capture to delivery, s.
    position_sigma_m, angle_sigma_rad : float
        Standard deviation of the white noise on x, y, z (m) and on the angles (rad).
    dropout_probability : float
        Probability that a frame is lost, in ``[0, 1]``.
    """

    rate_hz: float
    latency_s: float
    position_sigma_m: float
    angle_sigma_rad: float
    dropout_probability: float


@dataclass(frozen=True)
class Disturbance:
    """A step pose disturbance: from ``time_s`` on, ``offset`` is added to the plant's pose.

    Attributes
    ----------
    time_s : float
        Time of the step, s.
    offset : tuple of 6 float
        ``(dx, dy, dz, dalpha, dbeta, dgamma)``, m and rad; steps add up.
    """

    time_s: float
    offset: tuple[float, ...]


@dataclass(frozen=True)
class Reference:
    """Published figures to print beside a simulated comparison (e.g. the thesis's table 4.2).

    Attributes
    ----------
    label : str
        Where the figures come from, e.g. ``"thesis table 4.2, with controller"``.
    controller : str or None
        The controller the row compares with (a preset name), if any.
    against : {"true", "measured"}
        Whether the figures are errors of the true pose or of the measured (tracker) pose.
    steady_state, nitae : tuple of 6 float
        Steady-state error and normalised ITAE per axis, m and rad; NaN where not published.
    itae : tuple of 6 float
        ITAE per axis, m·s² and rad·s²; NaN where not published.
    """

    label: str
    controller: str | None
    against: str
    steady_state: tuple[float, ...]
    nitae: tuple[float, ...]
    itae: tuple[float, ...] = (math.nan,) * 6


_NOT_GIVEN = (math.nan,) * 3


@dataclass(frozen=True, eq=False)
class Scenario:
    """One closed-loop experiment of the digital twin, validated, SI units.

    Build one with :meth:`preset`, :meth:`from_toml`, :meth:`from_toml_string` or
    :func:`load_scenario`; run it with :func:`parapose.simulate`.

    Attributes
    ----------
    name, description, source : str
        Name (default: the file's stem), one-line description, and where it came from.
    plant : Robot
        The robot that moves (its forward kinematics gives the true pose).
    model : Robot
        The controller's robot (inverse kinematics of the setpoint and of the estimate).
    trajectory_name : str
        A thesis trajectory name or the CSV file's path.
    duration_s : float
        Length of a run, s.
    motor_kind : {"linear", "nonlinear"}
        The nominal motor model of the six actuators.
    spread : float
        Relative spread (one standard deviation) of the six actuators' parameters.
    actuator_seed : int
        Seed of that spread (and of the zero offsets): the same plant on every run.
    motor_models : ActuatorModels or None
        The six actuators' own models (``[actuators] models = "file.toml"``, e.g. identified ones)
        instead of a spread; None for the spread.
    zero_offset_bound : float
        The potentiometers' zero offsets are drawn uniformly within ±this, rad (0: none).
    feedback : TrackerFeedback or None
        The tracker; None for ideal feedback (the true pose at the same sample).
    position_noise_variance_m2, angle_noise_variance_rad2 : float
        White measurement noise added to the estimate every step, m² and rad².
    disturbances : tuple of Disturbance
        Step pose disturbances.
    step_s : float
        Simulation step, s.
    steady_state_fraction : float
        The final fraction of the run over which the steady-state error is taken.
    max_lag_s : float
        Search range of the lag estimate, s.
    seed : int
        Seed of the tracker and measurement noise (the actuators have their own).
    references : tuple of Reference
        Published figures to print beside a comparison (``parapose simulate --compare``).
    csv_trajectory : Trajectory or None
        The CSV trajectory resampled on the step grid; None for a thesis trajectory.
    """

    name: str
    description: str
    source: str
    plant: Robot
    model: Robot
    trajectory_name: str
    duration_s: float
    motor_kind: str
    spread: float
    actuator_seed: int
    zero_offset_bound: float
    feedback: TrackerFeedback | None
    position_noise_variance_m2: float
    angle_noise_variance_rad2: float
    disturbances: tuple[Disturbance, ...]
    step_s: float
    steady_state_fraction: float
    max_lag_s: float
    seed: int
    references: tuple[Reference, ...]
    csv_trajectory: Trajectory | None = field(default=None, repr=False)
    motor_models: ActuatorModels | None = field(default=None, repr=False)

    # --- construction ------------------------------------------------------------------------

    @classmethod
    def preset(cls, name: str) -> Scenario:
        """The built-in scenario ``name`` (see :func:`list_scenarios`)."""
        presets = _presets()
        if name not in presets:
            raise ScenarioError(
                f"unknown scenario preset {name!r}; available: {', '.join(sorted(presets))}"
                f"{_suggestion(name, list(presets))}",
                code="unknown_preset",
            )
        return cls.from_toml_string(presets[name].read_text(encoding="utf-8"), f"preset '{name}'", name=name)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Scenario:
        """The scenario of the TOML file at ``path``; relative paths in it are relative to its folder."""
        text = _read_text(path, "scenario")
        return cls.from_toml_string(text, str(path), base_dir=Path(path).parent, name=Path(path).stem)

    @classmethod
    def from_toml_string(
        cls,
        text: str,
        source: str = "<string>",
        *,
        base_dir: str | os.PathLike[str] | None = None,
        name: str = "scenario",
    ) -> Scenario:
        """The scenario of TOML ``text``.

        Parameters
        ----------
        text : str
            The file's content (format: ``docs/scenario-file.md``).
        source : str
            Where it came from, for messages.
        base_dir : path-like, optional
            Folder that relative robot and CSV paths are relative to (default: the working folder).
        name : str
            Name when ``[scenario] name`` is not given.

        Raises
        ------
        ScenarioError
            Naming the field and what to change.
        """
        return _parse(_parse_toml(text, source), Path(base_dir or "."), name)

    # --- derived -------------------------------------------------------------------------------

    def trajectory(self, duration_s: float | None = None) -> Trajectory:
        """The setpoint trajectory on the step grid, ``round(duration / step) + 1`` samples.

        Parameters
        ----------
        duration_s : float, optional
            Length, s (default :attr:`duration_s`); a CSV trajectory can only be shortened.

        Raises
        ------
        InvalidInputError
            ``invalid_duration``: a duration that is not in (0, 24 h], or longer than the CSV file;
            ``too_many_samples``: more than :data:`~parapose.ranges.MAX_SIMULATION_SAMPLES` steps.
        """
        duration = self.duration_s if duration_s is None else float(duration_s)
        if not RUN_DURATION_S.contains(duration):
            raise InvalidInputError(
                f"duration: {duration_s!r} s, must be {RUN_DURATION_S.describe(unit='s')}",
                code="invalid_duration",
            )
        problem = too_many_samples(duration, 1.0 / self.step_s, MAX_SIMULATION_SAMPLES)
        if problem is not None:
            raise InvalidInputError(f"duration: {problem}", code="too_many_samples")
        if self.csv_trajectory is None:
            return thesis_trajectory(self.trajectory_name, duration, 1.0 / self.step_s)
        return _first_part(self.csv_trajectory, duration, self.step_s)

    @property
    def measurement_differs(self) -> bool:
        """Whether the measured pose differs from the true pose (a tracker, or measurement noise)."""
        return (
            self.feedback is not None
            or self.position_noise_variance_m2 > 0
            or self.angle_noise_variance_rad2 > 0
        )


# --- parsing ----------------------------------------------------------------------------------------


def _first_part(trajectory: Trajectory, duration_s: float, step_s: float) -> Trajectory:
    """The first ``round(duration / step) + 1`` samples of a trajectory on the step grid."""
    count = round(duration_s / step_s) + 1
    if count > len(trajectory):
        raise InvalidInputError(
            f"duration {duration_s:g} s is longer than the CSV trajectory {trajectory.name} "
            f"({trajectory.duration:g} s); give at most {trajectory.duration:g} s",
            code="invalid_duration",
        )
    return Trajectory(trajectory.name, trajectory.times[:count], trajectory.poses[:count])


def _robot(table: _Table, key: str, base_dir: Path, default: Any = _REQUIRED) -> tuple[str, Robot]:
    """A robot named by a preset or by a robot-file path (relative to ``base_dir``)."""
    name = table.text(key, default, fix='give a preset such as "thesis" or the path of a .toml robot file')
    presets = preset_names()
    try:
        if name in presets:
            return name, Robot.preset(name)
        if _looks_like_path(name):
            return name, Robot.from_toml(base_dir / name)
    except RobotConfigError as error:
        raise table.error(key, error.code, str(error)) from None
    raise table.error(
        key,
        "unknown_robot",
        f"unknown robot {name!r}: not a preset ({', '.join(presets)}) and not a .toml robot file"
        f"{_suggestion(name, presets)}",
    )


def _trajectory(
    table: _Table, base_dir: Path, step_s: float, max_samples: int = MAX_SIMULATION_SAMPLES
) -> tuple[str, float, Trajectory | None]:
    """``[trajectory]``: exactly one of ``thesis`` and ``csv``, and ``duration_s``: at most 24 h and
    ``max_samples`` samples at the step ``step_s`` (a CSV file's own span too, before it is
    resampled on the step grid)."""
    if table.has("thesis") == table.has("csv"):
        problem = "give one" if not table.has("thesis") else "give only one"
        raise table.error(
            "",
            "missing_key" if not table.has("thesis") else "bad_trajectory",
            f'{problem} of thesis = "<name>" ({", ".join(thesis_names())}) and csv = "<pose CSV path>"',
        )
    csv = None
    if table.has("thesis"):
        name = table.text("thesis", choices=thesis_names())
        default = float(_core.thesis_trajectory_duration(name))
    else:
        name = table.text("csv")
        try:
            csv = load_trajectory_csv(base_dir / name, name=name)
        except InvalidInputError as error:
            raise table.error("csv", "bad_trajectory", str(error)) from None
        span = too_many_samples(csv.duration, 1.0 / step_s, max_samples)
        if span is not None:
            raise table.error("csv", "too_many_samples", f"the file spans {span}")
        try:
            csv = csv.resample(1.0 / step_s)
        except InvalidInputError as error:
            raise table.error("csv", "bad_trajectory", str(error)) from None
        default = csv.duration
    duration = table.number("duration_s", _S, default, within=RUN_DURATION_S)
    problem = too_many_samples(duration, 1.0 / step_s, max_samples)
    if problem is not None:
        raise table.error("duration_s", "too_many_samples", problem)
    if csv is not None:
        try:
            _first_part(csv, duration, step_s)
        except InvalidInputError as error:
            raise table.error("duration_s", "out_of_range", str(error)) from None
    return name, duration, csv


_TRACKER_FIX = (
    "a tracker needs rate_hz, latency_ms, noise_sigma_mm and noise_sigma_mrad (thesis: 29, 35, 0.03, 0.05)"
)


def _feedback(table: _Table) -> TrackerFeedback | None:
    """``[feedback]``: ``kind = "ideal"`` (default) or ``"tracker"`` with its parameters."""
    if table.text("kind", "ideal", choices=["ideal", "tracker"]) == "ideal":
        table.finish('only a tracker has this key; set kind = "tracker" or remove it')
        return None
    return TrackerFeedback(
        rate_hz=table.number("rate_hz", _HZ, within=TRACKER_RATE_HZ, fix=_TRACKER_FIX),
        latency_s=table.number("latency_ms", _MS, within=LATENCY_S, fix=_TRACKER_FIX),
        position_sigma_m=table.number("noise_sigma_mm", _MM, minimum=0.0, fix=_TRACKER_FIX),
        angle_sigma_rad=table.number("noise_sigma_mrad", _MRAD, minimum=0.0, fix=_TRACKER_FIX),
        dropout_probability=table.number("dropout_probability", _ONE, 0.0, minimum=0.0, maximum=1.0),
    )


def _disturbance(table: _Table) -> Disturbance:
    """One ``[[disturbances]]`` table: a time and an offset (zero where not given)."""
    time_s = table.number("time_s", _S, fix="give the time of the step, s")
    zero = (0.0, 0.0, 0.0)
    return Disturbance(
        time_s, table.numbers("offset_mm", 3, _MM, zero) + table.numbers("offset_deg", 3, _DEG, zero)
    )


def _reference(table: _Table) -> Reference:
    """One ``[[reference]]`` table: published figures (NaN where not given)."""
    label = table.text("label", fix='say where the figures come from, e.g. label = "thesis table 4.2"')
    return Reference(
        label=label,
        controller=table.text("controller", None),
        against=table.text("against", "true", choices=["true", "measured"]),
        steady_state=table.numbers("steady_state_mm", 3, _MM, _NOT_GIVEN)
        + table.numbers("steady_state_deg", 3, _DEG, _NOT_GIVEN),
        nitae=table.numbers("nitae_mm", 3, _MM, _NOT_GIVEN) + table.numbers("nitae_deg", 3, _DEG, _NOT_GIVEN),
        itae=table.numbers("itae_mm_s2", 3, _MM, _NOT_GIVEN)
        + table.numbers("itae_deg_s2", 3, _DEG, _NOT_GIVEN),
    )


def _finished(table: _Table, value: Any) -> Any:
    """``value``, once ``table`` has no unread key left."""
    table.finish()
    return value


_ACTUATOR_COUNT = 6


def _actuator_models(table: _Table, base_dir: Path) -> ActuatorModels | None:
    """The six given actuator models of ``[actuators] models = "file.toml"`` (an actuator model file,
    e.g. an identification's ``parameters.toml``), or None when the table gives a spread instead."""
    if not table.has("models"):
        return None
    if table.has("spread_percent"):
        raise table.error("models", "conflicting_keys", "give either models or spread_percent, not both")
    path = base_dir / table.text("models")
    try:
        models = load_actuator_models(path)
    except InvalidInputError as error:
        raise table.error("models", error.code, str(error)) from None
    if len(models.motors) != _ACTUATOR_COUNT:
        raise table.error(
            "models",
            "wrong_length",
            f"{path} has {len(models.motors)} actuators; a robot needs {_ACTUATOR_COUNT}",
        )
    return models


def _parse(root: _Table, base_dir: Path, default_name: str) -> Scenario:
    """Validate a scenario document and build the :class:`Scenario`."""
    head = root.table("scenario")
    name, description = head.text("name", default_name), head.text("description", "")
    seed = _finished(head, head.integer("seed", 0))
    simulation = root.table("simulation")
    step_s = _finished(simulation, simulation.number("step_ms", _MS, 1e-3, within=SIMULATION_STEP_S))
    robots = root.table("robots", required=True)
    plant_name, plant = _robot(robots, "plant", base_dir)
    model = _finished(robots, _robot(robots, "model", base_dir, default=plant_name)[1])
    trajectory = root.table("trajectory", required=True)
    trajectory_name, duration_s, csv = _finished(trajectory, _trajectory(trajectory, base_dir, step_s))
    actuators = root.table("actuators", required=True)
    motor_models = _actuator_models(actuators, base_dir)
    motor_kind = actuators.text(
        "kind",
        _REQUIRED if motor_models is None else motor_models.kind,
        choices=["linear", "nonlinear"] if motor_models is None else [motor_models.kind],
        fix='give "linear" or "nonlinear"',
    )
    spread = (
        actuators.number(
            "spread_percent",
            _PERCENT,
            minimum=0.0,
            maximum=MAX_SPREAD * 100,
            fix="give e.g. 3.0 (the thesis's six differ by a few %)",
        )
        if motor_models is None
        else 0.0
    )
    zero_offset_bound = actuators.number(
        "zero_offset_max_deg", _DEG, 0.0, minimum=0.0, maximum=5.0, fix="give e.g. 0.5 (the thesis robot's)"
    )
    actuator_seed = _finished(actuators, actuators.integer("seed", 0))
    feedback_table = root.table("feedback")
    feedback = _finished(feedback_table, _feedback(feedback_table))
    noise = root.table("measurement_noise")
    position_variance = noise.number("variance_mm2", _MM2, 0.0, minimum=0.0)
    angle_variance = _finished(noise, noise.number("variance_mrad2", _MRAD2, 0.0, minimum=0.0))
    disturbances = tuple(_finished(table, _disturbance(table)) for table in root.tables("disturbances"))
    metrics = root.table("metrics")
    steady_state_fraction = metrics.number(
        "steady_state_percent", _PERCENT, 0.25, positive=True, maximum=100.0
    )
    max_lag_s = _finished(metrics, metrics.number("max_lag_s", _S, 1.5, positive=True))
    references = tuple(_finished(table, _reference(table)) for table in root.tables("reference"))
    root.finish()
    return Scenario(
        name=name,
        description=description,
        source=root.source,
        plant=plant,
        model=model,
        trajectory_name=trajectory_name,
        duration_s=duration_s,
        motor_kind=motor_kind,
        spread=spread,
        motor_models=motor_models,
        actuator_seed=actuator_seed,
        zero_offset_bound=zero_offset_bound,
        feedback=feedback,
        position_noise_variance_m2=position_variance,
        angle_noise_variance_rad2=angle_variance,
        disturbances=disturbances,
        step_s=step_s,
        steady_state_fraction=steady_state_fraction,
        max_lag_s=max_lag_s,
        seed=seed,
        references=references,
        csv_trajectory=csv,
    )


# --- presets ---------------------------------------------------------------------------------------


def _presets() -> dict[str, Any]:
    """The built-in scenario files (``parapose/scenarios/*.toml``) by name."""
    return {
        entry.name.removesuffix(".toml"): entry
        for entry in resources.files("parapose.scenarios").iterdir()
        if entry.name.endswith(".toml") and entry.is_file()
    }


def list_scenarios() -> dict[str, str]:
    """The built-in scenarios, sorted by name, with their one-line descriptions."""
    return {name: Scenario.preset(name).description for name in sorted(_presets())}


def load_scenario(scenario: str | os.PathLike[str] | Scenario) -> Scenario:
    """A scenario from a preset name, a TOML path, or a :class:`Scenario` (returned as it is).

    Raises
    ------
    ScenarioError
        ``unknown_preset`` (with the available names), ``file_not_found``, or any refusal of the file.
    """
    if isinstance(scenario, Scenario):
        return scenario
    text = os.fspath(scenario)
    if text in _presets() or not _looks_like_path(text):
        return Scenario.preset(text)
    return Scenario.from_toml(text)


# --- controllers -----------------------------------------------------------------------------------

_CONTROLLER_DESCRIPTIONS = {
    "open-loop": "no feedback, C = 0: the servos track IK(setpoint) (the thesis's 'without controller')",
    "thesis-pid": "joint-space PID tuned by trial and error, thesis table 4.1: Kp 12, Ki 100 1/s, Kd 0.2 s",
    "thesis-ga-pid": "joint-space PID tuned by GA, thesis table 4.4: Kp 7.627, Ki 7.692 1/s, Kd 2.561 s",
    "thesis-pi": "per-joint PI with a low-pass filter on the measurement, thesis table 5.6 (experiment)",
    "parapose-ff": "Parapose's own: feedforward inverting the nominal servo and motor model (flatness), "
    "an on-line correction of it, and PI feedback",
    "parapose-cascade": "parapose-ff closed on the actuator angles, steered to IK(setpoint - offset) by "
    "Parapose's pose estimator (tracker offset: latency-compensated, step-detecting mean, its change "
    "with the pose regressed)",
}
"""One line per controller preset; the names are the core's (``_core.CONTROLLER_PRESET_NAMES``)."""


def controller_preset_names() -> list[str]:
    """The names of the core's controller presets."""
    return list(_core.CONTROLLER_PRESET_NAMES)


def list_controllers() -> dict[str, str]:
    """The core's controller presets with one-line descriptions."""
    return {
        name: _CONTROLLER_DESCRIPTIONS.get(name, "controller preset of the core")
        for name in controller_preset_names()
    }


@dataclass(frozen=True)
class ControllerConfig:
    """A controller ready for the core, with the name results are labelled by.

    Attributes
    ----------
    name : str
        The preset name, the file's ``name`` (default its stem), or a summary of a dict.
    spec : str or dict
        What the core takes: a preset name or the ``{"kind": ...}`` configuration (SI).
    source : str
        ``"preset"``, the file path, or ``"<dict>"``.
    estimator : dict or bool, optional
        The pose estimator (the core's ``estimator`` keys, SI: ``window_s``, ``drift_sigma``,
        ``threshold_sigma``, ``position_rate_m_s``, ``angle_rate_rad_s``, ``smoothing_s``, ...),
        ``True`` for its defaults, ``False`` for none; ``None``: the preset's (``parapose-cascade``
        has one, the others none).
    """

    name: str
    spec: str | dict[str, Any]
    source: str
    estimator: dict[str, Any] | bool | None = None


def _check_with_core(config: ControllerConfig) -> ControllerConfig:
    """``config`` once the core accepted it (a two-sample run at home: the core's own validation)."""
    model = _core.RobotModel.builtin_thesis()
    try:
        _core.simulate(
            model,
            np.repeat(model.home[None, :], 2, axis=0),
            controller=config.spec,
            estimator=config.estimator,
            record=False,
        )
    except (_core.SimulationError, _core.ActuatorError) as error:
        source = None if config.source == "<dict>" else config.source
        raise ScenarioError(
            str(error.args[-1]), field="controller", source=source, code="invalid_controller"
        ) from None
    return config


def _dict_name(spec: Mapping[str, Any]) -> str:
    """``"pid(kp=1e4, kd=0.5)"``: the kind and the scalar settings of a controller dict."""
    values = ", ".join(f"{key}={value:g}" for key, value in spec.items() if isinstance(value, (int, float)))
    return f"{spec.get('kind', '?')}({values})"


def _controller_file(path: str | os.PathLike[str]) -> ControllerConfig:
    """A controller TOML file: optional ``name`` and ``description``, the ``[controller]`` table, and
    an optional ``[estimator]`` table (the pose estimator the controller closes on, SI keys)."""
    source = os.fspath(path)
    root = _parse_toml(_read_text(path, "controller"), source)
    name = root.text("name", Path(path).stem)
    root.text("description", "")
    table = root.table("controller", required=True)
    table.text("kind", fix='give e.g. kind = "pid" with kp, ki (1/s), kd (s)')
    estimator = root.table("estimator").raw() if root.has("estimator") else None
    root.finish()
    return _check_with_core(ControllerConfig(name, table.raw(), source, estimator))


def load_controller(
    controller: str | os.PathLike[str] | Mapping[str, Any] | ControllerConfig, *, validate: bool = True
) -> ControllerConfig:
    """A controller from a preset name, a controller TOML file, or a ``{"kind": ...}`` dict.

    With ``validate`` the core checks a dict's keys, types and values now, so a bad controller is
    refused before any run; without, a dict is taken as it is (a batch then marks a variant with bad
    values ``refused`` and runs the others). Files are always validated.

    Raises
    ------
    ScenarioError
        ``unknown_controller`` (with the presets and the closest name), ``invalid_controller``
        (the core's message naming the key), or a refusal of the file.
    """
    if isinstance(controller, ControllerConfig):
        return controller
    if isinstance(controller, Mapping):
        spec = dict(controller)
        config = ControllerConfig(_dict_name(spec), spec, "<dict>")
        return _check_with_core(config) if validate else config
    text = os.fspath(controller)
    presets = controller_preset_names()
    if text in presets:
        return ControllerConfig(text, text, "preset")
    if _looks_like_path(text):
        return _controller_file(text)
    raise ScenarioError(
        f"unknown controller {text!r}: not a preset ({', '.join(presets)}) and not a controller .toml file"
        f"{_suggestion(text, presets)}",
        code="unknown_controller",
    )
