"""Running a pymoo algorithm on a :class:`~.objective.BatchProblem`: generations, seed, progress, and
the per-experiment error figures of a fitted parameter set (the thesis's tables 3.2, 3.4, 3.5)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pymoo.core.callback import Callback
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.optimize import minimize

from ..errors import IdentificationError
from ..ranges import TUNING_GENERATIONS, TUNING_POPULATION, Range
from .objective import PENALTY, BatchProblem, FitData, Track, responses

__all__ = ["TrackFit", "check_ga_settings", "evolve", "run", "track_fits"]


class _Progress(Callback):  # type: ignore[misc]
    def __init__(self, bar: Any) -> None:
        super().__init__()
        self.bar = bar

    def notify(self, algorithm: Any) -> None:
        if self.bar is not None:
            self.bar.update(1)


def run(problem: BatchProblem, algorithm: Any, generations: int, seed: int, bar: Any = None) -> Any:
    """``pymoo.optimize.minimize`` for ``generations`` generations with ``seed``; ``bar`` (a tqdm bar or
    None) advances once per generation. Refuses ``generations`` outside
    :data:`~parapose.ranges.TUNING_GENERATIONS` (``out_of_range``, before anything runs) and a run in
    which no candidate was ever stable."""
    _check_count("generations", generations, TUNING_GENERATIONS)
    result = minimize(
        problem, algorithm, ("n_gen", generations), seed=seed, callback=_Progress(bar), verbose=False
    )
    F = np.atleast_2d(result.F)
    if not np.all(F < PENALTY, axis=1).any():
        raise IdentificationError(
            "every candidate the optimiser tried was refused or diverged (no stable model within the "
            "bounds); "
            "widen the bounds (--bounds-factor), check the fixed parameters, or check the data's units",
            code="no_stable_model",
        )
    return result


def _check_count(name: str, value: Any, within: Range) -> None:
    """Refuse a GA setting that is not an integer in ``within`` (``out_of_range``), naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not within.contains(int(value)):
        raise IdentificationError(
            f"{name}: expected an integer {within.describe()}, got {value!r}", code="out_of_range"
        )


def check_ga_settings(population: Any, generations: Any) -> None:
    """Refuse a GA ``population`` outside :data:`~parapose.ranges.TUNING_POPULATION` (2 to 10 000) or
    ``generations`` outside :data:`~parapose.ranges.TUNING_GENERATIONS` (1 to 100 000):
    :class:`~.errors.IdentificationError` with ``code == "out_of_range"`` naming the argument, raised
    before any data is read or any population allocated."""
    _check_count("population", population, TUNING_POPULATION)
    _check_count("generations", generations, TUNING_GENERATIONS)


def evolve(
    problem: BatchProblem,
    algorithm_class: Any,
    *,
    population: int,
    crossover: float,
    mutation: float,
    generations: int,
    seed: int,
    progress: Any = None,
    description: str = "",
) -> Any:
    """Run ``algorithm_class`` (pymoo's GA or NSGA2) with the identification's variation operators —
    SBX crossover of probability ``crossover`` (η 15) and polynomial mutation of each variable with
    probability ``mutation`` (η 20), duplicates eliminated — through :func:`run`, with a ``progress``
    bar (a tqdm-like factory, or None) labelled ``description``. ``population`` must be an integer
    in :data:`~parapose.ranges.TUNING_POPULATION` (2 to 10 000; ``out_of_range``, refused before the
    algorithm is built)."""
    check_ga_settings(population, generations)
    algorithm = algorithm_class(
        pop_size=population,
        crossover=SBX(prob=crossover, eta=15),
        mutation=PM(prob=1.0, prob_var=mutation, eta=20),
        eliminate_duplicates=True,
    )
    bar = progress(total=generations, desc=description) if progress else None
    try:
        return run(problem, algorithm, generations, seed, bar)
    finally:
        if bar is not None:
            bar.close()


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
