"""Simulation scenarios (TOML): parsing, validation, presets.

A **scenario** (``docs/scenario-file.md``) is the data of one closed-loop experiment of the digital
twin: the plant robot and the controller's model robot, the trajectory, the plant's six actuators,
the pose feedback (ideal or a tracker), measurement noise, step pose disturbances, the simulation
step, the metrics window, the seed, and optionally the thesis's published figures to compare with.
Files give units in every key (``latency_ms``, ``offset_mm``); :class:`Scenario` holds SI values.
Presets live in ``parapose/scenarios/*.toml``: :func:`list_scenarios`, :meth:`Scenario.preset`.

The file is read with :class:`parapose.files.tables.Table`; the sections a run file shares
(``read_robot``, ``read_trajectory``, ``read_actuator_models``, ``read_steady_state_fraction``,
``read_reference``) are read here for both. Controllers: :mod:`parapose.sim.controller_file`.

Every refusal is a :class:`~parapose.errors.ScenarioError` with a stable ``code`` (``toml_syntax``,
``unknown_key``, ``missing_key``, ``wrong_type``, ``wrong_length``, ``non_finite``,
``out_of_range``, ``unknown_choice``, ``unknown_preset``, ``unknown_robot``, ``file_not_found``,
``unreadable``, ``bad_trajectory``, ``too_many_samples``, ``conflicting_keys``), the ``field`` as
written in the file (``"feedback.latency_ms"``, ``"disturbances[1].time_s"``) and a message that
says what to change.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal, cast

from .. import _core
from ..actuators import MAX_SPREAD
from ..actuators.model_file import ActuatorModels, load_actuator_models, read_transmission
from ..errors import InvalidInputError, RobotConfigError, ScenarioError
from ..files.tables import REQUIRED, Table, did_you_mean, looks_like_path, read_text
from ..files.units import DEG, HZ, MM, MM2, MRAD, MRAD2, MS, ONE, PERCENT, S
from ..ranges import (
    LATENCY_S,
    MAX_SIMULATION_SAMPLES,
    RUN_DURATION_S,
    SIMULATION_STEP_S,
    TRACKER_RATE_HZ,
    too_many_samples,
)
from ..robot.kinds import AnyRobot, all_preset_names, load_any_robot, robot_kind_of
from ..robot.robot import Robot
from .trajectory import Sine, Trajectory, load_trajectory_csv, read_sine, thesis_names, thesis_trajectory

__all__ = [
    "Disturbance",
    "Reference",
    "Scenario",
    "TrackerFeedback",
    "list_scenarios",
    "load_scenario",
    "read_actuator_models",
    "read_any_robot",
    "read_reference",
    "read_robot",
    "read_steady_state_fraction",
    "read_trajectory",
]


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
    plant : Robot or StewartRobot
        The robot that moves (its forward kinematics gives the true pose); a 6-RSS or a 6-UPS one.
    model : Robot or StewartRobot
        The controller's robot (inverse kinematics of the setpoint and of the estimate), of the
        plant's kind.
    trajectory_name : str
        A thesis trajectory name, the CSV file's path, or ``"sine"``.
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
        The CSV trajectory resampled on the step grid; None for a thesis or sine trajectory.
    sine : Sine or None
        The sine trajectory of ``[trajectory] sine_period_s`` ...; None for the others.
    transmission : dict
        The actuators' transmission: ``{"lead_mm_per_rev": ...}``, ``{"ratio": ...}`` or ``{}``
        (a direct drive).
    """

    name: str
    description: str
    source: str
    plant: AnyRobot
    model: AnyRobot
    trajectory_name: str
    duration_s: float
    motor_kind: Literal["linear", "nonlinear"]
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
    sine: Sine | None = field(default=None, repr=False)
    transmission: dict[str, float] = field(default_factory=dict)

    # --- construction ------------------------------------------------------------------------

    @classmethod
    def preset(cls, name: str) -> Scenario:
        """The built-in scenario ``name`` (see :func:`list_scenarios`)."""
        presets = _presets()
        if name not in presets:
            raise ScenarioError(
                f"unknown scenario preset {name!r}; available: {', '.join(sorted(presets))}"
                f"{did_you_mean(name, list(presets), cutoff=0.5)}",
                code="unknown_preset",
            )
        # Parsed once per text (a preset reads only package files; an edited file is parsed anew).
        text = presets[name].read_text(encoding="utf-8")
        cached = _PRESET_CACHE.get(name)
        if cached is None or cached[0] != text:
            cached = (text, cls.from_toml_string(text, f"preset '{name}'", name=name))
            _PRESET_CACHE[name] = cached
        return cached[1]

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Scenario:
        """The scenario of the TOML file at ``path``; relative paths in it are relative to its folder."""
        text = read_text(path, "scenario", _refusal(path))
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
        return _parse(Table.document(text, source, ScenarioError), Path(base_dir or "."), name)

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
        if self.sine is not None:
            return self.sine.sample(duration, 1.0 / self.step_s)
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


