"""Closed-loop runs of the digital twin: :func:`simulate`, :func:`simulate_batch`, :func:`compare`.

A run takes a :class:`~parapose.sim.scenario.Scenario` (preset name, TOML path or object) and a
controller (preset name, controller TOML file or ``{"kind": ...}`` dict), checks the trajectory on
both robots before anything moves, and runs the Rust core's simulator
(``parapose._core.simulate``: IK of the model → controller → servo → motor (RK4) → FK of the plant
→ disturbance → tracker/noise, every step). The outcome is a :class:`SimulationResult`: the
signals (SI), the status (a run that diverges stops there: its arrays end at the stop sample and are
finite), and the metrics (docs/design.md §7) against the true pose and against the measured pose.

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
import os
import re
import time
import weakref
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, cast

import numpy as np

from .. import _core
from ..errors import InvalidInputError, ScenarioError, UnreachablePoseError
from ..ranges import MAX_BATCH_VARIANTS
from .controller_file import ControllerConfig, load_controller
from .metrics import metrics_dict
from .result import SIGNAL_KEYS, SimulationResult
from .scenario import Scenario, load_scenario
from .trajectory import Trajectory

if TYPE_CHECKING:
    from .._core import ActuatorsConfig, BatchSummary, BatchVariant, SimulationSummary

_Summary = TypeVar("_Summary", "SimulationSummary", "BatchSummary")

__all__ = ["actuator_arguments", "compare", "save_comparison", "simulate", "simulate_batch"]


def _file_name(name: str) -> str:
    """``name`` made safe as a file or folder name (``pid(kp=1e4)`` → ``pid_kp_1e4_``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)


# --- running ------------------------------------------------------------------------------------------


def actuator_arguments(scenario: Scenario) -> ActuatorsConfig:
    """The plant's actuators: the scenario's spread, or its six given models (``[actuators] models``),
    behind the scenario's transmission (``lead_mm_per_rev`` or ``ratio``, none for a direct drive)."""
    out: ActuatorsConfig = {
        "kind": scenario.motor_kind,
        "seed": scenario.actuator_seed,
        "zero_offset_bound": scenario.zero_offset_bound,
    }
    if "lead_mm_per_rev" in scenario.transmission:
        out["lead_mm_per_rev"] = scenario.transmission["lead_mm_per_rev"]
    if "ratio" in scenario.transmission:
        out["ratio"] = scenario.transmission["ratio"]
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
        "actuators": actuator_arguments(scenario),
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


#: The checked trajectories of each scenario by duration: a Scenario is immutable (its robots and
#: its CSV trajectory too), so a trajectory checked once stays feasible; entries go with the
#: Scenario object (a new file or preset text is a new object).
_CHECKED: weakref.WeakKeyDictionary[Scenario, dict[float | None, Trajectory]] = weakref.WeakKeyDictionary()


def _checked_trajectory(scenario: Scenario, duration: float | None) -> Trajectory:
    """The scenario's trajectory, refused before any run when a robot cannot follow it (cached per
    scenario object and duration).

    Raises
    ------
    UnreachablePoseError
        Naming the robot (model, then plant), the first failing sample, its time and leg.
    """
    checked = _CHECKED.setdefault(scenario, {})
    key = None if duration is None else float(duration)
    if key in checked:
        return checked[key]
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
    for array in (trajectory.poses, trajectory.times):
        array.flags.writeable = False
    checked[key] = trajectory
    return trajectory


def _run_core(scenario: Scenario, call: Callable[[], _Summary]) -> _Summary:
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
    signals: Mapping[str, Any] = raw["signals"] or {}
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
        metrics=metrics_dict(raw["metrics"]),
        metrics_measured=metrics_dict(raw["metrics_measured"]),
        tracker=raw["tracker"],
        **{name: signals.get(key) for name, key in SIGNAL_KEYS.items()},
    )


_VARIANT_KEYS = ("controller", "actuators", "seed")


def _variant(item: Any, default: ControllerConfig, index: int) -> tuple[str, int | None, BatchVariant]:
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
        variant: BatchVariant = {"controller": config.spec}
        if "actuators" in item:
            variant["actuators"] = cast("ActuatorsConfig", dict(item["actuators"]))  # the core validates it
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
            metrics=metrics_dict(raw["metrics"][i]),
            metrics_measured=metrics_dict(raw["metrics_measured"][i]),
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
    """Write the comparison figure ``compare.png``, each run's ``<controller>/metrics.json`` (and its
    ``report.html``) and the comparison's page ``report.html`` (docs/reports.md).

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
    from . import plots, report_page

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    files = [plots.save_figure(plots.comparison_figure(results), out / "compare.png")]
    for result in results:
        figures = figures_of is None or result.controller in figures_of
        files += result.save(out / _file_name(result.controller), figures=figures, signals=False)
    files.append(report_page.comparison_report(results, out, files).write(out / report_page.REPORT_NAME))
    return files
