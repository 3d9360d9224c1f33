"""Linear model identification (thesis §3.3.1): a GA fits the linear BLDC model and the servo's
``Kp, Kd`` to one recorded response (the pulse), objective ``‖θ_r − θ_a‖₂`` (eq. 3.25).

Defaults as the thesis: population 200, crossover probability 0.6 (pymoo's SBX), mutation probability
0.01 per variable (polynomial mutation). ``L`` and ``R`` are fixed by default: the angle response
determines only three combinations of the five motor parameters (see :mod:`.space`). Each actuator
is identified on its own, actuator ``i`` (0-based, in order) with seed ``seed + i``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA

from ..actuators import LinearMotor, Servo
from ..actuators.model_file import servo_dict
from ..errors import IdentificationError
from .experiment import Experiment, as_experiments, common_actuators, pick
from .objective import BatchProblem, fit_data, polish
from .results import IdentificationResult
from .runner import SearchSettings, fitted_actuator, identify_by_ga
from .space import DEFAULT_BOUNDS_FACTOR, linear_space

__all__ = ["identify_linear"]


def identify_linear(
    experiments: Mapping[str, Experiment] | str | os.PathLike[str],
    *,
    fit: str = "pulse",
    validate: str | None = "validation",
    actuators: list[str] | None = None,
    population: int = 200,
    generations: int = 100,
    crossover: float = 0.6,
    mutation: float = 0.01,
    seed: int = 0,
    fixed: Mapping[str, float | None] | None = None,
    bounds_factor: float = DEFAULT_BOUNDS_FACTOR,
    polish_best: bool = False,
    nominal: LinearMotor | None = None,
    servo: Servo | None = None,
    client: Any = None,
    progress: Any = None,
    data_name: str = "",
) -> IdentificationResult:
    """Fit the linear model and the servo gains to experiment ``fit`` of each actuator.

    Parameters
    ----------
    experiments : mapping of name to Experiment, or a folder
        The recorded data (a folder of CSV files is read by :func:`~.experiment.load_experiments`).
    fit : str
        The experiment fitted (a setpoint input: the servo is part of the fit).
    validate : str or None
        A held-out experiment to report errors on; skipped if the data has none of that name.
    actuators : list of str, optional
        Which actuators (default: every one in the data).
    population, generations, crossover, mutation, seed
        The GA's settings (defaults: the thesis's; generations not stated there); population 2 to
        10 000, generations 1 to 100 000 (``out_of_range`` otherwise, before any data is read).
    fixed : mapping, optional
        Parameters held fixed (name → value, None for the nominal); default ``L`` and ``R``.
    bounds_factor : float
        Free parameters searched within ``[nominal / f, nominal · f]`` (log scale).
    polish_best : bool
        Refine the GA's best by ``scipy.optimize.least_squares``.
    nominal, servo
        The centre of the search (default table 3.1); ``servo`` also gives the voltage limit and
        the derivative filter, which are not fitted.
    client
        A Dask client (or None: in process).
    progress
        A tqdm-like bar factory ``progress(total=..., desc=...)`` or None.
    """
    servo = servo or Servo()
    search = SearchSettings(population, generations, crossover, mutation, seed)
    search.check()
    space = linear_space(nominal, servo, fixed, bounds_factor)
    if not data_name and isinstance(experiments, (str, os.PathLike)):
        data_name = os.fspath(experiments)
    experiments = as_experiments(experiments)
    fitted = pick(experiments, fit, "the linear fit")
    if fitted.input_kind != "setpoint":
        raise IdentificationError(
            f"experiment {fit!r} has a voltage input; the linear identification fits the servo as well and "
            "needs an angle-setpoint experiment (setpoint_deg)",
            code="wrong_input",
        )
    held_out = experiments.get(validate) if validate else None
    labels = common_actuators([fitted] + ([held_out] if held_out else []), actuators)
    fits = []
    for index, label in enumerate(labels):
        started = time.perf_counter()
        data = fit_data(space, [fitted], label, servo)
        problem = BatchProblem(data, client)
        result = identify_by_ga(
            problem, GA, search, index=index, progress=progress, description=f"linear GA, actuator {label}"
        )
        x = np.atleast_1d(result.X)
        evaluations = problem.evaluations
        if polish_best:
            x, info = polish(data, x)
            evaluations += int(info.nfev) + int(info.njev) * (1 + space.n_var)
        values = space.full(x[None, :])[0]
        tracks = data.tracks
        if held_out is not None:
            tracks = tracks + fit_data(space, [held_out], label, servo).tracks
        fitted_experiments = [fitted, *([held_out] if held_out else [])]
        fits.append(
            fitted_actuator(
                "linear",
                label,
                data,
                values,
                tracks,
                fitted_experiments,
                evaluations=evaluations,
                started=started,
            )
        )
    notes = [
        f"Fixed (not identifiable from an angle record): {space.fixed_text()}.",
        "The angle response determines only b0 = K/(J L), a2 = R/L + b/J, a1 = (b R + K^2)/(J L); "
        "through the servo b0 and kp, kd enter as b0 kp and b0 kd, separated only by the voltage "
        "saturation: compare those "
        "combinations, not K, J, b one by one.",
    ]
    return IdentificationResult(
        kind="linear",
        data=data_name,
        fitted=[fitted.name],
        validation=held_out.name if held_out else None,
        fixed=space.fixed_values,
        settings={
            **search.as_dict("GA (pymoo)"),
            "bounds_factor": bounds_factor,
            "polish": polish_best,
            "servo": servo_dict(servo),
            "free": list(space.free_names),
        },
        notes=notes,
        actuators=fits,
    )