def _refusal(path: str | os.PathLike[str]) -> Callable[[str, str], ScenarioError]:
    """The refusal of the whole file at ``path`` (it cannot be read, its TOML does not parse)."""
    return lambda code, message: ScenarioError(message, source=os.fspath(path), code=code)


# The sections a run file shares (docs/run-file.md: [robot], [trajectory], the actuator models of
# [controller], [metrics], [[reference]]): read by these functions for both files.


def read_any_robot(table: Table, key: str, base_dir: Path, default: Any = REQUIRED) -> tuple[str, AnyRobot]:
    """The robot of ``key``, of either kind: a 6-RSS or 6-UPS preset, or a robot-file path (relative
    to ``base_dir``, its ``[robot] kind`` decides), with the name as written."""
    name = table.text(key, default, fix='give a preset such as "thesis" or the path of a .toml robot file')
    presets = all_preset_names()
    try:
        if name in presets or looks_like_path(name):
            return name, load_any_robot(name if name in presets else base_dir / name)
    except RobotConfigError as error:
        raise table.error(key, error.code, str(error)) from None
    raise table.error(
        key,
        "unknown_robot",
        f"unknown robot {name!r}: not a preset ({', '.join(presets)}) and not a .toml robot file"
        f"{did_you_mean(name, presets, cutoff=0.5)}",
    )


def read_robot(table: Table, key: str, base_dir: Path, default: Any = REQUIRED) -> tuple[str, Robot]:
    """The 6-RSS robot of ``key`` (:func:`read_any_robot`; a 6-UPS one refused, ``unknown_robot``)."""
    name, robot = read_any_robot(table, key, base_dir, default)
    if not isinstance(robot, Robot):
        raise table.error(
            key, "unknown_robot", f'{name!r} is a 6-UPS robot; give a 6-RSS one such as "thesis"'
        )
    return name, robot


