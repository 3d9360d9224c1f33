"""Calibration plans: N feasible poses that determine the geometry as well as possible.

A plan is chosen from a seeded random candidate set around the home pose (a box in x, y, z and
the three angles), keeping only candidates that the nominal robot reaches with every leg at least
``min_margin`` from the serial singularity, every actuator at least ``limit_margin_rad`` inside its
limits, and a condition number at most ``max_condition``. From those it picks N by greedy
D-optimal design: each step adds the candidate that most increases ``log det(JᵀJ + δI)`` of the
identification Jacobian over the kept parameters (:mod:`parapose.calibrate.identifiability`),
evaluated at the nominal geometry with identity frames. The result is refused when its Jacobian is
rank-deficient (``degenerate_plan``) or when too few candidates are feasible (``infeasible_plan``).
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import CalibrationError, InvalidInputError
from ..files.posecsv import joint_columns, read_joint_csv, read_pose_csv, write_pose_csv
from ..ranges import CALIBRATION_CANDIDATES, CALIBRATION_POSES, require
from ..robot.stewart import StewartRobot
from .identifiability import Identifiability, analyse, require_full_rank
from .model import MeasurementModel
from .parameters import AnyRobot, AnySpec, ParameterSpace, robot_of_spec

__all__ = [
    "CalibrationPlan",
    "PlanLimits",
    "check_plan",
    "plan_jacobian",
    "plan_poses",
    "read_plan_csv",
    "sample_candidates",
    "structural_free",
]

_STRUCTURAL_POSES = 60
_STRUCTURAL_SEED = 12345


@dataclass(frozen=True)
class PlanLimits:
    """The box the candidates are drawn from (around home) and what makes one feasible.

    Attributes
    ----------
    xy_m : float
        Half-width of the box in x and y, m.
    z_m : float
        Half-height of the box in z, m.
    angle_rad : float
        Half-range of alpha, beta and gamma, rad.
    min_margin : float
        Smallest IK margin ``1 - |K|/rho`` of every leg.
    limit_margin_rad : float
        How far inside its joint limits every actuator must stay, rad.
    max_condition : float
        Largest condition number of ``dtheta/dpose``.
    """

    xy_m: float = 0.03
    z_m: float = 0.02
    angle_rad: float = math.radians(8.0)
    min_margin: float = 0.1
    limit_margin_rad: float = math.radians(5.0)
    max_condition: float = 20.0

    def check(self) -> None:
        """Raise :class:`InvalidInputError` for a negative or non-finite field."""
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value >= 0):
                raise InvalidInputError(f"plan limits: {name} must be finite and >= 0, got {value}")


@dataclass(frozen=True)
class CalibrationPlan:
    """N calibration poses of a nominal robot.

    Attributes
    ----------
    robot : str
        The nominal robot's name.
    poses : ndarray, shape (N, 6)
        Poses to command, base frame of the nominal robot, m and rad.
    angles : ndarray, shape (N, 6)
        Their actuator angles under the nominal robot, rad (what the robot is driven to).
    identifiability : Identifiability
        Singular values and kept/fixed parameters of the plan's identification Jacobian.
    candidates : int
        Feasible candidates the plan was chosen from.
    seed : int
        Seed of the candidate set.
    joint_unit : str
        Unit of ``angles``: ``"rad"``, or ``"m"`` for a 6-UPS robot (its strut readings).
    """

    robot: str
    poses: NDArray[np.float64]
    angles: NDArray[np.float64]
    identifiability: Identifiability
    candidates: int
    seed: int
    joint_unit: str = "rad"

    def write_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the plan: pose columns (mm, deg) and the nominal joint values ``theta1_deg`` … (deg),
        or for a 6-UPS robot ``q1_mm`` … (mm)."""
        return write_pose_csv(path, self.poses, extra_columns=joint_columns(self.angles, self.joint_unit))


