"""What tuning searches and scores: the tunable controller kinds, their gains and units, the search
bounds (:class:`GainSpace`), the objectives, the baseline and the penalty."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ParaposeError
from ..sim.metrics import AXES

if TYPE_CHECKING:
    pass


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
    "gain_space",
    "metric_total",
]

OBJECTIVES: dict[str, str] = {
    "l2": "sqrt((1/T) ∫ |e|² dt) of the pose error (thesis eq. 4.16, normalised by √T), mm (angles in deg)",
    "itae": "Σ over the six axes of ∫ t|e| dt, mm s² (angles in deg s²)",
}
"""The objectives :func:`tune` minimises, with their definitions."""

KINDS: dict[str, tuple[str, ...]] = {"pid": ("kp", "ki", "kd"), "filtered-pi": ("kp", "ki")}
"""The controller kinds that can be tuned and their gains (the core's keys: ``kp`` rad/rad,
``ki`` 1/s, ``kd`` s)."""

GAIN_UNITS: dict[str, str] = {"kp": "rad/rad", "ki": "1/s", "kd": "s"}
"""Units of the gains."""

DEFAULT_BOUNDS: dict[str, dict[str, tuple[float, float]]] = {
    "pid": {"kp": (0.0, 50.0), "ki": (0.0, 600.0), "kd": (0.0, 5.0)},
    "filtered-pi": {"kp": (0.0, 10.0), "ki": (0.0, 50.0)},
}
"""Default search bounds ``(lower, upper)`` per kind and gain (``kp`` rad/rad, ``ki`` 1/s, ``kd`` s).
The thesis's controllers lie inside: PID table 4.1 (Kp 12, Ki 100, Kd 0.2) and table 4.4 (Kp 7.627,
Ki 7.692, Kd 2.561); PI table 5.6 (Kp 0.8-1.1, Ki 3.75-3.9). The upper bounds reach into the unstable
region (the penalty handles it), so the search is limited by stability rather than by the box. The
core needs gains ``>= 0``."""

BASELINE = "thesis-ga-pid"
"""The controller a tuned one is compared with by default (thesis table 4.4)."""

PENALTY = 1.0e6
"""Scale of the penalty of a candidate whose run does not complete (see the module docstring)."""


class TuningError(ParaposeError, ValueError):
    """A tuning setting is wrong (objective, kind, bounds, population, ...) or a run cannot be done.

    Codes: ``unknown_objective``, ``unknown_kind``, ``invalid_bounds``, ``invalid_setting``,
    ``not_distributable``, ``bad_result_file``.
    """

    code = "tuning"


# --- the search space ------------------------------------------------------------------------------


@dataclass(frozen=True)
class GainSpace:
    """The decision variables: which controller, which gains, their bounds.

    Attributes
    ----------
    kind : str
        ``"pid"`` or ``"filtered-pi"`` (:data:`KINDS`).
    gains : tuple of str
        The gain names of the controller, e.g. ``("kp", "ki", "kd")``.
    per_joint : bool
        One value of every gain per joint (6 × gains variables) instead of one for all six joints.
    lower, upper : tuple of float
        Bounds of each variable, in the order of :attr:`names`.
    fixed : dict
        Further keys of the core's controller configuration, the same for every candidate
        (e.g. ``{"derivative_filter_s": 0.01}``); empty for the core's defaults (those of the presets).
    """

    kind: str
    gains: tuple[str, ...]
    per_joint: bool
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    fixed: Mapping[str, Any] = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        """The variable names: ``kp, ki, kd`` or ``kp1 … kp6, ki1 … ki6``."""
        if not self.per_joint:
            return self.gains
        return tuple(f"{gain}{joint}" for gain in self.gains for joint in range(1, 7))

    def controller(self, x: Sequence[float] | NDArray[np.float64]) -> dict[str, Any]:
        """The core's controller configuration of one candidate ``x`` (shape ``(len(names),)``)."""
        values = [float(value) for value in x]
        spec: dict[str, Any] = {"kind": self.kind, **self.fixed}
        for index, gain in enumerate(self.gains):
            spec[gain] = values[index * 6 : index * 6 + 6] if self.per_joint else values[index]
        return spec

    def gains_of(self, x: Sequence[float] | NDArray[np.float64]) -> dict[str, Any]:
        """``{gain: value}`` (or ``{gain: [six values]}`` per joint) of one candidate."""
        spec = self.controller(x)
        return {gain: spec[gain] for gain in self.gains}


