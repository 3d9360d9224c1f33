"""Controller tuning by a genetic algorithm on the closed-loop digital twin (thesis §4.2.1).

:func:`tune` searches the gains of a joint-space controller (``pid``: ``Kp``, ``Ki``, ``Kd`` on the
six joints, as the thesis's table 4.4; ``filtered-pi``: ``Kp``, ``Ki``, shared or one pair per
joint) with pymoo's single-objective GA. Every generation's population is evaluated in **one**
call of the Rust batch simulator (:func:`parapose.simulation.simulate_batch`, all cores) from the
problem's ``_evaluate(X, out)``, through :func:`parapose.parallel.evaluate_population`, so the same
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
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .errors import ParaposeError
from .parallel import evaluate_population
from .ranges import TUNING_GENERATIONS, TUNING_POPULATION
from .scenario import Scenario, load_controller, load_scenario
from .simulation import AXES, SimulationResult, simulate_batch

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "BASELINE",
    "DEFAULT_BOUNDS",
    "GAIN_UNITS",
    "KINDS",
    "OBJECTIVES",
    "PENALTY",
    "GainSpace",
    "TuningError",
    "TuningResult",
    "evaluate_candidates",
    "gain_space",
    "objective_values",
    "penalised_objective",
    "tune",
]

OBJECTIVES: dict[str, str] = {
    "l2": "sqrt((1/T) ∫ |e|² dt) of the pose error (thesis eq. 4.16, normalised by √T), mm (angles in deg)",
    "itae": "Σ over the six axes of ∫ t|e| dt, mm s² (angles in deg s²)",
}
"""The objectives :func:`tune` minimises, with their definitions."""

KINDS: dict[str, tuple[str, ...]] = {"pid": ("kp", "ki", "kd"), "filtered-pi": ("kp", "ki")}
"""The controller kinds that can be tuned and their gains (the core's keys: ``kp`` rad/rad,
``ki`` 1/s, ``kd`` s)."""

GAIN_UNITS: dict[str, str] = {"kp": "rad/rad", "ki": "1/s", "kd": "s"}
"""Units of the gains."""

DEFAULT_BOUNDS: dict[str, dict[str, tuple[float, float]]] = {
    "pid": {"kp": (0.0, 50.0), "ki": (0.0, 600.0), "kd": (0.0, 5.0)},
    "filtered-pi": {"kp": (0.0, 10.0), "ki": (0.0, 50.0)},
}
"""Default search bounds ``(lower, upper)`` per kind and gain (``kp`` rad/rad, ``ki`` 1/s, ``kd`` s).
The thesis's controllers lie inside: PID table 4.1 (Kp 12, Ki 100, Kd 0.2) and table 4.4 (Kp 7.627,
Ki 7.692, Kd 2.561); PI table 5.6 (Kp 0.8-1.1, Ki 3.75-3.9). The upper bounds reach into the unstable
region (the penalty handles it), so the search is limited by stability rather than by the box. The
core needs gains ``>= 0``."""

BASELINE = "thesis-ga-pid"
"""The controller a tuned one is compared with by default (thesis table 4.4)."""

PENALTY = 1.0e6
"""Scale of the penalty of a candidate whose run does not complete (see the module docstring)."""

_POSITION = np.array([True, True, True, False, False, False])
"""Axes whose metrics are in mm (the others are rad, weighed in degrees)."""
_TO_OBJECTIVE_UNITS = np.where(_POSITION, 1.0, 180.0 / math.pi)


class TuningError(ParaposeError, ValueError):
    """A tuning setting is wrong (objective, kind, bounds, population, ...) or a run cannot be done.

    Codes: ``unknown_objective``, ``unknown_kind``, ``invalid_bounds``, ``invalid_setting``,
    ``not_distributable``, ``bad_result_file``.
    """

    code = "tuning"


# --- the search space ------------------------------------------------------------------------------


@dataclass(frozen=True)
class GainSpace:
    """The decision variables: which controller, which gains, their bounds.

    Attributes
    ----------
    kind : str
        ``"pid"`` or ``"filtered-pi"`` (:data:`KINDS`).
    gains : tuple of str
        The gain names of the controller, e.g. ``("kp", "ki", "kd")``.
    per_joint : bool
        One value of every gain per joint (6 × gains variables) instead of one for all six joints.
    lower, upper : tuple of float
        Bounds of each variable, in the order of :attr:`names`.
    fixed : dict
        Further keys of the core's controller configuration, the same for every candidate
        (e.g. ``{"derivative_filter_s": 0.01}``); empty for the core's defaults (those of the presets).
    """

    kind: str
    gains: tuple[str, ...]
    per_joint: bool
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    fixed: Mapping[str, Any] = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        """The variable names: ``kp, ki, kd`` or ``kp1 … kp6, ki1 … ki6``."""
        if not self.per_joint:
            return self.gains
        return tuple(f"{gain}{joint}" for gain in self.gains for joint in range(1, 7))

    def controller(self, x: Sequence[float] | NDArray[np.float64]) -> dict[str, Any]:
        """The core's controller configuration of one candidate ``x`` (shape ``(len(names),)``)."""
        values = [float(value) for value in x]
        spec: dict[str, Any] = {"kind": self.kind, **self.fixed}
        for index, gain in enumerate(self.gains):
            spec[gain] = values[index * 6 : index * 6 + 6] if self.per_joint else values[index]
        return spec

    def gains_of(self, x: Sequence[float] | NDArray[np.float64]) -> dict[str, Any]:
        """``{gain: value}`` (or ``{gain: [six values]}`` per joint) of one candidate."""
        spec = self.controller(x)
        return {gain: spec[gain] for gain in self.gains}


