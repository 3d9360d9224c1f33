"""Controller tuning by a genetic algorithm on the closed-loop digital twin (``parapose.tune``):
the search space and objectives (:mod:`.space`), the search (:mod:`.tuning`), its result
(:mod:`.result`); ``docs/tuning.md``."""

from .result import (
    TuningResult,
)
from .space import (
    BASELINE,
    DEFAULT_BOUNDS,
    GAIN_UNITS,
    KINDS,
    OBJECTIVES,
    PENALTY,
    TO_OBJECTIVE_UNITS,
    GainSpace,
    TuningError,
    gain_space,
    metric_total,
)
from .tuning import (
    evaluate_candidates,
    objective_values,
    penalised_objective,
    tune,
)

__all__ = [
    "BASELINE",
    "DEFAULT_BOUNDS",
    "GAIN_UNITS",
    "KINDS",
    "OBJECTIVES",
    "PENALTY",
    "TO_OBJECTIVE_UNITS",
    "GainSpace",
    "TuningError",
    "TuningResult",
    "evaluate_candidates",
    "gain_space",
    "metric_total",
    "objective_values",
    "penalised_objective",
    "tune",
]