def read_trajectory(
    table: Table, base_dir: Path, step_s: float, max_samples: int = MAX_SIMULATION_SAMPLES
) -> tuple[str, float, Trajectory | None]:
    """``[trajectory]``: exactly one of ``thesis`` and ``csv``, and ``duration_s``: at most 24 h and
    ``max_samples`` samples at the step ``step_s`` (a CSV file's own span too, before it is
    resampled on the step grid)."""
    if table.has("thesis") == table.has("csv"):
        how_many = "give one" if not table.has("thesis") else "give only one"
        raise table.error(
            "",
            "missing_key" if not table.has("thesis") else "bad_trajectory",
            f'{how_many} of thesis = "<name>" ({", ".join(thesis_names())}) and csv = "<pose CSV path>"',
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
    duration = table.number("duration_s", S, default, within=RUN_DURATION_S)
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


def _feedback(table: Table) -> TrackerFeedback | None:
    """``[feedback]``: ``kind = "ideal"`` (default) or ``"tracker"`` with its parameters."""
    if table.text("kind", "ideal", choices=["ideal", "tracker"]) == "ideal":
        table.finish('only a tracker has this key; set kind = "tracker" or remove it')
        return None
    return TrackerFeedback(
        rate_hz=table.number("rate_hz", HZ, within=TRACKER_RATE_HZ, fix=_TRACKER_FIX),
        latency_s=table.number("latency_ms", MS, within=LATENCY_S, fix=_TRACKER_FIX),
        position_sigma_m=table.number("noise_sigma_mm", MM, minimum=0.0, fix=_TRACKER_FIX),
        angle_sigma_rad=table.number("noise_sigma_mrad", MRAD, minimum=0.0, fix=_TRACKER_FIX),
        dropout_probability=table.number("dropout_probability", ONE, 0.0, minimum=0.0, maximum=1.0),
    )


def _disturbance(table: Table) -> Disturbance:
    """One ``[[disturbances]]`` table: a time and an offset (zero where not given)."""
    time_s = table.number("time_s", S, fix="give the time of the step, s")
    zero = (0.0, 0.0, 0.0)
    return Disturbance(
        time_s, table.numbers("offset_mm", 3, MM, zero) + table.numbers("offset_deg", 3, DEG, zero)
    )


def read_reference(table: Table) -> Reference:
    """One ``[[reference]]`` table: published figures (NaN where not given)."""
    label = table.text("label", fix='say where the figures come from, e.g. label = "thesis table 4.2"')
    return Reference(
        label=label,
        controller=table.text("controller", None),
        against=table.text("against", "true", choices=["true", "measured"]),
        steady_state=table.numbers("steady_state_mm", 3, MM, _NOT_GIVEN)
        + table.numbers("steady_state_deg", 3, DEG, _NOT_GIVEN),
        nitae=table.numbers("nitae_mm", 3, MM, _NOT_GIVEN) + table.numbers("nitae_deg", 3, DEG, _NOT_GIVEN),
        itae=table.numbers("itae_mm_s2", 3, MM, _NOT_GIVEN)
        + table.numbers("itae_deg_s2", 3, DEG, _NOT_GIVEN),
    )


_ACTUATOR_COUNT = 6


def read_actuator_models(table: Table, base_dir: Path) -> ActuatorModels | None:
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


def read_steady_state_fraction(table: Table) -> float:
    """``[metrics] steady_state_percent``: the final part of the run over which the steady-state
    error is taken, in (0, 100] %, default 25 %; returned as a fraction."""
    return table.number("steady_state_percent", PERCENT, 0.25, positive=True, maximum=100.0)


def _parse(root: Table, base_dir: Path, default_name: str) -> Scenario:
    """Validate a scenario document and build the :class:`Scenario`."""
    head = root.table("scenario")
    name, description = head.text("name", default_name), head.text("description", "")
    seed = head.finished(head.integer("seed", 0))
    simulation = root.table("simulation")
    step_s = simulation.finished(simulation.number("step_ms", MS, 1e-3, within=SIMULATION_STEP_S))
    robots = root.table("robots", required=True)
    plant_name, plant = read_any_robot(robots, "plant", base_dir)
    model = robots.finished(read_any_robot(robots, "model", base_dir, default=plant_name)[1])
    if robot_kind_of(plant) != robot_kind_of(model):
        kinds = f"plant {plant.name!r}: {robot_kind_of(plant)}, model {model.name!r}: {robot_kind_of(model)}"
        raise robots.error("model", "mixed_leg_kinds", f"{kinds}; give a model of the plant's kind")
    trajectory = root.table("trajectory", required=True)
    sine, csv = None, None
    if trajectory.has("sine_period_s"):
        trajectory_name, (sine, duration_s) = "sine", trajectory.finished(read_sine(trajectory, step_s))
    else:
        trajectory_name, duration_s, csv = trajectory.finished(read_trajectory(trajectory, base_dir, step_s))
    actuators = root.table("actuators", required=True)
    motor_models = read_actuator_models(actuators, base_dir)
    motor_kind = actuators.text(
        "kind",
        REQUIRED if motor_models is None else motor_models.kind,
        choices=["linear", "nonlinear"] if motor_models is None else [motor_models.kind],
        fix='give "linear" or "nonlinear"',
    )
    spread = (
        actuators.number(
            "spread_percent",
            PERCENT,
            minimum=0.0,
            maximum=MAX_SPREAD * 100,
            fix="give e.g. 3.0 (the thesis's six differ by a few %)",
        )
        if motor_models is None
        else 0.0
    )
    zero_offset_bound = actuators.number(
        "zero_offset_max_deg", DEG, 0.0, minimum=0.0, maximum=5.0, fix="give e.g. 0.5 (the thesis robot's)"
    )
    actuator_seed = actuators.integer("seed", 0)
    transmission = actuators.finished(read_transmission(actuators, motor_models))
    feedback_table = root.table("feedback")
    feedback = feedback_table.finished(_feedback(feedback_table))
    noise = root.table("measurement_noise")
    position_variance = noise.number("variance_mm2", MM2, 0.0, minimum=0.0)
    angle_variance = noise.finished(noise.number("variance_mrad2", MRAD2, 0.0, minimum=0.0))
    disturbances = tuple(table.finished(_disturbance(table)) for table in root.tables("disturbances"))
    metrics = root.table("metrics")
    steady_state_fraction = read_steady_state_fraction(metrics)
    max_lag_s = metrics.finished(metrics.number("max_lag_s", S, 1.5, positive=True))
    references = tuple(table.finished(read_reference(table)) for table in root.tables("reference"))
    root.finish()
    return Scenario(
        name=name,
        description=description,
        source=root.source,
        plant=plant,
        model=model,
        trajectory_name=trajectory_name,
        duration_s=duration_s,
        motor_kind=cast('Literal["linear", "nonlinear"]', motor_kind),  # one of `choices`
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
        sine=sine,
        transmission=transmission,
    )


# --- presets ---------------------------------------------------------------------------------------


#: The parsed presets by name, with the text they were parsed from (a Scenario is immutable).
_PRESET_CACHE: dict[str, tuple[str, Scenario]] = {}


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
    if text in _presets() or not looks_like_path(text):
        return Scenario.preset(text)
    return Scenario.from_toml(text)