def _bound_pair(name: str, value: Any) -> tuple[float, float]:
    try:
        lower, upper = (float(item) for item in value)
    except (TypeError, ValueError):
        raise TuningError(
            f"bounds[{name!r}]: expected (lower, upper), got {value!r}", code="invalid_bounds"
        ) from None
    if not (math.isfinite(lower) and math.isfinite(upper)):
        raise TuningError(
            f"bounds[{name!r}]: {value!r} is not finite; give finite numbers", code="invalid_bounds"
        )
    if lower < 0:
        raise TuningError(
            f"bounds[{name!r}]: lower bound {lower:g} < 0; the core's gains must be >= 0",
            code="invalid_bounds",
        )
    if upper <= lower:
        raise TuningError(
            f"bounds[{name!r}]: upper {upper:g} must be greater than lower {lower:g}", code="invalid_bounds"
        )
    return lower, upper


def gain_space(
    kind: str = "pid",
    bounds: Mapping[str, Sequence[float]] | None = None,
    *,
    per_joint: bool = False,
    fixed: Mapping[str, Any] | None = None,
) -> GainSpace:
    """A validated :class:`GainSpace`.

    Parameters
    ----------
    kind : {"pid", "filtered-pi"}
        The controller to tune (``"pi"`` is accepted for ``"filtered-pi"``).
    bounds : mapping, optional
        ``{gain: (lower, upper)}`` for some of the kind's gains (``kp`` rad/rad, ``ki`` 1/s, ``kd`` s);
        the others keep the kind's :data:`DEFAULT_BOUNDS`. Per joint, the same bounds apply to every joint.
    per_joint : bool
        Six values of every gain. The core's PID has one gain set for the six joints, so this needs
        ``kind = "filtered-pi"``.
    fixed : mapping, optional
        Further controller keys (e.g. ``derivative_filter_s``), validated by the core with the run.

    Raises
    ------
    TuningError
        ``unknown_kind``, ``invalid_bounds`` (unknown gain, not a pair, not finite, negative, empty).
    """
    kind = "filtered-pi" if kind == "pi" else kind
    if kind not in KINDS:
        raise TuningError(
            f"controller kind {kind!r} cannot be tuned; use one of {', '.join(KINDS)}", code="unknown_kind"
        )
    if per_joint and kind == "pid":
        raise TuningError(
            "per-joint gains: the core's PID has one gain set for the six joints; tune per joint with "
            "kind 'filtered-pi' (Kp, Ki per joint), or tune the PID's shared gains",
            code="invalid_setting",
        )
    gains = KINDS[kind]
    given = dict(bounds or {})
    unknown = [name for name in given if name not in gains]
    if unknown:
        raise TuningError(
            f"bounds: unknown gain {unknown[0]!r} for {kind}; its gains are {', '.join(gains)}",
            code="invalid_bounds",
        )
    pairs = [_bound_pair(gain, given.get(gain, DEFAULT_BOUNDS[kind][gain])) for gain in gains]
    repeat = 6 if per_joint else 1
    lower = tuple(pair[0] for pair in pairs for _ in range(repeat))
    upper = tuple(pair[1] for pair in pairs for _ in range(repeat))
    extra = dict(fixed or {})
    clash = [key for key in extra if key in gains or key == "kind"]
    if clash:
        raise TuningError(
            f"fixed: {clash[0]!r} is a tuned variable, not a fixed setting", code="invalid_setting"
        )
    return GainSpace(kind, gains, per_joint, lower, upper, extra)


