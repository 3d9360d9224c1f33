"""The objectives of an identification, evaluated for a whole population in one call into Rust.

:class:`FitData` holds one actuator's experiments and the :class:`~.space.ParameterSpace`;
:func:`objective_norms` maps a population of decision variables ``X`` ``(K, n_var)`` to the error
norms ``‖θ_sim − θ_measured‖₂`` (rad) ``(K, E)``, one column per experiment, through
``_core.motor_error_norms`` (rayon over the candidates, GIL released). A refused or diverging
candidate gets :data:`PENALTY` (finite), never NaN. :class:`BatchProblem` is the pymoo problem whose
``_evaluate(X, out)`` does that through :func:`parapose.optimize.parallel.evaluate_population` (in process or
on a Dask cluster; a row's result depends only on that row). :func:`polish` refines a point with
SciPy's ``least_squares`` on the stacked residuals, its Jacobian from one batched call of
forward-difference neighbours.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pymoo.core.problem import Problem
from scipy.optimize import least_squares

from .. import _core
from ..actuators import NonlinearMotor, Servo
from ..optimize.parallel import evaluate_population
from .experiment import Experiment
from .space import ParameterSpace

__all__ = ["PENALTY", "BatchProblem", "FitData", "fit_data", "objective_norms", "polish", "responses"]

#: Error norm (rad) given to a candidate that the model refuses or whose simulation diverges: far above
#: any real fit (an error of 1000 rad), finite so that pymoo ranks it last without NaN.
PENALTY = 1.0e3

#: Residual (rad per sample) that stands in for a refused candidate in the least-squares polish.
_POLISH_PENALTY_RAD = 10.0


@dataclass(frozen=True)
class Track:
    """One experiment of one actuator, ready for the core: input, measurement, sampling."""

    name: str
    input_kind: str
    input: NDArray[np.float64]
    measured_rad: NDArray[np.float64]
    initial_angle_rad: float
    dt_s: float
    substeps: int


@dataclass(frozen=True)
class FitData:
    """Everything an objective needs for one actuator (picklable, for Dask workers).

    Attributes
    ----------
    space : ParameterSpace
        The parameters searched.
    tracks : tuple of Track
        The experiments fitted, in objective order.
    servo : Servo
        The servo for setpoint inputs; for the linear identification its ``kp, kd`` are replaced
        by each candidate's.
    sign_epsilon : float
        The nonlinear model's smoothing of ``sgn``, rad/s.
    """

    space: ParameterSpace
    tracks: tuple[Track, ...]
    servo: Servo
    sign_epsilon: float


def fit_data(
    space: ParameterSpace,
    experiments: list[Experiment],
    actuator: str,
    servo: Servo | None = None,
    substeps: int = 1,
    sign_epsilon: float | None = None,
) -> FitData:
    """The :class:`FitData` of ``actuator`` over ``experiments`` (each checked for excitation)."""
    tracks = []
    for experiment in experiments:
        experiment.check_excitation(actuator)
        tracks.append(
            Track(
                experiment.name,
                experiment.input_kind,
                np.ascontiguousarray(experiment.input),
                experiment.measured(actuator),
                experiment.initial_angle(actuator),
                experiment.dt_s,
                substeps,
            )
        )
    epsilon = NonlinearMotor().sign_epsilon if sign_epsilon is None else float(sign_epsilon)
    return FitData(space, tuple(tracks), servo or Servo(), epsilon)


def _core_arguments(
    data: FitData, values: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Motor parameter rows ``(K, 5|8)`` and servo rows ``(K|1, 4)`` of full parameter rows."""
    motor = np.ascontiguousarray(values[:, : data.space.motor_count])
    servo = data.servo
    if data.space.kind == "linear":
        servos = np.empty((values.shape[0], 4))
        servos[:, 0] = values[:, data.space.names.index("kp")]
        servos[:, 1] = values[:, data.space.names.index("kd")]
        servos[:, 2] = servo.voltage_limit
        servos[:, 3] = servo.derivative_filter_tau
    else:
        servos = np.array([[servo.kp, servo.kd, servo.voltage_limit, servo.derivative_filter_tau]])
    return motor, servos


