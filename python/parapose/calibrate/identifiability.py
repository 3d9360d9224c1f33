"""Which parameters the data determine: singular values, unobservable combinations, what is fixed.

The identification Jacobian ``J`` (d residuals / d scaled parameters, dimensionless, see
:mod:`parapose.calibrate.parameters`) of a 6-RSS robot with two unknown frames always has a null
space: moving a parameter group together with a frame leaves every measurement unchanged. With
vertical crank axes these are

- ``b[i].z`` ≡ ``l_z[i]`` (both move the crank plane along the axis), for every leg;
- a common ``l_z`` change ≡ ``tracker.z`` (the base frame's height is not seen);
- a common ``b[i].x|y`` shift ≡ ``tracker.x|y``, and a rotation of all base joints about z
  ≡ a common ``theta0`` change plus ``tracker.gamma`` (the base frame's origin and heading);
- a rigid motion of all platform joints ``a[i]`` ≡ the ``target`` frame (6 combinations).

They are removed by fixing parameters at their nominal values, chosen by a rank-revealing greedy
pass in the parameter order (later parameters are fixed first): a parameter is fixed when its
column of ``J`` lies in the span of the columns already kept (relative residual below
``rank_tolerance``). For each fixed parameter the analysis also says which combination of kept
parameters produces the same effect. The kept parameters' singular values (largest to smallest)
and condition number say how well they are determined; a plan or data set whose kept parameters
are still rank-deficient is refused (:func:`require_full_rank`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import CalibrationError

__all__ = ["Identifiability", "analyse", "describe_direction", "require_full_rank", "select_free"]

RANK_TOLERANCE = 1e-6
"""Relative residual of a column below which it counts as dependent on the columns kept before it."""
DEGENERATE_RCOND = 1e-7
"""Smallest singular value / largest below which the kept parameters count as unobservable."""
_TERMS = 4
_EQUIVALENT_TERMS = 6


@dataclass(frozen=True)
class Identifiability:
    """The identifiability analysis of one identification Jacobian.

    Attributes
    ----------
    names : tuple of str
        Every parameter, in vector order.
    free : tuple of str
        The parameters estimated.
    fixed : tuple of str
        The parameters held at their nominal values (unobservable, or asked for).
    equivalents : dict of str to list of (str, float)
        For each fixed parameter found unobservable: the kept parameters (and coefficients, in scaled
        units) whose combination has the same effect on every measurement, largest first.
    singular_values : ndarray, shape (len(free),)
        Singular values of the scaled Jacobian over the kept parameters, descending.
    all_singular_values : ndarray
        Singular values over all parameters (the null space shows as ~0 values).
    condition : float
        ``singular_values[0] / singular_values[-1]``.
    weakest : list of (str, float)
        The right singular vector of the smallest kept singular value: the least well determined
        combination of parameters (largest components first).
    """

    names: tuple[str, ...]
    free: tuple[str, ...]
    fixed: tuple[str, ...]
    equivalents: dict[str, list[tuple[str, float]]]
    singular_values: NDArray[np.float64]
    all_singular_values: NDArray[np.float64]
    condition: float
    weakest: list[tuple[str, float]]

    def summary(self) -> dict[str, object]:
        """A JSON-ready summary (numbers as floats)."""
        return {
            "free": list(self.free),
            "fixed": list(self.fixed),
            "equivalents": {
                name: [{"parameter": p, "coefficient": c} for p, c in terms]
                for name, terms in self.equivalents.items()
            },
            "singular_values": self.singular_values.tolist(),
            "all_singular_values": self.all_singular_values.tolist(),
            "condition": self.condition,
            "weakest_direction": [{"parameter": p, "component": c} for p, c in self.weakest],
        }


def describe_direction(
    vector: NDArray[np.float64], names: Sequence[str], terms: int = _TERMS
) -> list[tuple[str, float]]:
    """The largest components of a parameter-space direction as (name, coefficient), largest first."""
    order = np.argsort(-np.abs(vector))[:terms]
    return [(names[i], round(float(vector[i]), 4)) for i in order if abs(vector[i]) > 1e-3]


def select_free(
    jacobian: NDArray[np.float64],
    forced_fixed: Sequence[int] | NDArray[np.intp] = (),
    tolerance: float = RANK_TOLERANCE,
) -> NDArray[np.bool_]:
    """Greedy rank-revealing selection: True for the columns kept, in column order (Gram–Schmidt).

    A column is kept when, after removing its projection on the columns already kept, at least
    ``tolerance`` of its norm remains; columns in ``forced_fixed`` are never kept.
    """
    basis: list[NDArray[np.float64]] = []
    keep = np.zeros(jacobian.shape[1], dtype=bool)
    forced = set(int(i) for i in forced_fixed)
    for column in range(jacobian.shape[1]):
        vector = jacobian[:, column].copy()
        norm = np.linalg.norm(vector)
        if column in forced or norm == 0.0:
            continue
        for _ in range(2):  # twice is enough (Gram–Schmidt with re-orthogonalisation)
            for q in basis:
                vector -= (q @ vector) * q
        remaining = np.linalg.norm(vector)
        if remaining > tolerance * norm:
            basis.append(vector / remaining)
            keep[column] = True
    return keep


def analyse(
    jacobian: NDArray[np.float64],
    names: Sequence[str],
    forced_fixed: Sequence[int] | NDArray[np.intp] = (),
    free: NDArray[np.bool_] | None = None,
) -> Identifiability:
    """Singular values, the kept/fixed split and the equivalent combinations of a Jacobian (M, P).

    ``free`` imposes the split (e.g. the structural one of the nominal robot); by default it is
    :func:`select_free` of this Jacobian.
    """
    keep = select_free(jacobian, forced_fixed) if free is None else np.asarray(free, dtype=bool)
    kept = np.flatnonzero(keep)
    forced = set(int(i) for i in forced_fixed)
    kept_names = [names[int(i)] for i in kept]
    equivalents: dict[str, list[tuple[str, float]]] = {}
    dependent = [int(c) for c in np.flatnonzero(~keep) if int(c) not in forced]
    if dependent and kept.size:
        coefficients, *_ = np.linalg.lstsq(jacobian[:, kept], jacobian[:, dependent], rcond=None)
        for k, column in enumerate(dependent):
            equivalents[names[column]] = describe_direction(
                np.asarray(coefficients[:, k], dtype=np.float64), kept_names, _EQUIVALENT_TERMS
            )
    if kept.size:
        _, values, vt = np.linalg.svd(jacobian[:, kept], full_matrices=False)
        weakest = describe_direction(np.asarray(vt[-1], dtype=np.float64), kept_names)
    else:
        values, weakest = np.zeros(0), []
    values = np.asarray(values, dtype=np.float64)
    condition = float(values[0] / values[-1]) if values.size and values[-1] > 0 else float("inf")
    return Identifiability(
        names=tuple(names),
        free=tuple(kept_names),
        fixed=tuple(names[int(i)] for i in np.flatnonzero(~keep)),
        equivalents=equivalents,
        singular_values=values,
        all_singular_values=np.asarray(np.linalg.svd(jacobian, compute_uv=False), dtype=np.float64),
        condition=condition,
        weakest=weakest,
    )


def require_full_rank(analysis: Identifiability, what: str, rcond: float = DEGENERATE_RCOND) -> None:
    """Refuse a plan or data set whose kept parameters are not all determined.

    Raises
    ------
    CalibrationError
        ``degenerate_plan``, naming the least determined combination of parameters.
    """
    values = analysis.singular_values
    if values.size and values[-1] > rcond * values[0]:
        return
    direction = " ".join(f"{c:+.3f}·{name}" for name, c in analysis.weakest) or "(none)"
    ratio = values[-1] / values[0] if values.size and values[0] > 0 else 0.0
    raise CalibrationError(
        f"{what} cannot determine the geometry: the identification Jacobian is rank-deficient "
        f"(smallest/largest singular value {ratio:.1e} < {rcond:.0e}); the combination {direction} is "
        "unobservable from these poses. Use more varied poses (all six axes: x, y, z and the three "
        "angles), e.g. from 'parapose calibrate plan', or fix those parameters",
        code="degenerate_plan",
    )
