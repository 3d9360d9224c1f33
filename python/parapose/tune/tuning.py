"""Controller tuning by a genetic algorithm on the closed-loop digital twin (thesis §4.2.1).

:func:`tune` searches the gains of a joint-space controller (``pid``: ``Kp``, ``Ki``, ``Kd`` on the
six joints, as the thesis's table 4.4; ``filtered-pi``: ``Kp``, ``Ki``, shared or one pair per
joint) with pymoo's single-objective GA. Every generation's population is evaluated in **one**
call of the Rust batch simulator (:func:`parapose.sim.simulation.simulate_batch`, all cores) from the
problem's ``_evaluate(X, out)``, through :func:`parapose.optimize.parallel.evaluate_population`, so the same
run can be sent to a Dask cluster. The outcome is a :class:`TuningResult`: the best gains, their
objective, the history per generation and the comparison with a baseline controller (default
``thesis-ga-pid``); it saves to a directory (``tuning.json``, ``controller.toml``,
``convergence.png``) and loads back, and ``controller.toml`` is a controller file that
``parapose simulate SCENARIO --controller controller.toml`` accepts.

Objectives (per run, on the error ``e = setpoint − true pose`` of the six axes; x, y, z in mm and
the angles in **degrees**, the units of the thesis's table 4.5, so that 1° weighs as 1 mm):

``l2`` (thesis eq. 4.16, ``J = ‖e‖₂``)
    ``sqrt((1/T) ∫ |e(t)|² dt) = sqrt(Σ_axes RMS_axis²)``, mm: the L2 norm of the pose error over
    the run, divided by ``√T`` so that runs of different lengths compare.
``itae``
    ``Σ_axes ∫ t |e_axis| dt``, mm·s² (deg·s² for the angles).

A candidate whose run does not complete (diverged, FK failure, actuator or controller fault) or
whose configuration the core refuses gets the finite penalty
``PENALTY · (2 − samples_run / samples)``: far above any completed run, and smaller the longer the
run lasted, so that the GA still sees which unstable candidates are closer to stable ones. NaN is
never given to the optimiser.

Determinism: the GA's random stream is ``numpy.random.default_rng(seed)`` (pymoo's), and the
simulations are deterministic for the scenario's noise seed, so the same seed gives the same
result, in process or on a Dask cluster (a row's value depends only on that row).

Examples
--------
>>> from parapose.tune import tune
>>> result = tune("thesis-nonlinear", generations=20, seed=1)  # doctest: +SKIP
>>> result.gains, result.objective_value, result.beats_baseline  # doctest: +SKIP
>>> result.save("out/tune")                                      # doctest: +SKIP
"""

from __future__ import annotations

import functools
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..optimize.genetic import check_counts, evolve, variation_algorithm
from ..optimize.parallel import evaluate_population
from ..sim.controller_file import load_controller
from ..sim.metrics import AXES
from ..sim.result import SimulationResult
from ..sim.scenario import Scenario, load_scenario
from ..sim.simulation import simulate_batch
from .result import TuningResult
from .space import (
    BASELINE,
    OBJECTIVES,
    PENALTY,
    TO_OBJECTIVE_UNITS,
    GainSpace,
    TuningError,
    gain_space,
)

if TYPE_CHECKING:
    pass


__all__ = ["evaluate_candidates", "objective_values", "penalised_objective", "tune"]


# --- the objective ---------------------------------------------------------------------------------


def objective_values(result: SimulationResult, objective: str) -> float:
    """The objective (:data:`OBJECTIVES`) of one completed run; NaN when its metrics are undefined.

    The penalty of a run that did not complete is applied by the caller.
    """
    if objective == "l2":
        rms = np.array([result.metrics[axis]["rms"] for axis in AXES]) * TO_OBJECTIVE_UNITS
        return float(np.sqrt(np.sum(rms**2)))
    itae = np.array([result.metrics[axis]["itae"] for axis in AXES]) * TO_OBJECTIVE_UNITS
    return float(np.sum(itae))


def penalised_objective(result: SimulationResult, objective: str, samples: int) -> tuple[float, bool]:
    """``(value, penalised)``: the objective of a completed run, else the finite penalty.

    ``samples`` is the number of samples of a complete run; the penalty is
    ``PENALTY · (2 − samples_run / samples)`` (also for a run with undefined metrics).
    """
    if result.completed:
        value = objective_values(result, objective)
        if math.isfinite(value):
            return value, False
    fraction_run = min(max(result.samples_run / samples, 0.0), 1.0)
    return PENALTY * (2.0 - fraction_run), True


