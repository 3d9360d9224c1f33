"""Closed-loop runs of the digital twin: :func:`simulate`, :func:`simulate_batch`, :func:`compare`.

A run takes a :class:`~parapose.scenario.Scenario` (preset name, TOML path or object) and a
controller (preset name, controller TOML file or ``{"kind": ...}`` dict), checks the trajectory on
both robots before anything moves, and runs the Rust core's simulator
(``parapose._core.simulate``: IK of the model → controller → servo → motor (RK4) → FK of the plant
→ disturbance → tracker/noise, every step). The outcome is a :class:`SimulationResult`: the
signals (SI), the status (a run that diverges stops there: its arrays end at the stop sample and are
finite), and the metrics (DESIGN.md §7) against the true pose and against the measured pose.

Metric units: ``x, y, z`` in **mm** and ``alpha, beta, gamma`` in **rad** (the report units of the
issue's JSON), for ``itae`` (mm·s² or rad·s²), ``nitae``, ``rms``, ``max_abs`` and
``steady_state``; ``lag_s`` in s. Undefined metrics are NaN (``null`` in JSON): the lag of an axis
whose setpoint is a straight line (z of the thesis's ramps), every metric of a batch run's lag, the
steady-state error of a run that stopped before its final window.

Examples
--------
>>> import parapose
>>> result = parapose.simulate("thesis-nonlinear", controller="thesis-ga-pid")  # doctest: +SKIP
>>> result.status, result.metrics["x"]["steady_state"]                          # doctest: +SKIP
('completed', 0.90...)
"""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import time
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import _core
from .errors import InvalidInputError, UnreachablePoseError
from .ranges import MAX_BATCH_VARIANTS
from .scenario import ControllerConfig, Scenario, ScenarioError, load_controller, load_scenario
from .trajectory import Trajectory

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "AXES",
    "METRICS",
    "UNITS",
    "SimulationResult",
    "compare",
    "save_comparison",
    "simulate",
    "simulate_batch",
]

AXES: tuple[str, ...] = tuple(_core.AXIS_NAMES)
"""Pose axes, in pose order: ``x, y, z, alpha, beta, gamma``."""
METRICS: tuple[str, ...] = tuple(_core.METRIC_NAMES)
"""Metric names: ``itae, nitae, rms, max_abs, steady_state, lag_s``."""
UNITS: dict[str, str] = {
    **{axis: "mm" for axis in AXES[:3]},
    **{axis: "rad" for axis in AXES[3:]},
    "itae": "mm s^2 | rad s^2",
    "nitae": "mm | rad",
    "rms": "mm | rad",
    "max_abs": "mm | rad",
    "steady_state": "mm | rad",
    "lag_s": "s",
}
"""Units of the metrics: per axis, and per metric (``mm | rad``: mm for x, y, z, rad for the angles)."""

_TO_REPORT = np.array([1e3, 1e3, 1e3, 1.0, 1.0, 1.0])
"""Per axis, SI (m, rad) to the metric units (mm, rad)."""
_LAG = METRICS.index("lag_s")
_SIGNALS = {
    "time": "time",
    "pose_setpoint": "pose_setpoint",
    "pose_true": "pose_true",
    "pose_measured": "pose_estimate",
    "joint_setpoints": "joint_setpoints",
    "joint_angles": "joint_angles",
    "joint_measured": "joint_measured",
    "voltages": "voltages",
}
"""Result attribute → key of the core's signals."""


def _metrics_dict(values: NDArray[np.float64]) -> dict[str, dict[str, float]]:
    """The core's ``(6 axes, 6 metrics)`` SI array as ``{axis: {metric: value}}`` in mm and rad."""
    scale = np.where(np.arange(len(METRICS)) == _LAG, 1.0, _TO_REPORT[:, None])
    report = np.asarray(values, dtype=np.float64) * scale
    return {
        axis: {metric: float(report[i, j]) for j, metric in enumerate(METRICS)} for i, axis in enumerate(AXES)
    }