def read_plan_csv(path: str | os.PathLike[str]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read a plan file: ``(poses (N, 6) m rad, joint values (N, 6) rad or m)``."""
    return read_pose_csv(path)[1], read_joint_csv(path)[1]


def sample_candidates(
    robot: AnyRobot, count: int, seed: int, limits: PlanLimits = PlanLimits()
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Seeded feasible candidate poses (M, 6) and their joint values (M, 6), M <= ``count``.

    ``count`` poses are drawn uniformly in the box around home and the infeasible ones dropped. A
    6-UPS robot's candidates keep ``min_margin`` of each stroke and cone range (its margins, see
    :class:`~parapose.robot.results.UpsAssessment`); ``limit_margin_rad`` is the cranks'.
    """
    limits.check()
    rng = np.random.default_rng(seed)
    half = np.array([limits.xy_m, limits.xy_m, limits.z_m, *(3 * [limits.angle_rad])])
    poses = robot.home + rng.uniform(-1.0, 1.0, size=(count, 6)) * half
    if isinstance(robot, StewartRobot):
        struts = robot.assess(poses)
        feasible = (
            struts.ok
            & (struts.margins >= limits.min_margin).all(axis=1)
            & (struts.condition <= limits.max_condition)
        )
        return poses[feasible], struts.joints[feasible]
    assessment = robot.assess(poses)
    low = robot.joint_limits[:, 0] + limits.limit_margin_rad
    high = robot.joint_limits[:, 1] - limits.limit_margin_rad
    with np.errstate(invalid="ignore"):
        feasible = (
            assessment.ok
            & (assessment.margins >= limits.min_margin).all(axis=1)
            & (assessment.angles >= low).all(axis=1)
            & (assessment.angles <= high).all(axis=1)
            & (assessment.condition <= limits.max_condition)
        )
    return poses[feasible], assessment.angles[feasible]


def plan_jacobian(space: ParameterSpace, poses: ArrayLike) -> NDArray[np.float64]:
    """The identification Jacobian (6N, P) of commanded ``poses`` at the nominal geometry, identity frames."""
    nominal = space.values()
    angles = space.nominal.ik(poses)
    model = MeasurementModel(space, angles, poses)
    return model.jacobian(nominal, np.arange(len(space)))


def structural_free(space: ParameterSpace, fixed: Sequence[str] = ()) -> NDArray[np.bool_]:
    """The parameters a rich data set determines (True) for this nominal robot; ``fixed`` are held.

    Computed on a fixed-seed set of feasible poses spanning the default plan box, so that the split
    depends only on the robot's structure (axes, frames), never on the data at hand. Cached per
    robot description.
    """
    space.index(list(fixed))  # unknown names fail here, with the list of valid forms
    return _structural_free(space.nominal.spec, tuple(fixed)).copy()


@functools.lru_cache(maxsize=8)
def _structural_free(spec: AnySpec, fixed: tuple[str, ...]) -> NDArray[np.bool_]:
    space = ParameterSpace(robot_of_spec(spec))
    poses, _ = sample_candidates(space.nominal, 4 * _STRUCTURAL_POSES, _STRUCTURAL_SEED)
    if poses.shape[0] < _STRUCTURAL_POSES // 2:
        raise CalibrationError(
            f"robot '{space.nominal.name}': fewer than {_STRUCTURAL_POSES // 2} poses around home are "
            "feasible, too few to analyse which parameters are observable; check the robot's limits",
            code="infeasible_plan",
        )
    analysis = analyse(plan_jacobian(space, poses[:_STRUCTURAL_POSES]), space.names, space.index(fixed))
    return np.array([name in analysis.free for name in space.names])


def _greedy_d_optimal(
    rows: NDArray[np.float64], n: int, progress: Callable[[int, int], None] | None
) -> list[int]:
    """Greedy D-optimal choice of ``n`` of the (C, 6, P) candidate Jacobian blocks."""
    count, _, params = rows.shape
    info = np.einsum("cip,ciq->pq", rows, rows) / count
    delta = 1e-8 * float(np.trace(info)) / params
    inverse = np.eye(params) / delta  # (delta I + sum of the chosen J^T J)^-1, kept by Woodbury updates
    chosen: list[int] = []
    available = np.ones(count, dtype=bool)
    for step in range(n):
        # gain = log det(I + J_c M^-1 J_c^T): the information candidate c adds.
        projected = np.einsum("cip,pq->ciq", rows, inverse)
        gram = np.einsum("ciq,cjq->cij", projected, rows) + np.eye(6)
        gain = np.linalg.slogdet(gram)[1]
        gain[~available] = -np.inf
        best = int(np.argmax(gain))
        chosen.append(best)
        available[best] = False
        inverse = inverse - projected[best].T @ np.linalg.solve(gram[best], projected[best])
        if progress is not None:
            progress(step + 1, n)
    return chosen


def check_plan(
    robot: AnyRobot, poses: ArrayLike, fixed: Sequence[str] = (), what: str = "the plan"
) -> Identifiability:
    """The identifiability of commanded ``poses`` (N, 6) for ``robot``; refuse a degenerate set.

    Raises
    ------
    CalibrationError
        ``too_few_poses`` (6N equations < kept parameters), ``degenerate_plan``.
    UnreachablePoseError
        A pose the robot cannot reach.
    """
    space = ParameterSpace(robot)
    free = structural_free(space, fixed)
    rows = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    require_enough_poses(rows.shape[0], int(free.sum()), what)
    analysis = analyse(plan_jacobian(space, rows), space.names, space.index(fixed), free=free)
    require_full_rank(analysis, what)
    return analysis


def require_enough_poses(samples: int, free: int, what: str) -> None:
    """Refuse fewer than ``ceil(free / 6)`` poses (each pose gives 6 equations).

    Raises
    ------
    CalibrationError
        ``too_few_poses``.
    """
    needed = math.ceil(free / 6)
    if samples < needed:
        raise CalibrationError(
            f"{what} has {samples} pose(s): {free} free parameters need at least {needed} poses "
            f"(6 equations each), and noise wants several times more (e.g. {3 * needed} or more)",
            code="too_few_poses",
        )


def plan_poses(
    robot: AnyRobot,
    n: int,
    *,
    seed: int = 0,
    candidates: int = 2000,
    limits: PlanLimits = PlanLimits(),
    fixed: Sequence[str] = (),
    progress: Callable[[int, int], None] | None = None,
) -> CalibrationPlan:
    """Choose ``n`` feasible, well-conditioned calibration poses for ``robot`` (greedy D-optimal).

    Parameters
    ----------
    robot : Robot or StewartRobot
        The nominal robot (the one the controller uses while the plan is driven).
    n : int
        Number of poses, 1 to 10 000 (:data:`~parapose.ranges.CALIBRATION_POSES`).
    seed : int
        Seed of the candidate set; the same seed gives the same plan.
    candidates : int
        Random poses drawn before the feasibility filter, 1 to 100 000
        (:data:`~parapose.ranges.CALIBRATION_CANDIDATES`).
    limits : PlanLimits
        Candidate box and feasibility thresholds.
    fixed : sequence of str
        Parameters to hold at nominal in addition to the unobservable ones.
    progress : callable(step, n), optional
        Called after each chosen pose.

    Raises
    ------
    InvalidInputError
        ``out_of_range``: ``n`` or ``candidates`` above its range (refused before any candidate is
        drawn).
    CalibrationError
        ``too_few_poses``, ``infeasible_plan`` (fewer than ``n`` feasible candidates: widen the box
        or relax the thresholds), ``degenerate_plan`` (the candidates cannot determine the geometry,
        e.g. a box that varies only some axes).
    """
    if n < 1 or candidates < 1:
        raise InvalidInputError(f"n and candidates must be >= 1, got n = {n}, candidates = {candidates}")
    require(n, CALIBRATION_POSES, "n")
    require(candidates, CALIBRATION_CANDIDATES, "candidates")
    space = ParameterSpace(robot)
    free = structural_free(space, fixed)
    require_enough_poses(n, int(free.sum()), f"a plan of {n} poses")
    poses, angles = sample_candidates(robot, candidates, seed, limits)
    if poses.shape[0] < n:
        raise CalibrationError(
            f"only {poses.shape[0]} of {candidates} candidate poses are feasible (margin >= "
            f"{limits.min_margin}, {math.degrees(limits.limit_margin_rad):g} deg inside the joint limits, "
            f"condition <= {limits.max_condition:g}), fewer than the {n} asked for; draw more candidates, "
            "widen the box or relax the thresholds",
            code="infeasible_plan",
        )
    jacobian = plan_jacobian(space, poses)[:, free]
    rows = jacobian.reshape(poses.shape[0], 6, -1)
    chosen = _greedy_d_optimal(rows, n, progress)
    analysis = analyse(plan_jacobian(space, poses[chosen]), space.names, space.index(fixed), free=free)
    require_full_rank(analysis, f"the best {n} of the {poses.shape[0]} feasible candidate poses")
    unit = "m" if isinstance(robot, StewartRobot) else "rad"
    return CalibrationPlan(
        robot.name, poses[chosen], angles[chosen], analysis, int(poses.shape[0]), seed, joint_unit=unit
    )