def _over_track(
    data: FitData, motor: NDArray[np.float64], servos: NDArray[np.float64], track: Track
) -> tuple[
    str, NDArray[np.float64], float, NDArray[np.float64] | None, str, float, float, int, NDArray[np.float64]
]:
    """The core's arguments for the models ``motor`` (with ``servos``) over ``track``: kind, motor
    rows, the sign's ε, the servo rows (None for a voltage input), the input's kind, the initial
    angle (rad), the sample period (s), the RK4 substeps and the input."""
    return (
        data.space.kind,
        motor,
        data.sign_epsilon,
        servos if track.input_kind == "setpoint" else None,
        track.input_kind,
        track.initial_angle_rad,
        track.dt_s,
        track.substeps,
        track.input,
    )


def _norms_of_values(data: FitData, values: NDArray[np.float64]) -> NDArray[np.float64]:
    motor, servos = _core_arguments(data, values)
    columns = [
        _core.motor_error_norms(*_over_track(data, motor, servos, track), track.measured_rad, PENALTY)
        for track in data.tracks
    ]
    return np.column_stack(columns)


def objective_norms(data: FitData, X: NDArray[np.float64]) -> NDArray[np.float64]:
    """Error norms ``(K, E)`` rad of decision variables ``X`` ``(K, n_var)``: column ``e`` is
    ``‖θ_sim − θ_measured‖₂`` over experiment ``e``; :data:`PENALTY` for a refused candidate."""
    return _norms_of_values(data, data.space.full(X))


def responses(
    data: FitData, values: NDArray[np.float64], track: Track
) -> tuple[NDArray[np.float64], list[Any]]:
    """Simulated angles ``(K, N)`` rad of full parameter rows ``values`` over ``track``, and per row
    None or the core's code of why it has no response (its row is then NaN)."""
    motor, servos = _core_arguments(data, np.atleast_2d(values))
    return _core.motor_responses(*_over_track(data, motor, servos, track))


class BatchProblem(Problem):  # type: ignore[misc]
    """The pymoo problem: variables the log of the free parameters, objectives the error norms (rad)
    of the chosen experiments; a whole population per call (``client``: a Dask client or None)."""

    def __init__(self, data: FitData, client: Any = None) -> None:
        self.fit_data = data
        self.client = client
        self.evaluations = 0
        super().__init__(
            n_var=data.space.n_var, n_obj=len(data.tracks), xl=data.space.lower, xu=data.space.upper
        )

    def _evaluate(self, X: NDArray[np.float64], out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        self.evaluations += X.shape[0]
        out["F"] = evaluate_population(functools.partial(objective_norms, self.fit_data), X, self.client)

    def __getstate__(self) -> dict[str, Any]:  # a Dask client does not pickle or deep-copy
        state = self.__dict__.copy()
        state["client"] = None
        return state


def _residuals(data: FitData, values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Stacked residuals ``(K, ΣN)`` rad of full parameter rows; refused rows get a constant."""
    parts = []
    for track in data.tracks:
        angles, _ = responses(data, values, track)
        residual = angles - track.measured_rad
        residual[~np.isfinite(residual).all(axis=1)] = _POLISH_PENALTY_RAD
        parts.append(residual)
    return np.hstack(parts)


def polish(
    data: FitData, x0: NDArray[np.float64], max_evaluations: int = 60
) -> tuple[NDArray[np.float64], Any]:
    """Refine decision variables ``x0`` by ``scipy.optimize.least_squares`` (trust-region reflective
    within the search bounds) on the stacked residuals of every experiment, i.e. minimising
    ``Σ_e J_e²``; the Jacobian comes from one batched call of ``x0`` and its forward-difference
    neighbours. Returns the refined variables and SciPy's result."""
    lower, upper = data.space.lower, data.space.upper
    start = np.clip(np.asarray(x0, dtype=np.float64), lower, upper)
    step = 1e-6

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return _residuals(data, data.space.full(x[None, :]))[0]

    def jacobian(x: NDArray[np.float64]) -> NDArray[np.float64]:
        # Step inward at the upper bound, so that every neighbour is inside the box.
        steps = np.where(x + step > upper, -step, step)
        X = np.vstack([x, x + np.diag(steps)])
        rows = _residuals(data, data.space.full(X))
        return ((rows[1:] - rows[0]) / steps[:, None]).T

    result = least_squares(
        residual,
        start,
        jac=jacobian,
        bounds=(lower, upper),
        method="trf",
        x_scale="jac",
        tr_solver="lsmr",
        max_nfev=max_evaluations,
    )
    return result.x, result
