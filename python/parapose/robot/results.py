"""What the robot's kinematics return: the result objects of IK, assessment, FK and singularity
checks (arrays with the leading shape of the poses, SI units) and the core's status names."""

from __future__ import annotations

from dataclasses import dataclass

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
