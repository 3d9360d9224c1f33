"""Controller tuning by a genetic algorithm on the closed-loop digital twin (``parapose.tune``,
``docs/tuning.md``): :func:`tune` (:mod:`.tuning`, the search) gives a :class:`TuningResult`
(:mod:`.result`); the search space, objectives and penalty are in :mod:`.space`."""

from .result import TuningResult
from .space import TuningError
from .tuning import tune

__all__ = ["TuningError", "TuningResult", "tune"]