def evaluate_candidates(
    X: NDArray[np.float64],
    *,
    scenario: str | Scenario,
    space: GainSpace,
    objective: str,
    duration: float | None,
    seed: int | None,
) -> NDArray[np.float64]:
    """Columns ``(objective or penalty, 1.0 if penalised else 0.0)`` of the candidates ``X`` (n, d).

    The evaluation of one generation: one :func:`simulate_batch` call for all rows (the columns of
    ``X`` are ``space.names``). Module-level, so that :func:`functools.partial` of it with a scenario
    reference (preset name or file path) can be sent to Dask workers.
    """
    chosen = load_scenario(scenario)
    results = simulate_batch(chosen, [space.controller(x) for x in X], duration=duration, seed=seed)
    samples = round(results[0].duration_s / chosen.step_s) + 1 if results else 1
    return np.array(
        [penalised_objective(result, objective, samples) for result in results], dtype=np.float64
    ).reshape(-1, 2)


def _scenario_reference(scenario: Scenario) -> str:
    """What a Dask worker loads the scenario from: the preset name or the file's path."""
    if scenario.source == f"preset '{scenario.name}'":
        return scenario.name
    if Path(scenario.source).is_file():
        return str(Path(scenario.source).resolve())
    raise TuningError(
        f"scenario {scenario.name}: built from {scenario.source}, it cannot be sent to Dask workers; "
        "save it as a .toml file and tune that",
        code="not_distributable",
    )


# --- the GA ----------------------------------------------------------------------------------------


def _check_settings(
    population: int, generations: int, crossover: float, mutation: float, objective: str, seed: int
) -> None:
    if objective not in OBJECTIVES:
        raise TuningError(
            f"unknown objective {objective!r}; use one of {', '.join(OBJECTIVES)}", code="unknown_objective"
        )
    check_counts(population, generations, lambda message: TuningError(message, code="invalid_setting"))
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
        raise TuningError(f"seed: expected an integer in [0, 2**64), got {seed!r}", code="invalid_setting")
    for name, probability in (("crossover", crossover), ("mutation", mutation)):
        if not (isinstance(probability, (int, float)) and 0.0 <= probability <= 1.0):
            raise TuningError(
                f"{name}: probability {probability!r} must be in [0, 1]", code="invalid_setting"
            )


