"""The searches' one GA driver (``parapose.optimize.genetic``): the settings' refusals, the
operators, one callback per generation, and the same result for the same seed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.problem import Problem

from parapose.optimize.genetic import PM_ETA, SBX_ETA, check_counts, evolve, variation_algorithm


class Bowl(Problem):  # type: ignore[misc]
    """``‖x − 1.3‖²`` (and ``‖x − 3‖²`` as a second objective) on ``[0, 5]³``."""

    def __init__(self, n_obj: int = 1) -> None:
        super().__init__(n_var=3, n_obj=n_obj, xl=np.zeros(3), xu=np.full(3, 5.0))

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        near = ((X - 1.3) ** 2).sum(axis=1)
        out["F"] = near if self.n_obj == 1 else np.column_stack([near, ((X - 3.0) ** 2).sum(axis=1)])


@pytest.mark.parametrize(
    ("population", "generations", "named"),
    [
        (1, 10, "population"),
        (10_001, 10, "population"),
        (True, 10, "population"),
        (10, 0, "generations"),
        (10, 2.0, "generations"),
    ],
)
def test_counts_out_of_range_are_refused_naming_the_argument(
    population: Any, generations: Any, named: str
) -> None:
    with pytest.raises(ValueError, match=rf"^{named}: expected an integer"):
        check_counts(population, generations, ValueError)


def test_counts_in_range_pass() -> None:
    check_counts(2, 1, ValueError)
    check_counts(np.int64(10_000), 100_000, ValueError)


def test_the_operators_are_the_stated_ones() -> None:
    algorithm = variation_algorithm(GA, population=12, crossover=0.7, mutation=0.2)
    assert algorithm.pop_size == 12
    assert algorithm.mating.crossover.prob.value == 0.7
    assert algorithm.mating.crossover.eta.value == SBX_ETA
    assert algorithm.mating.mutation.prob.value == 1.0
    assert algorithm.mating.mutation.prob_var.value == 0.2
    assert algorithm.mating.mutation.eta.value == PM_ETA


@pytest.mark.parametrize(("algorithm_class", "n_obj"), [(GA, 1), (NSGA2, 2)])
def test_one_callback_per_generation_and_the_same_result_for_the_same_seed(
    algorithm_class: Any, n_obj: int
) -> None:
    def run(seed: int) -> tuple[Any, list[int]]:
        seen: list[int] = []
        algorithm = variation_algorithm(algorithm_class, population=20, crossover=0.8, mutation=0.1)
        result = evolve(
            Bowl(n_obj), algorithm, generations=8, seed=seed, after_generation=lambda a: seen.append(a.n_gen)
        )
        return result, seen

    first, generations = run(4)
    again, _ = run(4)
    assert len(generations) == 8 and generations == sorted(set(generations))
    np.testing.assert_array_equal(first.X, again.X)
    np.testing.assert_array_equal(first.F, again.F)
    if n_obj == 1:
        assert float(first.F[0]) < 0.5  # the bowl's minimum is 0 at x = 1.3
