"""Actuator identification (thesis chapter 3): fit the actuator models to recorded responses.

- :mod:`.experiment` — the experiment CSV format (docs/experiment-file.md) and its loader.
- :mod:`.synthetic` — :func:`record_synthetic`: experiments of the digital twin's six actuators with
  their hidden truth (``parapose identify record --synthetic``).
- :mod:`.record` — :func:`~.record.record_on_robot`: the same experiments on the robot through any
  actuator driver of a run file, checked before motion (``parapose identify record RUN.toml``).
- :mod:`.space` — what is searched: parameters, bounds, the ones fixed because an angle record cannot
  determine them, and the identifiable combinations.
- :mod:`.objective` — the batched objectives (one call into Rust per population), the pymoo problem
  (in process or on Dask), the least-squares polish.
- :func:`identify_linear` (GA, §3.3.1) and :func:`identify_nonlinear` (NSGA-II on J1, J2, Pareto
  points A, B, C, §3.3.2), giving an :class:`IdentificationResult` that saves itself
  (``result.json``, ``parameters.toml``, figures) and reloads with :func:`load_identification`.
"""

from ..errors import ExperimentFileError, IdentificationError
from .experiment import Experiment, load_experiment, load_experiments, write_experiment
from .linear import identify_linear
from .nonlinear import TRADE_OFF_RULE, identify_nonlinear, trade_off_index
from .results import ActuatorFit, IdentificationResult, load_identification
from .space import ParameterSpace, identifiable_combinations, linear_space, nonlinear_space
from .synthetic import SyntheticRecord, record_synthetic

__all__ = [
    "TRADE_OFF_RULE",
    "ActuatorFit",
    "Experiment",
    "ExperimentFileError",
    "IdentificationError",
    "IdentificationResult",
    "ParameterSpace",
    "SyntheticRecord",
    "identifiable_combinations",
    "identify_linear",
    "identify_nonlinear",
    "linear_space",
    "load_experiment",
    "load_experiments",
    "load_identification",
    "nonlinear_space",
    "record_synthetic",
    "trade_off_index",
    "write_experiment",
]
