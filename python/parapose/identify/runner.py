"""Running the searches' genetic algorithm on a :class:`~.objective.BatchProblem` (progress, the
refusal of a run without a stable model), and the per-experiment error figures of a fitted parameter
set (the thesis's tables 3.2, 3.4, 3.5)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import IdentificationError
from ..optimize.genetic import check_counts, evolve, variation_algorithm
from .experiment import Experiment
from .objective import PENALTY, BatchProblem, FitData, Track, responses
from .results import ActuatorFit, Trace
from .space import identifiable_combinations

__all__ = [
    "SearchSettings",
    "TrackFit",
    "check_ga_settings",
    "fitted_actuator",
    "identify_by_ga",
    "track_fits",
]


def check_ga_settings(population: Any, generations: Any) -> None:
    """Refuse a GA ``population`` outside :data:`~parapose.ranges.TUNING_POPULATION` (2 to 10 000) or
    ``generations`` outside :data:`~parapose.ranges.TUNING_GENERATIONS` (1 to 100 000):
    :class:`~.errors.IdentificationError` with ``code == "out_of_range"`` naming the argument, raised
    before any data is read or any population allocated."""
    check_counts(population, generations, lambda message: IdentificationError(message, code="out_of_range"))


@dataclass(frozen=True)
class SearchSettings:
    """The genetic algorithm's settings of an identification: ``population`` (2 to 10 000),
    ``generations`` (1 to 100 000), ``crossover`` (SBX, per mating) and ``mutation`` (per variable)
    probabilities, and ``seed`` (actuator ``i``, 0-based in order, runs with ``seed + i``)."""

    population: int
    generations: int
    crossover: float
    mutation: float
    seed: int

    def check(self) -> None:
        """:func:`check_ga_settings` of the population and the generations."""
        check_ga_settings(self.population, self.generations)

    def as_dict(self, algorithm: str) -> dict[str, Any]:
        """The settings as the result's ``settings`` start: the algorithm's name, then each."""
        return {
            "algorithm": algorithm,
            "population": self.population,
            "generations": self.generations,
            "crossover": self.crossover,
            "mutation": self.mutation,
            "seed": self.seed,
        }


def identify_by_ga(
    problem: BatchProblem,
    algorithm_class: Any,
    search: SearchSettings,
    *,
    index: int,
    progress: Any = None,
    description: str = "",
) -> Any:
    """Run ``algorithm_class`` (pymoo's GA or NSGA2) with the searches' variation operators
    (:func:`parapose.optimize.genetic.variation_algorithm`) and the settings of ``search`` on actuator
    ``index`` (seed ``search.seed + index``), with a ``progress`` bar (a tqdm-like factory
    ``progress(total=..., desc=...)``, or None) labelled ``description`` that advances once per
    generation (``search`` checked by the caller before any data is read: :meth:`SearchSettings.check`).
    Refuses a run in which no candidate was ever stable (``no_stable_model``)."""
    algorithm = variation_algorithm(
        algorithm_class, population=search.population, crossover=search.crossover, mutation=search.mutation
    )
    bar = progress(total=search.generations, desc=description) if progress else None
    try:
        result = evolve(
            problem,
            algorithm,
            generations=search.generations,
            seed=search.seed + index,
            after_generation=None if bar is None else lambda _: bar.update(1),
        )
    finally:
        if bar is not None:
            bar.close()
    F = np.atleast_2d(result.F)
    if not np.all(F < PENALTY, axis=1).any():
        raise IdentificationError(
            "every candidate the optimiser tried was refused or diverged (no stable model within the "
            "bounds); "
            "widen the bounds (--bounds-factor), check the fixed parameters, or check the data's units",
            code="no_stable_model",
        )
    return result


@dataclass(frozen=True)
class TrackFit:
    """A fitted model over one experiment.

    Attributes
    ----------
    name : str
        The experiment.
    simulated_rad : ndarray, shape (N,)
        The model's angle, rad.
    norm_rad : float
        ``‖θ_sim − θ_measured‖₂``, rad (the objective).
    max_abs_deg, rms_deg : float
        Max absolute and RMS error (eq. 3.27), deg.
    """

    name: str
    simulated_rad: NDArray[np.float64]
    norm_rad: float
    max_abs_deg: float
    rms_deg: float

    def summary(self) -> dict[str, float]:
        return {"norm_rad": self.norm_rad, "max_abs_deg": self.max_abs_deg, "rms_deg": self.rms_deg}


def track_fits(
    data: FitData, values: NDArray[np.float64], tracks: tuple[Track, ...] | None = None
) -> list[TrackFit]:
    """The fit of one full parameter row over ``tracks`` (default the fitted ones)."""
    out = []
    for track in tracks if tracks is not None else data.tracks:
        angles, codes = responses(data, values[None, :], track)
        if codes[0] is not None:
            raise IdentificationError(
                f"the fitted model has no response over {track.name!r} ({codes[0]}); it is unstable there",
                code="unstable_fit",
            )
        error = angles[0] - track.measured_rad
        out.append(
            TrackFit(
                track.name,
                angles[0],
                float(np.linalg.norm(error)),
                math.degrees(float(np.max(np.abs(error)))),
                math.degrees(float(np.sqrt(np.mean(error**2)))),
            )
        )
    return out


def fitted_actuator(
    kind: str,
    label: str,
    data: FitData,
    values: NDArray[np.float64],
    tracks: tuple[Track, ...],
    experiments: list[Experiment],
    *,
    evaluations: int,
    started: float,
    **nonlinear: Any,
) -> ActuatorFit:
    """The identification of actuator ``label``: the full parameter row ``values`` of the ``kind``
    model, its errors over ``tracks`` (the fitted and the held-out ones, of ``experiments``) and the
    traces for the figures; ``evaluations`` of the model, wall time since ``started``
    (``time.perf_counter``); ``nonlinear``: the front's ``points`` and ``front_rad``."""
    errors = track_fits(data, values, tracks)
    by_name = {experiment.name: experiment for experiment in experiments}
    parameters = data.space.as_dict(values)
    return ActuatorFit(
        actuator=label,
        parameters=parameters,
        combinations=identifiable_combinations(kind, parameters),
        errors={e.name: e.summary() for e in errors},
        **nonlinear,
        evaluations=evaluations,
        seconds=time.perf_counter() - started,
        traces={
            e.name: Trace(by_name[e.name].time_s, t.measured_rad, e.simulated_rad)
            for e, t in zip(errors, tracks, strict=True)
        },
    )