def _null_nan(value: Any) -> Any:
    """``value`` with NaN and infinite floats as None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {key: _null_nan(item) for key, item in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _file_name(name: str) -> str:
    """``name`` made safe as a file or folder name (``pid(kp=1e4)`` → ``pid_kp_1e4_``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One closed-loop run: status, metrics and (when recorded) the signals, SI units.

    Signals have ``n = samples_run`` rows, one per step at ``time[k] = k · step``; a run that
    stopped early (``status != "completed"``) ends at its stop sample and every value is finite.
    They are None for a run without recording (:func:`simulate_batch`, ``record=False``).

    Attributes
    ----------
    scenario : Scenario
        What was run.
    controller : str
        The controller's name.
    seed : int
        The noise seed of the run.
    duration_s : float
        The planned length of the run, s.
    status : str
        ``completed``, ``diverged``, ``fk_failed``, ``actuator_fault``, ``controller_fault`` or
        ``refused`` (a batch variant whose configuration the core refused).
    stop_sample : int or None
        The sample at which the run stopped (the first one not run); None when completed.
    message : str
        One line: ``"completed"`` or where and why the run stopped.
    detail : str
        Stable name of the stop reason (``joint_setpoint``, ``pose_error``, …); ``""`` when completed.
    samples_run : int
        Samples run (``N + 1`` when completed).
    metrics, metrics_measured : dict
        ``{axis: {metric: value}}`` against the true and the measured pose; units :data:`UNITS`.
    tracker : dict or None
        Tracker frames ``{"captured", "dropped", "delivered"}``; None with ideal feedback.
    time : ndarray, shape (n,), or None
        s.
    pose_setpoint, pose_true, pose_measured : ndarray, shape (n, 6), or None
        The setpoint, the plant's true pose (disturbance included) and the pose the controller
        saw (tracker and measurement noise), m and rad.
    joint_setpoints, joint_angles, joint_measured : ndarray, shape (n, 6), or None
        The servos' setpoints ``θ_ff + C``, the true actuator angles and their potentiometer
        readings, rad.
    voltages : ndarray, shape (n, 6), or None
        The servos' output voltages, V.
    """

    scenario: Scenario
    controller: str
    seed: int
    duration_s: float
    status: str
    stop_sample: int | None
    message: str
    detail: str
    samples_run: int
    metrics: dict[str, dict[str, float]]
    metrics_measured: dict[str, dict[str, float]]
    tracker: dict[str, int] | None = None
    time: NDArray[np.float64] | None = None
    pose_setpoint: NDArray[np.float64] | None = None
    pose_true: NDArray[np.float64] | None = None
    pose_measured: NDArray[np.float64] | None = None
    joint_setpoints: NDArray[np.float64] | None = None
    joint_angles: NDArray[np.float64] | None = None
    joint_measured: NDArray[np.float64] | None = None
    voltages: NDArray[np.float64] | None = None

    @property
    def completed(self) -> bool:
        """Whether every sample was run."""
        return self.status == "completed"

    @property
    def stop_time_s(self) -> float | None:
        """Time of the stop sample, s; None when completed."""
        return None if self.stop_sample is None else self.stop_sample * self.scenario.step_s

    def error(self, measured: bool = False) -> NDArray[np.float64]:
        """The tracking error ``setpoint − pose`` (true, or measured), shape (n, 6), m and rad.

        Angle differences are wrapped to ``(−π, π]`` as the metrics do.
        """
        response = self.signal("pose_measured" if measured else "pose_true")
        error = self.signal("pose_setpoint") - response
        error[:, 3:] = -np.remainder(np.pi - error[:, 3:], 2 * np.pi) + np.pi
        return error

    def signal(self, name: str) -> NDArray[np.float64]:
        """A copy of the recorded signal ``name`` (``"time"``, ``"pose_true"``, …).

        Raises
        ------
        InvalidInputError
            ``no_signals`` when the run recorded none (a batch run, ``record=False``).
        """
        value = getattr(self, name)
        if value is None:
            raise InvalidInputError(
                f"{name}: this run recorded no signals; run simulate(..., record=True)", code="no_signals"
            )
        return np.array(value)

    def to_dict(self) -> dict[str, Any]:
        """The JSON document: scenario, controller, duration_s, status, metrics (NaN as None), units."""
        return _null_nan(
            {
                "scenario": self.scenario.name,
                "controller": self.controller,
                "duration_s": self.duration_s,
                "seed": self.seed,
                "status": self.status,
                "stop_sample": self.stop_sample,
                "stop_time_s": self.stop_time_s,
                "message": self.message,
                "samples_run": self.samples_run,
                "tracker": self.tracker,
                "metrics": self.metrics,
                "metrics_measured": self.metrics_measured,
                "units": UNITS,
            }
        )

    def to_json(self) -> str:
        """:meth:`to_dict` as one indented JSON document."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def plot(self) -> dict[str, Figure]:
        """The thesis-style figures (figs 4.30–4.35): ``{"tracking": …, "error": …}``.

        ``tracking``: setpoint, true and measured pose per axis; ``error``: the error of the true
        and of the measured pose per axis, with the steady-state window. mm and degrees.
        """
        from . import plots  # matplotlib only when a figure is asked for

        return {"tracking": plots.tracking_figure(self), "error": plots.tracking_error_figure(self)}

    def save(
        self, directory: str | os.PathLike[str], *, figures: bool = True, signals: bool = True
    ) -> list[Path]:
        """Write ``metrics.json``, the figures of :meth:`plot` as ``<name>.png`` (``figures``) and
        ``signals.npz`` and ``signals.csv`` (``signals``) into ``directory`` (created if needed).

        The NPZ holds the signal arrays under their attribute names, SI; the CSV one row per
        sample with units in the header (mm, deg, V). Returns the paths written.
        """
        from . import plots

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        metrics = out / "metrics.json"
        metrics.write_text(self.to_json() + "\n", encoding="utf-8")
        files = [metrics]
        if figures:
            files += [plots.save_figure(figure, out / f"{name}.png") for name, figure in self.plot().items()]
        if signals:
            arrays = {name: self.signal(name) for name in _SIGNALS}
            np.savez_compressed(out / "signals.npz", **arrays)  # type: ignore[arg-type]
            files += [out / "signals.npz", self._write_csv(out / "signals.csv", arrays)]
        return files

    def _write_csv(self, path: Path, arrays: dict[str, NDArray[np.float64]]) -> Path:
        """The signals as CSV: ``t_s``, the three poses (mm, deg), joint signals (deg), voltages (V)."""
        pose_units = ["mm"] * 3 + ["deg"] * 3
        header, columns = ["t_s"], [arrays["time"][:, None]]
        for prefix, name in (
            ("setpoint", "pose_setpoint"),
            ("true", "pose_true"),
            ("measured", "pose_measured"),
        ):
            header += [f"{prefix}_{axis}_{unit}" for axis, unit in zip(AXES, pose_units, strict=True)]
            pose = arrays[name].copy()
            pose[:, :3] *= 1e3
            pose[:, 3:] = np.degrees(pose[:, 3:])
            columns.append(pose)
        for prefix, name in (
            ("theta_set", "joint_setpoints"),
            ("theta", "joint_angles"),
            ("theta_meas", "joint_measured"),
        ):
            header += [f"{prefix}{leg}_deg" for leg in range(1, 7)]
            columns.append(np.degrees(arrays[name]))
        header += [f"voltage{leg}_V" for leg in range(1, 7)]
        columns.append(arrays["voltages"])
        np.savetxt(path, np.hstack(columns), delimiter=",", header=",".join(header), comments="", fmt="%.10g")
        return path


# --- running ------------------------------------------------------------------------------------------


def _actuator_arguments(scenario: Scenario) -> dict[str, Any]:
    """The plant's actuators: the scenario's spread, or its six given models (``[actuators] models``)."""
    out: dict[str, Any] = {
        "kind": scenario.motor_kind,
        "seed": scenario.actuator_seed,
        "zero_offset_bound": scenario.zero_offset_bound,
    }
    models = scenario.motor_models
    if models is None:
        out["spread"] = scenario.spread
    else:
        out["models"] = [motor.to_array().tolist() for motor in models.motors]
        out["sign_epsilon"] = getattr(models.motors[0], "sign_epsilon", 1e-3)
    return out


def _core_arguments(scenario: Scenario) -> dict[str, Any]:
    """The keyword arguments of ``_core.simulate`` that the scenario sets (SI)."""
    feedback = scenario.feedback
    return {
        "model": scenario.model._model,
        "actuators": _actuator_arguments(scenario),
        "feedback": None
        if feedback is None
        else {
            "rate_hz": feedback.rate_hz,
            "latency_s": feedback.latency_s,
            "position_sigma_m": feedback.position_sigma_m,
            "angle_sigma_rad": feedback.angle_sigma_rad,
            "dropout": feedback.dropout_probability,
        },
        "measurement_noise": {
            "position_variance_m2": scenario.position_noise_variance_m2,
            "angle_variance_rad2": scenario.angle_noise_variance_rad2,
        },
        "disturbances": [(step.time_s, step.offset) for step in scenario.disturbances],
        "metrics": {"steady_state_fraction": scenario.steady_state_fraction, "max_lag_s": scenario.max_lag_s},
    }


def _checked_trajectory(scenario: Scenario, duration: float | None) -> Trajectory:
    """The scenario's trajectory, refused before any run when a robot cannot follow it.

    Raises
    ------
    UnreachablePoseError
        Naming the robot (model, then plant), the first failing sample, its time and leg.
    """
    trajectory = scenario.trajectory(duration)
    robots = [("model", scenario.model)]
    if scenario.plant.spec != scenario.model.spec:
        robots.append(("plant", scenario.plant))
    for role, robot in robots:
        try:
            robot.ik(trajectory.poses)  # reachability within the joint limits (15x faster than check())
        except UnreachablePoseError as error:
            first = error.samples[0]
            raise UnreachablePoseError(
                f"scenario {scenario.name}: nothing was simulated: trajectory {trajectory.name} (sampled at "
                f"{1 / scenario.step_s:g} Hz) is not feasible on the {role} robot '{robot.name}', first at "
                f"sample {first} (t = {trajectory.times[first]:.4f} s), leg(s) "
                f"{', '.join(map(str, error.legs[0]))}: {error}",
                samples=error.samples,
                legs=error.legs,
            ) from None
    return trajectory


def _run_core(scenario: Scenario, call: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """``call()``, with the core's refusals as :class:`ScenarioError` (stable code, one line)."""
    try:
        return call()
    except (_core.SimulationError, _core.ActuatorError) as error:
        raise ScenarioError(str(error.args[-1]), source=scenario.source, code=str(error.args[0])) from None


def _seed(seed: int | None, scenario: Scenario) -> int:
    if seed is None:
        return scenario.seed
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
        raise InvalidInputError(f"seed: expected an integer in [0, 2**64), got {seed!r}", code="invalid_seed")
    return int(seed)


def simulate(
    scenario: str | os.PathLike[str] | Scenario,
    controller: str | os.PathLike[str] | Mapping[str, Any] | ControllerConfig = "thesis-ga-pid",
    duration: float | None = None,
    seed: int | None = None,
    record: bool = True,
) -> SimulationResult:
    """Run one scenario with one controller.

    Parameters
    ----------
    scenario : str, path-like or Scenario
        A preset (:func:`~parapose.list_scenarios`) or a scenario TOML file.
    controller : str, path-like, dict or ControllerConfig
        A preset (:func:`~parapose.list_controllers`), a controller TOML file or a
        ``{"kind": "pid", "kp": ..., ...}`` dict (the core's controller configuration, SI).
    duration : float, optional
        Length of the run, s (default the scenario's; a CSV trajectory can only be shortened).
    seed : int, optional
        Seed of the tracker and measurement noise (default the scenario's); the plant's actuators
        keep the scenario's ``[actuators] seed``.
    record : bool
        Keep the signals (needed for the lag, :meth:`SimulationResult.plot` and ``save``).

    Returns
    -------
    SimulationResult
        Also when the run diverged (``status``, ``stop_sample``, ``message`` say where).

    Raises
    ------
    ScenarioError
        A bad scenario or controller, or a configuration the core refused.
    InvalidInputError
        A bad duration or seed.
    UnreachablePoseError
        The trajectory is not feasible on the model or the plant robot (before anything runs).
    """
    chosen = load_scenario(scenario)
    config = load_controller(controller)
    run_seed = _seed(seed, chosen)
    trajectory = _checked_trajectory(chosen, duration)
    raw = _run_core(
        chosen,
        lambda: _core.simulate(
            chosen.plant._model,
            trajectory.poses,
            chosen.step_s,
            controller=config.spec,
            estimator=config.estimator,
            seed=run_seed,
            record=record,
            **_core_arguments(chosen),
        ),
    )
    signals = raw["signals"] or {}
    return SimulationResult(
        scenario=chosen,
        controller=config.name,
        seed=run_seed,
        duration_s=trajectory.duration,
        status=raw["status"],
        stop_sample=raw["stop_sample"],
        message=raw["message"],
        detail=raw["detail"],
        samples_run=int(raw["samples_run"]),
        metrics=_metrics_dict(raw["metrics"]),
        metrics_measured=_metrics_dict(raw["metrics_measured"]),
        tracker=raw["tracker"],
        **{name: signals.get(key) for name, key in _SIGNALS.items()},
    )


_VARIANT_KEYS = ("controller", "actuators", "seed")


def _variant(item: Any, default: ControllerConfig, index: int) -> tuple[str, int | None, dict[str, Any]]:
    """``(controller name, seed or None, core variant)`` of one item of :func:`simulate_batch`."""
    if isinstance(item, Mapping) and "kind" not in item:
        unknown = [key for key in item if key not in _VARIANT_KEYS]
        if unknown:
            raise ScenarioError(
                f"variants[{index}]: unknown key {unknown[0]!r}; a variant has {', '.join(_VARIANT_KEYS)} "
                '(a controller dict has "kind")',
                code="unknown_key",
            )
        config = load_controller(item["controller"], validate=False) if "controller" in item else default
        variant: dict[str, Any] = {"controller": config.spec}
        if "actuators" in item:
            variant["actuators"] = dict(item["actuators"])
        seed = item.get("seed")
        if seed is not None:
            variant["seed"] = seed
        return config.name, seed, variant
    config = load_controller(item, validate=False)
    return config.name, None, {"controller": config.spec}


def simulate_batch(
    scenario: str | os.PathLike[str] | Scenario,
    controllers_or_variants: Sequence[Any],
    *,
    controller: str | os.PathLike[str] | Mapping[str, Any] | ControllerConfig = "thesis-ga-pid",
    duration: float | None = None,
    seed: int | None = None,
) -> list[SimulationResult]:
    """Run K variants of one scenario in parallel on all cores; metrics only (no signals, lag NaN).

    Parameters
    ----------
    scenario : str, path-like or Scenario
        As :func:`simulate`.
    controllers_or_variants : sequence
        Each a controller (as :func:`simulate` takes), or a variant dict with any of
        ``"controller"`` (default ``controller``), ``"actuators"`` (the core's actuator keys, SI,
        merged over the scenario's: ``"params"``, ``"models"`` (6, P), ``"spread"`` (fraction),
        ``"seed"``, ``"servo"``, ``"sensor"``) and ``"seed"`` (the noise seed). At most
        :data:`~parapose.ranges.MAX_BATCH_VARIANTS` (100 000) of them.
    controller : optional
        The controller of variants that give none; its pose estimator (if any) is every
        variant's.
    duration, seed : optional
        As :func:`simulate`.

    Returns
    -------
    list of SimulationResult
        Result ``i`` is variant ``i``'s, bit for bit the metrics of :func:`simulate` with
        ``record=False``. A variant whose values the core refuses (a negative gain, a spread out
        of range) has status ``refused`` (metrics NaN, the message says why) and the others run;
        a malformed one (an unknown key) raises :class:`ScenarioError` before any run.

    Raises
    ------
    InvalidInputError
        ``out_of_range``: more than :data:`~parapose.ranges.MAX_BATCH_VARIANTS` variants (before any
        is read); a bad duration or seed, as :func:`simulate`.
    """
    chosen = load_scenario(scenario)
    default = load_controller(controller)
    run_seed = _seed(seed, chosen)
    given = list(itertools.islice(controllers_or_variants, MAX_BATCH_VARIANTS + 1))
    if len(given) > MAX_BATCH_VARIANTS:
        raise InvalidInputError(
            f"controllers_or_variants: more than the {MAX_BATCH_VARIANTS} variants a batch may have; "
            "run them in batches of at most that",
            code="out_of_range",
        )
    items = [_variant(item, default, index) for index, item in enumerate(given)]
    trajectory = _checked_trajectory(chosen, duration)
    raw = _run_core(
        chosen,
        lambda: _core.simulate_batch(
            chosen.plant._model,
            trajectory.poses,
            [variant for _, _, variant in items],
            chosen.step_s,
            controller=default.spec,
            estimator=default.estimator,
            seed=run_seed,
            **_core_arguments(chosen),
        ),
    )
    return [
        SimulationResult(
            scenario=chosen,
            controller=name,
            seed=run_seed if variant_seed is None else int(variant_seed),
            duration_s=trajectory.duration,
            status=_core.STATUS_NAMES[int(raw["status_code"][i])],
            stop_sample=None if raw["stop_sample"][i] < 0 else int(raw["stop_sample"][i]),
            message=raw["messages"][i],
            detail=raw["details"][i],
            samples_run=int(raw["samples_run"][i]),
            metrics=_metrics_dict(raw["metrics"][i]),
            metrics_measured=_metrics_dict(raw["metrics_measured"][i]),
        )
        for i, (name, variant_seed, _) in enumerate(items)
    ]


def compare(
    scenario: str | os.PathLike[str] | Scenario,
    controllers: Iterable[str | os.PathLike[str] | Mapping[str, Any] | ControllerConfig],
    *,
    duration: float | None = None,
    seed: int | None = None,
    progress: Callable[[int, int, SimulationResult, float], None] | None = None,
) -> list[SimulationResult]:
    """Run one scenario with several controllers, one recorded run each (lags and figures included).

    Every controller is resolved (and validated by the core) before the first run.

    Parameters
    ----------
    scenario : str, path-like or Scenario
        As :func:`simulate`.
    controllers : iterable
        Controllers as :func:`simulate` takes them.
    duration, seed : optional
        As :func:`simulate`.
    progress : callable, optional
        Called after each run with ``(index (1-based), count, result, wall-clock seconds)``.

    Returns
    -------
    list of SimulationResult
        In the order of ``controllers``.
    """
    chosen = load_scenario(scenario)
    configs = [load_controller(controller) for controller in controllers]
    results = []
    for index, config in enumerate(configs, start=1):
        start = time.perf_counter()
        results.append(simulate(chosen, config, duration, seed))
        if progress is not None:
            progress(index, len(configs), results[-1], time.perf_counter() - start)
    return results


def save_comparison(
    results: Sequence[SimulationResult],
    directory: str | os.PathLike[str],
    *,
    figures_of: Collection[str] | None = None,
) -> list[Path]:
    """Write the comparison figure ``compare.png`` and each run's ``<controller>/metrics.json``.

    Parameters
    ----------
    results : sequence of SimulationResult
        Recorded runs of one scenario (:func:`compare`'s).
    directory : path-like
        Created if needed.
    figures_of : collection of str, optional
        The controllers whose own figures (:meth:`SimulationResult.plot`) are written beside their
        metrics; default all.

    Returns
    -------
    list of Path
        The paths written, ``compare.png`` first.
    """
    from . import plots

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    files = [plots.save_figure(plots.comparison_figure(results), out / "compare.png")]
    for result in results:
        figures = figures_of is None or result.controller in figures_of
        files += result.save(out / _file_name(result.controller), figures=figures, signals=False)
    return files