# --- the objective ---------------------------------------------------------------------------------


def objective_values(result: SimulationResult, objective: str) -> float:
    """The objective (:data:`OBJECTIVES`) of one completed run; NaN when its metrics are undefined.

    The penalty of a run that did not complete is applied by the caller.
    """
    if objective == "l2":
        rms = np.array([result.metrics[axis]["rms"] for axis in AXES]) * _TO_OBJECTIVE_UNITS
        return float(np.sqrt(np.sum(rms**2)))
    itae = np.array([result.metrics[axis]["itae"] for axis in AXES]) * _TO_OBJECTIVE_UNITS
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


# --- the result ------------------------------------------------------------------------------------


def _nan_none(value: Any) -> Any:
    """NaN and infinities as None, recursively (JSON has no NaN)."""
    if isinstance(value, dict):
        return {key: _nan_none(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_nan_none(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _none_nan(metrics: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, float]]:
    """Metrics read from JSON: None back to NaN."""
    return {
        axis: {key: math.nan if value is None else float(value) for key, value in row.items()}
        for axis, row in metrics.items()
    }


@dataclass(frozen=True, eq=False)
class TuningResult:
    """The outcome of :func:`tune`: best gains, objective, history, and the baseline comparison.

    Attributes
    ----------
    scenario : str
        The scenario's name.
    kind : str
        The tuned controller's kind (``pid``, ``filtered-pi``).
    objective : str
        ``l2`` or ``itae`` (:data:`OBJECTIVES`).
    gains : dict
        The best gains, ``{"kp": …, "ki": …, "kd": …}`` (``kp`` rad/rad, ``ki`` 1/s, ``kd`` s; six
        values each per joint).
    controller : dict
        The core's controller configuration of the best candidate (``{"kind": "pid", …}``, SI).
    objective_value : float
        Its objective (mm, or mm s² for ``itae``); the penalty when no candidate completed.
    stable : bool
        Whether the best candidate's run completed (False: every candidate in the bounds failed).
    baseline : str
        The controller compared with (default ``thesis-ga-pid``).
    baseline_value : float
        The baseline's objective on the same runs (the penalty if it did not complete).
    metrics, baseline_metrics : dict
        ``{axis: {metric: value}}`` of the best candidate's and the baseline's runs (mm and rad, as
        :class:`~parapose.simulation.SimulationResult`; lag NaN).
    status, baseline_status : str
        How those two runs ended.
    history : list of dict
        Per generation: ``generation``, ``evaluations`` (cumulative), ``best`` (objective of the best
        so far), ``mean`` and ``median`` of the completed candidates of the population, ``penalised``
        (candidates of that generation's evaluation that did not complete), ``best_gains``, ``elapsed_s``.
    settings : dict
        ``population``, ``generations``, ``crossover``, ``mutation``, ``seed``, ``bounds``
        (``{variable: [lower, upper]}``), ``per_joint``, ``fixed``, ``duration_s``, ``noise_seed``,
        ``scenario_source``.
    wall_time_s : float
        Wall time of the GA, s.
    """

    scenario: str
    kind: str
    objective: str
    gains: dict[str, Any]
    controller: dict[str, Any]
    objective_value: float
    stable: bool
    baseline: str
    baseline_value: float
    metrics: dict[str, dict[str, float]]
    baseline_metrics: dict[str, dict[str, float]]
    status: str
    baseline_status: str
    history: list[dict[str, Any]]
    settings: dict[str, Any]
    wall_time_s: float

    # --- comparisons -----------------------------------------------------------------------------

    @property
    def itae(self) -> float:
        """The best candidate's total ITAE, mm s² (angles in deg s²), as the ``itae`` objective."""
        return _total(self.metrics, "itae")

    @property
    def baseline_itae(self) -> float:
        """The baseline's total ITAE, same units."""
        return _total(self.baseline_metrics, "itae")

    @property
    def beats_baseline(self) -> dict[str, bool]:
        """``{"objective", "itae", "itae_every_axis"}``: where the tuned controller is strictly better."""
        every = all(
            self.metrics[axis]["itae"] < self.baseline_metrics[axis]["itae"]
            or not math.isfinite(self.baseline_metrics[axis]["itae"])
            for axis in AXES
        )
        return {
            "objective": self.stable and self.objective_value < self.baseline_value,
            "itae": self.stable and self.itae < self.baseline_itae,
            "itae_every_axis": self.stable and every,
        }

    # --- output ------------------------------------------------------------------------------------

    def controller_name(self) -> str:
        """The name written in the controller file: ``tuned-<kind>-<scenario>-<objective>``."""
        return f"tuned-{self.kind}-{self.scenario}-{self.objective}"

    def controller_toml(self) -> str:
        """A controller file (``docs/tuning.md``) that :func:`~parapose.scenario.load_controller` reads."""
        import tomli_w

        description = (
            f"{self.kind} tuned by GA on {self.scenario}, objective {self.objective} = "
            f"{self.objective_value:.6g} ({self.baseline}: {self.baseline_value:.6g}), "
            f"GA seed {self.settings['seed']}"
        )
        document = {"name": self.controller_name(), "description": description, "controller": self.controller}
        header = "# Written by parapose tune (docs/tuning.md): kp rad/rad, ki 1/s, kd s.\n"
        return header + tomli_w.dumps(document)

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (NaN as None); :meth:`load` reads it back."""
        return _nan_none(
            {
                "scenario": self.scenario,
                "kind": self.kind,
                "objective": self.objective,
                "objective_definition": OBJECTIVES[self.objective],
                "gains": self.gains,
                "gain_units": {gain: GAIN_UNITS[gain] for gain in self.gains},
                "controller": self.controller,
                "objective_value": self.objective_value,
                "stable": self.stable,
                "status": self.status,
                "itae": self.itae,
                "baseline": self.baseline,
                "baseline_value": self.baseline_value,
                "baseline_status": self.baseline_status,
                "baseline_itae": self.baseline_itae,
                "beats_baseline": self.beats_baseline,
                "metrics": self.metrics,
                "baseline_metrics": self.baseline_metrics,
                "settings": self.settings,
                "wall_time_s": self.wall_time_s,
                "history": self.history,
            }
        )

    def to_json(self) -> str:
        """:meth:`to_dict` as one indented JSON document."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def plot(self) -> Figure:
        """Convergence: best objective so far and the population's median per generation (log scale),
        with the baseline's objective as a horizontal line."""
        from matplotlib.figure import Figure

        figure = Figure(figsize=(7.0, 4.0), layout="constrained")
        axes = figure.add_subplot()
        generations = [row["generation"] for row in self.history]
        median = [math.nan if row["median"] is None else row["median"] for row in self.history]
        axes.plot(generations, [row["best"] for row in self.history], label="best so far", color="C0")
        axes.plot(generations, median, label="population median (completed runs)", color="C1", alpha=0.7)
        if math.isfinite(self.baseline_value) and self.baseline_value < PENALTY:
            axes.axhline(self.baseline_value, color="C3", linestyle="--", label=self.baseline)
        axes.set_yscale("log")
        axes.set_xlabel("generation")
        unit = "mm" if self.objective == "l2" else "mm s²"
        axes.set_ylabel(f"objective {self.objective} ({unit})")
        axes.set_title(f"GA tuning of {self.kind} on {self.scenario}", fontsize=10)
        axes.grid(True, which="both", alpha=0.3)
        axes.legend(fontsize=8)
        return figure

    def save(self, directory: str | os.PathLike[str], *, figures: bool = True) -> list[Path]:
        """Write ``tuning.json``, ``controller.toml`` (only when :attr:`stable`) and, with
        ``figures``, ``convergence.png`` into ``directory`` (created). Returns the paths written."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        summary = out / "tuning.json"
        summary.write_text(self.to_json() + "\n", encoding="utf-8")
        files = [summary]
        if self.stable:
            preset = out / "controller.toml"
            preset.write_text(self.controller_toml(), encoding="utf-8")
            files.append(preset)
        if figures:
            from .plots import save_figure

            files.append(save_figure(self.plot(), out / "convergence.png"))
        return files

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> TuningResult:
        """The result saved by :meth:`save` in ``directory`` (its ``tuning.json``).

        Raises
        ------
        TuningError
            ``bad_result_file`` when the file is missing or not a tuning result.
        """
        path = Path(directory) / "tuning.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            return cls(
                scenario=data["scenario"],
                kind=data["kind"],
                objective=data["objective"],
                gains=data["gains"],
                controller=data["controller"],
                objective_value=float(data["objective_value"]),
                stable=bool(data["stable"]),
                baseline=data["baseline"],
                baseline_value=float(data["baseline_value"]),
                metrics=_none_nan(data["metrics"]),
                baseline_metrics=_none_nan(data["baseline_metrics"]),
                status=data["status"],
                baseline_status=data["baseline_status"],
                history=data["history"],
                settings=data["settings"],
                wall_time_s=float(data["wall_time_s"]),
            )
        except FileNotFoundError:
            raise TuningError(
                f"{path}: not found; give the --out folder of a tuning run", code="bad_result_file"
            ) from None
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise TuningError(
                f"{path}: not a tuning result ({type(error).__name__}: {error})", code="bad_result_file"
            ) from None


def _total(metrics: Mapping[str, Mapping[str, float]], metric: str) -> float:
    """``Σ_axes metric`` with the angles in degrees (mm and deg units)."""
    return float(np.sum(np.array([metrics[axis][metric] for axis in AXES]) * _TO_OBJECTIVE_UNITS))


# --- the GA ----------------------------------------------------------------------------------------


def _check_settings(
    population: int, generations: int, crossover: float, mutation: float, objective: str, seed: int
) -> None:
    if objective not in OBJECTIVES:
        raise TuningError(
            f"unknown objective {objective!r}; use one of {', '.join(OBJECTIVES)}", code="unknown_objective"
        )
    for name, value, within in (
        ("population", population, TUNING_POPULATION),
        ("generations", generations, TUNING_GENERATIONS),
    ):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not within.contains(value):
            raise TuningError(
                f"{name}: expected an integer {within.describe()}, got {value!r}", code="invalid_setting"
            )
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


def _algorithm(population: int, crossover: float, mutation: float) -> Any:
    """pymoo's GA: random initial population, tournament selection, SBX crossover with probability
    ``crossover``, polynomial mutation of each variable with probability ``mutation``, elitist survival."""
    from pymoo.algorithms.soo.nonconvex.ga import GA  # type: ignore[import-untyped]
    from pymoo.operators.crossover.sbx import SBX  # type: ignore[import-untyped]
    from pymoo.operators.mutation.pm import PM  # type: ignore[import-untyped]

    return GA(
        pop_size=population,
        crossover=SBX(prob=crossover),
        mutation=PM(prob=1.0, prob_var=mutation),
        eliminate_duplicates=True,
    )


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
        Evaluate the populations on this cluster (:func:`parapose.parallel.cluster`); default in process.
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
    algorithm = _algorithm(population, crossover, mutation)
    algorithm.setup(problem, termination=("n_gen", generations), seed=seed, verbose=False)
    history: list[dict[str, Any]] = []
    started = time.perf_counter()
    with tqdm(
        total=generations, desc=f"tune {chosen.name}", unit="gen", file=sys.stderr, disable=not progress
    ) as bar:
        while algorithm.has_next():
            algorithm.next()
            history.append(_history_row(len(history) + 1, algorithm, problem, space, started))
            bar.set_postfix(best=f"{history[-1]['best']:.5g}", refresh=False)
            bar.update(1)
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
