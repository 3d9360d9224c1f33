"""What the robot's kinematics return: the result objects of IK, assessment, FK and singularity
checks (arrays with the leading shape of the poses, SI units) and the core's status names."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core

__all__ = [
    "FK_STATUS_NAMES",
    "LEG_STATUS_NAMES",
    "SINGULARITY_NAMES",
    "UPS_LEG_STATUS_NAMES",
    "Assessment",
    "FkResult",
    "IkResult",
    "SingularityReport",
    "UpsAssessment",
    "ups_assessment",
]

#: Per-leg IK status codes of the core (``LegStatus``).
LEG_STATUS_NAMES = tuple(_core.LEG_STATUS_NAMES)
#: FK status codes of the core (``FkStatus``).
FK_STATUS_NAMES = tuple(_core.FK_STATUS_NAMES)
#: Singularity kinds of the core (``SingularityKind``).
SINGULARITY_NAMES = tuple(_core.SINGULARITY_NAMES)
#: Per-strut IK status codes of the core's 6-UPS kinematics (``UpsLegStatus``).
UPS_LEG_STATUS_NAMES = tuple(_core.UPS_LEG_STATUS_NAMES)


@dataclass(frozen=True)
class IkResult:
    """Inverse kinematics of N poses with per-leg detail.

    Attributes
    ----------
    angles : ndarray, shape (N, 6)
        Actuator angles, rad; NaN for legs that cannot reach the pose.
    margins : ndarray, shape (N, 6)
        ``1 - |K|/rho`` per leg: 0 at the serial singularity, negative when unreachable.
    status : ndarray of uint8, shape (N, 6)
        Per-leg code, see :data:`LEG_STATUS_NAMES`.
    """

    angles: NDArray[np.float64]
    margins: NDArray[np.float64]
    status: NDArray[np.uint8]

    @property
    def ok(self) -> NDArray[np.bool_]:
        """Per sample: every leg reachable and within its limits, shape (N,)."""
        return np.asarray((self.status == 0).all(axis=1))


@dataclass(frozen=True)
class Assessment(IkResult):
    """IK of N poses plus their conditioning (see :meth:`Robot.assess`).

    Attributes
    ----------
    condition : ndarray, shape (N,)
        Condition number of ``dtheta/dpose``, rotations scaled by the platform radius; ``inf``
        where unreachable or at a serial singularity.
    parallel_condition : ndarray, shape (N,)
        Condition number of the normalised platform Jacobian (large near a parallel singularity).
    """

    condition: NDArray[np.float64]
    parallel_condition: NDArray[np.float64]


@dataclass(frozen=True)
class FkResult:
    """Forward kinematics of N angle sets.

    Attributes
    ----------
    poses : ndarray, shape (N, 6)
        Verified poses, m and rad; NaN rows where the solve failed.
    iterations : ndarray of uint32, shape (N,)
        Newton steps per solve.
    status : ndarray of uint8, shape (N,)
        Solver code per sample, see :data:`FK_STATUS_NAMES`.
    """

    poses: NDArray[np.float64]
    iterations: NDArray[np.uint32]
    status: NDArray[np.uint8]

    @property
    def ok(self) -> NDArray[np.bool_]:
        """Per sample: converged and verified, shape (N,)."""
        return np.asarray(self.status == 0)


@dataclass(frozen=True)
class SingularityReport:
    """Singularity classification of one pose.

    Attributes
    ----------
    kind : str
        ``"none"``, ``"serial"`` (a crank and its coupler aligned), ``"parallel"`` (the platform
        Jacobian singular) or ``"both"``.
    serial_legs : tuple of int
        1-based legs at a serial singularity.
    min_margin : float
        Smallest IK margin over the legs.
    parallel_condition : float
        Condition number of the normalised platform Jacobian (infinite at a parallel singularity).
    """

    kind: str
    serial_legs: tuple[int, ...]
    min_margin: float
    parallel_condition: float


@dataclass(frozen=True)
class UpsAssessment:
    """Strut IK of N poses on a 6-UPS robot with its limits and conditioning (see
    :meth:`StewartRobot.assess <parapose.robot.stewart.StewartRobot.assess>`, :func:`ups_assessment`).

    Attributes
    ----------
    joints : ndarray, shape (N, 6)
        Strut readings, m.
    base_cone, platform_cone : ndarray, shape (N, 6)
        Angles between each strut and its passive joints' neutral axes, rad.
    status : ndarray of uint8, shape (N, 6)
        Per-leg code, see :data:`UPS_LEG_STATUS_NAMES`.
    margins : ndarray, shape (N, 6)
        Per leg, the nearest limit as a fraction of its range, dimensionless: the smaller of the
        stroke margin ``min(q - q_min, q_max - q) / ((q_max - q_min) / 2)`` and each cone margin
        ``(limit - angle) / limit``: 1 at mid-stroke with both joints on their neutral axes, 0 at a
        limit, negative past it (``-inf`` for a non-finite pose).
    condition : ndarray, shape (N,)
        Condition number of ``dq/dpose``, rotations scaled by the platform radius.
    parallel_condition : ndarray, shape (N,)
        Condition number of the scaled line Jacobian (large near a parallel singularity).
    """

    joints: NDArray[np.float64]
    base_cone: NDArray[np.float64]
    platform_cone: NDArray[np.float64]
    status: NDArray[np.uint8]
    margins: NDArray[np.float64]
    condition: NDArray[np.float64]
    parallel_condition: NDArray[np.float64]

    @property
    def ok(self) -> NDArray[np.bool_]:
        """Per pose: every strut within its stroke and every passive joint within its cone, (N,)."""
        return np.asarray((self.status == 0).all(axis=1))


def ups_assessment(
    raw: tuple[NDArray[Any], ...], strokes: NDArray[np.float64], cone_limits: NDArray[np.float64]
) -> UpsAssessment:
    """Build an :class:`UpsAssessment` from ``_core.UpsModel.assess``'s tuple, the strokes (6, 2) m
    and the cone limits (6, 2) rad (base, platform)."""
    joints, base_cone, platform_cone, status, condition, parallel = raw
    half_stroke = (strokes[:, 1] - strokes[:, 0]) / 2.0
    stroke_margin = np.minimum(joints - strokes[:, 0], strokes[:, 1] - joints) / half_stroke
    base_margin = (cone_limits[:, 0] - base_cone) / cone_limits[:, 0]
    platform_margin = (cone_limits[:, 1] - platform_cone) / cone_limits[:, 1]
    margins = np.minimum(np.minimum(stroke_margin, base_margin), platform_margin)
    return UpsAssessment(
        joints=joints,
        base_cone=base_cone,
        platform_cone=platform_cone,
        status=np.asarray(status, dtype=np.uint8),
        margins=np.where(np.isfinite(margins), margins, -np.inf),
        condition=condition,
        parallel_condition=parallel,
    )
