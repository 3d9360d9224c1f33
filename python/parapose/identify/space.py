"""What an identification searches: the parameters, their bounds, the ones held fixed, and why.

The optimisers search the logarithm of each free parameter between ``nominal / bounds_factor`` and
``nominal · bounds_factor`` (every parameter is positive and spans a ratio, not an offset; a log
search treats a factor of 2 up and down alike). Fixed parameters keep their given value.

Identifiability (what a measured angle can determine), and the defaults that follow from it:

- **Linear model** ``Θ/V = K / (J L s³ + (J R + b L) s² + (b R + K²) s)``: the angle response
  depends on the five physical parameters only through three transfer-function coefficients,
  ``b0 = K/(J L)``, ``a2 = R/L + b/J`` and ``a1 = (b R + K²)/(J L)``. Two of the five cannot be
  determined from any position record: by default the electrical ``L`` and ``R`` are fixed at
  table 3.1 (the values a multimeter or an LCR meter gives), and ``K, J, b`` are fitted (with
  ``L, R`` fixed they map one-to-one onto ``b0, a2, a1``). Through the servo, ``b0`` and the gains
  ``Kp, Kd`` enter the unsaturated loop only as ``b0·Kp`` and ``b0·Kd``; only the ±10 V saturation
  (the derivative kick at a pulse's edges) separates them, weakly. The report gives these
  combinations beside the parameters.
- **Nonlinear model** (eq. 3.21–3.22): scaling the unmeasured current by λ maps
  ``(K5, K6, K7) → (λ K5, K6/λ, K7/λ)`` and leaves the angle unchanged exactly, so only
  ``K5·K6`` and ``K5·K7`` are determined. By default ``K6`` is fixed at table 3.3 point B and the
  other seven are fitted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..actuators import LinearMotor, NonlinearMotor, Servo
from ..errors import IdentificationError

__all__ = [
    "DEFAULT_BOUNDS_FACTOR",
    "ParameterSpace",
    "identifiable_combinations",
    "linear_space",
    "nonlinear_space",
]

#: Default search range: each free parameter within [nominal / 3, 3 · nominal].
DEFAULT_BOUNDS_FACTOR = 3.0

_LINEAR_FIXED = ("L", "R")
_NONLINEAR_FIXED = ("K6",)


@dataclass(frozen=True)
class ParameterSpace:
    """The parameters of one identification.

    Attributes
    ----------
    kind : {"linear", "nonlinear"}
        The motor model.
    names : tuple of str
        Every parameter, motor first (``K, J, b, L, R`` or ``K1 … K8``), then for the linear model
        the servo gains ``kp`` (V/rad) and ``kd`` (V·s/rad).
    values : ndarray, shape (P,)
        The nominal values (free parameters) or the fixed values (fixed ones), SI.
    free : ndarray of bool, shape (P,)
        Which parameters are searched.
    bounds_factor : float
        Free parameter ``p`` searched within ``[value / factor, value · factor]``.
    """

    kind: str
    names: tuple[str, ...]
    values: NDArray[np.float64]
    free: NDArray[np.bool_]
    bounds_factor: float

    @property
    def motor_count(self) -> int:
        """Number of motor parameters (5 or 8)."""
        return 5 if self.kind == "linear" else 8

    @property
    def free_names(self) -> tuple[str, ...]:
        return tuple(name for name, free in zip(self.names, self.free, strict=True) if free)

    @property
    def fixed_names(self) -> tuple[str, ...]:
        return tuple(name for name, free in zip(self.names, self.free, strict=True) if not free)

    @property
    def fixed_values(self) -> dict[str, float]:
        """The fixed parameters' values by name, SI."""
        return {name: float(self.values[self.names.index(name)]) for name in self.fixed_names}

    def fixed_text(self) -> str:
        """The fixed parameters as ``name = value, …`` (``nothing`` when none is fixed)."""
        return ", ".join(f"{name} = {value:g}" for name, value in self.fixed_values.items()) or "nothing"

    @property
    def n_var(self) -> int:
        return int(self.free.sum())

    @property
    def lower(self) -> NDArray[np.float64]:
        """Lower bounds of the decision variables (log of the parameters)."""
        return np.log(self.values[self.free] / self.bounds_factor)

    @property
    def upper(self) -> NDArray[np.float64]:
        """Upper bounds of the decision variables (log of the parameters)."""
        return np.log(self.values[self.free] * self.bounds_factor)

    def full(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """Every parameter ``(K, P)`` (SI) of decision variables ``X`` ``(K, n_var)`` (log)."""
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        out = np.tile(self.values, (X.shape[0], 1))
        out[:, self.free] = np.exp(X)
        return out

    def decision(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """Decision variables (log of the free parameters) of full parameter rows (or one row)."""
        values = np.asarray(values, dtype=np.float64)
        return np.log(values[..., self.free])

    def as_dict(self, row: NDArray[np.float64]) -> dict[str, float]:
        return {name: float(value) for name, value in zip(self.names, row, strict=True)}


def _space(
    kind: str,
    names: tuple[str, ...],
    nominal: NDArray[np.float64],
    default_fixed: tuple[str, ...],
    fixed: Mapping[str, float | None] | None,
    bounds_factor: float,
) -> ParameterSpace:
    if not (math.isfinite(bounds_factor) and bounds_factor > 1.0):
        raise IdentificationError(
            f"bounds factor {bounds_factor:g}: must be > 1 (each parameter is searched within "
            "[nominal / factor, nominal · factor]); e.g. 3",
            code="invalid_bounds",
        )
    values = nominal.astype(np.float64).copy()
    free = np.ones(len(names), dtype=bool)
    chosen = dict.fromkeys(default_fixed) if fixed is None else dict(fixed)
    for name, value in chosen.items():
        if name not in names:
            raise IdentificationError(
                f"cannot fix {name!r}: the {kind} identification has parameters {', '.join(names)}",
                code="unknown_parameter",
            )
        index = names.index(name)
        free[index] = False
        if value is not None:
            if not (math.isfinite(value) and value > 0):
                raise IdentificationError(
                    f"fixed {name} = {value}: must be finite and > 0", code="invalid_fixed"
                )
            values[index] = value
    if not free.any():
        raise IdentificationError("every parameter is fixed: leave at least one free", code="nothing_free")
    return ParameterSpace(kind, names, values, free, float(bounds_factor))


def linear_space(
    motor: LinearMotor | None = None,
    servo: Servo | None = None,
    fixed: Mapping[str, float | None] | None = None,
    bounds_factor: float = DEFAULT_BOUNDS_FACTOR,
) -> ParameterSpace:
    """The linear identification: ``K, J, b, L, R`` and the servo's ``kp, kd`` around ``motor`` and
    ``servo`` (default table 3.1); ``fixed`` maps names to held values (None: the nominal), default
    ``L`` and ``R`` (see the module documentation)."""
    motor = motor or LinearMotor()
    servo = servo or Servo()
    names = (*LinearMotor.names, "kp", "kd")
    nominal = np.array([*motor.to_array(), servo.kp, servo.kd])
    return _space("linear", names, nominal, _LINEAR_FIXED, fixed, bounds_factor)


def nonlinear_space(
    motor: NonlinearMotor | None = None,
    fixed: Mapping[str, float | None] | None = None,
    bounds_factor: float = DEFAULT_BOUNDS_FACTOR,
) -> ParameterSpace:
    """The nonlinear identification: ``K1 … K8`` around ``motor`` (default table 3.3 point B);
    ``fixed`` as :func:`linear_space`, default ``K6`` (the current scale, see the module
    documentation)."""
    motor = motor or NonlinearMotor()
    return _space("nonlinear", NonlinearMotor.names, motor.to_array(), _NONLINEAR_FIXED, fixed, bounds_factor)


def identifiable_combinations(kind: str, parameters: Mapping[str, float]) -> dict[str, float]:
    """The combinations an angle record determines (see the module documentation), SI."""
    p = parameters
    if kind == "linear":
        b0 = p["K"] / (p["J"] * p["L"])
        out = {
            "b0 = K/(J L)": b0,
            "a2 = R/L + b/J": p["R"] / p["L"] + p["b"] / p["J"],
            "a1 = (b R + K^2)/(J L)": (p["b"] * p["R"] + p["K"] ** 2) / (p["J"] * p["L"]),
        }
        if "kp" in p:
            out["b0 kp"] = b0 * p["kp"]
            out["b0 kd"] = b0 * p["kd"]
        return out
    return {
        **{name: p[name] for name in ("K1", "K2", "K3", "K4", "K8")},
        "K5 K6": p["K5"] * p["K6"],
        "K5 K7": p["K5"] * p["K7"],
    }
