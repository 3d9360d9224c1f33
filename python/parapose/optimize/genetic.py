"""The one genetic-algorithm driver of Parapose's searches: controller tuning (:mod:`parapose.tune`,
pymoo's GA) and actuator identification (:mod:`parapose.identify`, pymoo's GA and NSGA-II).

The variation operators are stated here once: simulated binary crossover (SBX) of probability
``crossover`` per mating with distribution index :data:`SBX_ETA`, polynomial mutation (PM) of each
variable with probability ``mutation`` and distribution index :data:`PM_ETA`, duplicates
eliminated; selection and survival are the algorithm's own (GA: tournament, elitist; NSGA-II:
non-dominated sorting with crowding). The population size and the number of generations lie in
:data:`~parapose.ranges.TUNING_POPULATION` (2 to 10 000) and
:data:`~parapose.ranges.TUNING_GENERATIONS` (1 to 100 000), checked before anything is built.

Determinism: the algorithm's random stream is ``numpy.random.default_rng(seed)`` (pymoo's), so the
same problem, settings and seed give the same result. A population is evaluated in one call of the
problem (:func:`~parapose.optimize.parallel.evaluate_population`: in process or on a Dask cluster).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..ranges import TUNING_GENERATIONS, TUNING_POPULATION, Range

__all__ = ["PM_ETA", "SBX_ETA", "check_counts", "evolve", "variation_algorithm"]

SBX_ETA = 15.0
"""Distribution index of the SBX crossover (larger: children nearer their parents)."""
PM_ETA = 20.0
"""Distribution index of the polynomial mutation (larger: smaller steps)."""


def check_counts(population: Any, generations: Any, refusal: Callable[[str], Exception]) -> None:
    """Refuse a ``population`` outside :data:`~parapose.ranges.TUNING_POPULATION` or ``generations``
    outside :data:`~parapose.ranges.TUNING_GENERATIONS` (in that order): raise ``refusal(message)``,
    the message naming the argument, its range and the value given (each search raises its own error
    class and code)."""
    for name, value, within in (
        ("population", population, TUNING_POPULATION),
        ("generations", generations, TUNING_GENERATIONS),
    ):
        if not _is_count_in(value, within):
            raise refusal(f"{name}: expected an integer {within.describe()}, got {value!r}")


def _is_count_in(value: Any, within: Range) -> bool:
    return (
        not isinstance(value, bool) and isinstance(value, (int, np.integer)) and within.contains(int(value))
    )


def variation_algorithm(algorithm_class: Any, *, population: int, crossover: float, mutation: float) -> Any:
    """``algorithm_class`` (pymoo's ``GA`` or ``NSGA2``) of ``population`` individuals with the
    operators of this module: SBX (probability ``crossover``, η :data:`SBX_ETA`), PM of each variable
    (probability ``mutation``, η :data:`PM_ETA`), duplicates eliminated."""
    from pymoo.operators.crossover.sbx import SBX  # type: ignore[import-untyped]
    from pymoo.operators.mutation.pm import PM  # type: ignore[import-untyped]

    return algorithm_class(
        pop_size=population,
        crossover=SBX(prob=crossover, eta=SBX_ETA),
        mutation=PM(prob=1.0, prob_var=mutation, eta=PM_ETA),
        eliminate_duplicates=True,
    )


def evolve(
    problem: Any,
    algorithm: Any,
    *,
    generations: int,
    seed: int,
    after_generation: Callable[[Any], None] | None = None,
) -> Any:
    """Run ``algorithm`` on ``problem`` for ``generations`` generations (the first: the initial
    population) from ``seed``, calling ``after_generation(algorithm)`` after each one (progress,
    history); returns pymoo's result (``X``, ``F`` of the best or of the non-dominated front)."""
    algorithm.setup(problem, termination=("n_gen", generations), seed=seed, verbose=False)
    while algorithm.has_next():
        algorithm.next()
        if after_generation is not None:
            after_generation(algorithm)
    return algorithm.result()
