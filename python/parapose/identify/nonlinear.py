"""Nonlinear model identification (thesis §3.3.2): NSGA-II on ``K1 … K8`` with two objectives,
``J1 = ‖θ_e^P − θ_s^P‖₂`` (the pulse response, eq. 3.28) and ``J2 = ‖θ_e^S − θ_s^S‖₂`` (the sine
response, eq. 3.29), then three points of the Pareto front and a check on a held-out experiment.

Defaults as the thesis: population 250, crossover probability 0.8 (SBX), mutation probability 0.1
per variable (polynomial mutation), here 100 generations. ``K6`` is fixed by default (the current
scale is not observable, see :mod:`.space`). The servo is the table 3.1 PD unless another is given
(the thesis reused the linear identification's).

Points of the front (fig. 3.12, table 3.3): **A** the best J2, **C** the best J1, **B** the
trade-off, chosen by achievement scalarisation on the normalised front: with ``Ĵ_i = (J_i − min J_i)
/ (max J_i − min J_i)`` over the front (ideal 0, nadir 1), B minimises ``max(Ĵ1, Ĵ2)`` (ties: the
smaller ``Ĵ1 + Ĵ2``), the point nearest the ideal in the Chebyshev sense. With ``polish`` (default),
B is refined by ``scipy.optimize.least_squares`` on both responses (minimising ``J1² + J2²``) and the
refined point is the identified model; otherwise B is.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pymoo.algorithms.moo.nsga2 import NSGA2

from ..actuators import NonlinearMotor, Servo
from ..actuators.model_file import servo_dict
from ..errors import IdentificationError
from .experiment import Experiment, as_experiments, common_actuators, pick
from .objective import PENALTY, BatchProblem, fit_data, objective_norms, polish
from .results import IdentificationResult
from .runner import SearchSettings, fitted_actuator, identify_by_ga
from .space import DEFAULT_BOUNDS_FACTOR, nonlinear_space

__all__ = ["identify_nonlinear", "trade_off_index"]

TRADE_OFF_RULE = (
    "B minimises max(J1n, J2n) on the Pareto front normalised to its ideal (0) and nadir (1) points "
    "(achievement scalarisation, equal weights; ties by J1n + J2n)"
)


def trade_off_index(front: NDArray[np.float64]) -> int:
    """The row of the trade-off point B of a front ``(M, 2)`` (see the module documentation)."""
    front = np.atleast_2d(np.asarray(front, dtype=np.float64))
    ideal, nadir = front.min(axis=0), front.max(axis=0)
    span = np.where(nadir > ideal, nadir - ideal, 1.0)
    normalised = (front - ideal) / span
    worst = normalised.max(axis=1)
    candidates = np.flatnonzero(worst <= worst.min() + 1e-12)
    return int(candidates[np.argmin(normalised[candidates].sum(axis=1))])


def _point(space: Any, x: NDArray[np.float64], objectives: NDArray[np.float64]) -> dict[str, Any]:
    return {
        "parameters": space.as_dict(space.full(x[None, :])[0]),
        "objectives_rad": [float(v) for v in objectives],
    }


def identify_nonlinear(
    experiments: Mapping[str, Experiment] | str | os.PathLike[str],
    *,
    pulse: str = "pulse",
    sine: str = "sine",
    validate: str | None = "validation",
    actuators: list[str] | None = None,
    population: int = 250,
    generations: int = 100,
    crossover: float = 0.8,
    mutation: float = 0.1,
    seed: int = 0,
    fixed: Mapping[str, float | None] | None = None,
    bounds_factor: float = DEFAULT_BOUNDS_FACTOR,
    polish_b: bool = True,
    nominal: NonlinearMotor | None = None,
    servo: Servo | Mapping[str, Servo] | None = None,
    client: Any = None,
    progress: Any = None,
    data_name: str = "",
) -> IdentificationResult:
    """Identify the nonlinear model of each actuator by NSGA-II on J1 (``pulse``) and J2 (``sine``).

    ``validate`` names the held-out experiment (required unless None: the point of the check is that
    it was not fitted); ``servo`` is one servo for all or one per actuator label (e.g. the linear
    identification's, as the thesis did; default table 3.1); the other arguments as
    :func:`~.linear.identify_linear`. Actuator ``i``
    (0-based, in order) runs with seed ``seed + i``. ``population`` (2 to 10 000) and
    ``generations`` (1 to 100 000) out of range raise :class:`~.errors.IdentificationError` with
    ``code == "out_of_range"`` before any data is read.
    """
    search = SearchSettings(population, generations, crossover, mutation, seed)
    search.check()
    servos = dict(servo) if isinstance(servo, Mapping) else {}
    default_servo = servo if isinstance(servo, Servo) else Servo()
    nominal = nominal or NonlinearMotor()
    space = nonlinear_space(nominal, fixed, bounds_factor)
    if not data_name and isinstance(experiments, (str, os.PathLike)):
        data_name = os.fspath(experiments)
    named = as_experiments(experiments)
    chosen = [pick(named, pulse, "the pulse response (J1)"), pick(named, sine, "the sine response (J2)")]
    held_out = pick(named, validate, "the held-out validation") if validate else None
    if pulse == sine:
        raise IdentificationError(
            f"J1 (pulse) and J2 (sine) are the same experiment {pulse!r}; the two objectives need two "
            "different responses",
            code="same_experiment",
        )
    if held_out is not None and held_out.name in (pulse, sine):
        raise IdentificationError(
            f"the validation experiment {held_out.name!r} is also fitted; hold out another one",
            code="validation_fitted",
        )
    labels = common_actuators(chosen + ([held_out] if held_out else []), actuators)
    missing_servos = [label for label in labels if servos and label not in servos]
    if missing_servos:
        raise IdentificationError(
            f"no servo given for actuator(s) {', '.join(missing_servos)} (the servo mapping has "
            f"{', '.join(servos)}); give one for each actuator identified, or one servo for all",
            code="missing_servo",
        )
    fits = []
    for index, label in enumerate(labels):
        started = time.perf_counter()
        actuator_servo = servos.get(label, default_servo)
        data = fit_data(space, chosen, label, actuator_servo, sign_epsilon=nominal.sign_epsilon)
        problem = BatchProblem(data, client)
        result = identify_by_ga(
            problem, NSGA2, search, index=index, progress=progress, description=f"NSGA-II, actuator {label}"
        )
        X = np.atleast_2d(result.X)
        F = np.atleast_2d(result.F)
        stable = np.all(F < PENALTY, axis=1)  # a penalised row can be non-dominated in the other objective
        X, F = X[stable], F[stable]
        order = np.argsort(F[:, 0])
        X, F = X[order], F[order]
        points = {
            "A": _point(space, X[int(np.argmin(F[:, 1]))], F[int(np.argmin(F[:, 1]))]),
            "B": _point(space, X[trade_off_index(F)], F[trade_off_index(F)]),
            "C": _point(space, X[int(np.argmin(F[:, 0]))], F[int(np.argmin(F[:, 0]))]),
        }
        chosen_x = X[trade_off_index(F)]
        evaluations = problem.evaluations
        if polish_b:
            refined, info = polish(data, chosen_x)
            evaluations += int(info.nfev) + int(info.njev) * (1 + space.n_var)
            refined_objectives = objective_norms(data, refined[None, :])[0]
            points["B_polished"] = _point(space, refined, refined_objectives)
            chosen_x = refined
        values = space.full(chosen_x[None, :])[0]
        tracks = data.tracks
        if held_out is not None:
            tracks = (
                tracks
                + fit_data(space, [held_out], label, actuator_servo, sign_epsilon=nominal.sign_epsilon).tracks
            )
        fits.append(
            fitted_actuator(
                "nonlinear",
                label,
                data,
                values,
                tracks,
                [*chosen, *([held_out] if held_out else [])],
                evaluations=evaluations,
                started=started,
                points=points,
                front_rad=[[float(a), float(b)] for a, b in F],
            )
        )
    notes = [
        f"Fixed: {space.fixed_text()}; the angle determines K5 K6 and "
        "K5 K7, not K5, K6, K7 apart (the current is not measured).",
        f"Trade-off point: {TRADE_OFF_RULE}"
        + ("; refined by least squares on both responses (B_polished)." if polish_b else "."),
    ]
    return IdentificationResult(
        kind="nonlinear",
        data=data_name,
        fitted=[pulse, sine],
        validation=held_out.name if held_out else None,
        fixed=space.fixed_values,
        settings={
            **search.as_dict("NSGA-II (pymoo)"),
            "bounds_factor": bounds_factor,
            "polish": polish_b,
            "servo": servo_dict(default_servo),
            "servos": {label: servo_dict(servos[label]) for label in labels if label in servos},
            "sign_epsilon_rad_s": nominal.sign_epsilon,
            "free": list(space.free_names),
        },
        notes=notes,
        actuators=fits,
    )