def _problem(space: GainSpace, function: Any, client: Any) -> Any:
    """The pymoo problem: ``_evaluate(X, out)`` evaluates the population in one batch (or on Dask)."""
    from pymoo.core.problem import Problem  # type: ignore[import-untyped]

    class _TuningProblem(Problem):
        def __init__(self) -> None:
            super().__init__(
                n_var=len(space.names), n_obj=1, xl=np.array(space.lower), xu=np.array(space.upper)
            )
            self.last_penalised = 0

        def _evaluate(self, X: NDArray[np.float64], out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            values = evaluate_population(function, np.atleast_2d(X), client)
            self.last_penalised = int(values[:, 1].sum())
            out["F"] = values[:, 0]

    return _TuningProblem()


def _history_row(
    generation: int, algorithm: Any, problem: Any, space: GainSpace, started: float
) -> dict[str, Any]:
    """One row of :attr:`TuningResult.history` after ``generation`` (1: the initial population)."""
    F = algorithm.pop.get("F")[:, 0]
    completed = F[F < PENALTY]
    best = algorithm.opt[0]
    return {
        "generation": generation,
        "evaluations": int(algorithm.evaluator.n_eval),
        "best": float(best.F[0]),
        "mean": float(np.mean(completed)) if completed.size else None,
        "median": float(np.median(completed)) if completed.size else None,
        "penalised": problem.last_penalised,
        "best_gains": space.gains_of(best.X),
        "elapsed_s": time.perf_counter() - started,
    }


def tune(
    scenario: str | os.PathLike[str] | Scenario,
    controller: str = "pid",
    *,
    objective: str = "l2",
    population: int = 50,
    generations: int = 150,
    crossover: float = 0.8,
    mutation: float = 0.1,
    seed: int = 0,
    bounds: Mapping[str, Sequence[float]] | None = None,
    per_joint: bool = False,
    fixed: Mapping[str, Any] | None = None,
    duration: float | None = None,
    noise_seed: int | None = None,
    baseline: str = BASELINE,
    client: Any = None,
    progress: bool = True,
) -> TuningResult:
    """Tune a controller's gains on a scenario with a GA (defaults: the thesis's, §4.2.1).

    Parameters
    ----------
    scenario : str, path-like or Scenario
        A scenario preset (e.g. ``thesis-nonlinear``) or scenario TOML file.
    controller : {"pid", "filtered-pi"}
        The kind to tune (:data:`KINDS`).
    objective : {"l2", "itae"}
        What to minimise (:data:`OBJECTIVES`).
    population, generations : int
        GA population size (2 to 10 000) and number of generations (1 to 100 000); thesis: 50 and
        150.
    crossover, mutation : float
        Crossover probability per mating and mutation probability per variable; thesis 0.8 and 0.1.
    seed : int
        Seed of the GA; the same seed gives the same result.
    bounds : mapping, optional
        ``{gain: (lower, upper)}`` (``kp`` rad/rad, ``ki`` 1/s, ``kd`` s), default the kind's
        :data:`DEFAULT_BOUNDS`.
    per_joint : bool
        One gain set per joint (``filtered-pi`` only: the core's PID shares its gains).
    fixed : mapping, optional
        Further controller keys, the same for every candidate (e.g. ``{"derivative_filter_s": 0.02}``).
    duration : float, optional
        Length of each run, s (default the scenario's: 10 s for ``thesis-nonlinear``).
    noise_seed : int, optional
        Noise seed of the runs (default the scenario's); every candidate sees the same noise.
    baseline : str
        The controller to compare with (a preset or controller file), default ``thesis-ga-pid``.
    client : dask.distributed.Client, optional
        Evaluate the populations on this cluster (:func:`parapose.optimize.parallel.cluster`); default
        in process.
    progress : bool
        A tqdm progress bar on stderr, one step per generation.

    Returns
    -------
    TuningResult
        Also when no candidate completed (``stable`` False, ``objective_value`` the penalty).

    Raises
    ------
    TuningError
        A bad objective, kind, bound or GA setting; a scenario that cannot be sent to Dask.
    ScenarioError
        An unknown or malformed scenario or baseline.
    UnreachablePoseError
        The scenario's trajectory is not feasible on its robots.
    """
    from tqdm import tqdm  # type: ignore[import-untyped]

    _check_settings(population, generations, crossover, mutation, objective, seed)
    space = gain_space(controller, bounds, per_joint=per_joint, fixed=fixed)
    chosen = load_scenario(scenario)
    baseline_config = load_controller(baseline)
    reference: str | Scenario = chosen if client is None else _scenario_reference(chosen)
    function = functools.partial(
        evaluate_candidates,
        scenario=reference,
        space=space,
        objective=objective,
        duration=duration,
        seed=noise_seed,
    )
    # The fixed keys, checked by the core once before the GA (a bad key is an error, not a penalty).
    load_controller(space.controller(space.lower))
    problem = _problem(space, function, client)
    from pymoo.algorithms.soo.nonconvex.ga import GA  # type: ignore[import-untyped]

    algorithm = variation_algorithm(GA, population=population, crossover=crossover, mutation=mutation)
    history: list[dict[str, Any]] = []
    started = time.perf_counter()
    with tqdm(
        total=generations, desc=f"tune {chosen.name}", unit="gen", file=sys.stderr, disable=not progress
    ) as bar:

        def after_generation(algorithm: Any) -> None:
            history.append(_history_row(len(history) + 1, algorithm, problem, space, started))
            bar.set_postfix(best=f"{history[-1]['best']:.5g}", refresh=False)
            bar.update(1)

        evolve(problem, algorithm, generations=generations, seed=seed, after_generation=after_generation)
    wall_time = time.perf_counter() - started
    best_x = algorithm.opt[0].X
    tuned, reference_run = simulate_batch(
        chosen, [space.controller(best_x), baseline_config], duration=duration, seed=noise_seed
    )
    samples = round(tuned.duration_s / chosen.step_s) + 1
    best_value, penalised = penalised_objective(tuned, objective, samples)
    baseline_value, _ = penalised_objective(reference_run, objective, samples)
    return TuningResult(
        scenario=chosen.name,
        kind=space.kind,
        objective=objective,
        gains=space.gains_of(best_x),
        controller=space.controller(best_x),
        objective_value=best_value,
        stable=not penalised,
        baseline=baseline_config.name,
        baseline_value=baseline_value,
        metrics=tuned.metrics,
        baseline_metrics=reference_run.metrics,
        status=tuned.status,
        baseline_status=reference_run.status,
        history=history,
        settings={
            "population": population,
            "generations": generations,
            "crossover": crossover,
            "mutation": mutation,
            "seed": seed,
            "bounds": {
                name: [low, high]
                for name, low, high in zip(space.names, space.lower, space.upper, strict=True)
            },
            "per_joint": per_joint,
            "fixed": dict(space.fixed),
            "duration_s": tuned.duration_s,
            "noise_seed": tuned.seed,
            "scenario_source": chosen.source,
            "evaluated_on": "in process" if client is None else "dask",
        },
        wall_time_s=wall_time,
    )