def _bound_pair(name: str, value: Any) -> tuple[float, float]:
    try:
        lower, upper = (float(item) for item in value)
    except (TypeError, ValueError):
        raise TuningError(
            f"bounds[{name!r}]: expected (lower, upper), got {value!r}", code="invalid_bounds"
        ) from None
    if not (math.isfinite(lower) and math.isfinite(upper)):
        raise TuningError(
            f"bounds[{name!r}]: {value!r} is not finite; give finite numbers", code="invalid_bounds"
        )
    if lower < 0:
        raise TuningError(
            f"bounds[{name!r}]: lower bound {lower:g} < 0; the core's gains must be >= 0",
            code="invalid_bounds",
        )
    if upper <= lower:
        raise TuningError(
            f"bounds[{name!r}]: upper {upper:g} must be greater than lower {lower:g}", code="invalid_bounds"
        )
    return lower, upper


def gain_space(
    kind: str = "pid",
    bounds: Mapping[str, Sequence[float]] | None = None,
    *,
    per_joint: bool = False,
    fixed: Mapping[str, Any] | None = None,
) -> GainSpace:
    """A validated :class:`GainSpace`.

    Parameters
    ----------
    kind : {"pid", "filtered-pi"}
        The controller to tune (``"pi"`` is accepted for ``"filtered-pi"``).
    bounds : mapping, optional
        ``{gain: (lower, upper)}`` for some of the kind's gains (``kp`` rad/rad, ``ki`` 1/s, ``kd`` s);
        the others keep the kind's :data:`DEFAULT_BOUNDS`. Per joint, the same bounds apply to every joint.
    per_joint : bool
        Six values of every gain. The core's PID has one gain set for the six joints, so this needs
        ``kind = "filtered-pi"``.
    fixed : mapping, optional
        Further controller keys (e.g. ``derivative_filter_s``), validated by the core with the run.

    Raises
    ------
    TuningError
        ``unknown_kind``, ``invalid_bounds`` (unknown gain, not a pair, not finite, negative, empty).
    """
    kind = "filtered-pi" if kind == "pi" else kind
    if kind not in KINDS:
        raise TuningError(
            f"controller kind {kind!r} cannot be tuned; use one of {', '.join(KINDS)}", code="unknown_kind"
        )
    if per_joint and kind == "pid":
        raise TuningError(
            "per-joint gains: the core's PID has one gain set for the six joints; tune per joint with "
            "kind 'filtered-pi' (Kp, Ki per joint), or tune the PID's shared gains",
            code="invalid_setting",
        )
    gains = KINDS[kind]
    given = dict(bounds or {})
    unknown = [name for name in given if name not in gains]
    if unknown:
        raise TuningError(
            f"bounds: unknown gain {unknown[0]!r} for {kind}; its gains are {', '.join(gains)}",
            code="invalid_bounds",
        )
    pairs = [_bound_pair(gain, given.get(gain, DEFAULT_BOUNDS[kind][gain])) for gain in gains]
    repeat = 6 if per_joint else 1
    lower = tuple(pair[0] for pair in pairs for _ in range(repeat))
    upper = tuple(pair[1] for pair in pairs for _ in range(repeat))
    extra = dict(fixed or {})
    clash = [key for key in extra if key in gains or key == "kind"]
    if clash:
        raise TuningError(
            f"fixed: {clash[0]!r} is a tuned variable, not a fixed setting", code="invalid_setting"
        )
    return GainSpace(kind, gains, per_joint, lower, upper, extra)


POSITION_AXES = np.array([True, True, True, False, False, False])
"""Axes whose metrics are in mm (the others are rad, weighed in degrees)."""
TO_OBJECTIVE_UNITS = np.where(POSITION_AXES, 1.0, 180.0 / math.pi)
"""Per axis, the metrics' units (mm, rad) to the objectives' (mm, deg)."""


def metric_total(metrics: Mapping[str, Mapping[str, float]], metric: str) -> float:
    """``Σ_axes metric`` with the angles in degrees (mm and deg units)."""
    return float(np.sum(np.array([metrics[axis][metric] for axis in AXES]) * TO_OBJECTIVE_UNITS))
