"""The report of a whole-trajectory feasibility check (:meth:`parapose.Robot.check_trajectory`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import UnreachablePoseError

if TYPE_CHECKING:
    from .._core import TrajectoryCheck

__all__ = ["TrajectoryFailure", "TrajectoryReport"]

#: Unit of ``TrajectoryFailure.value`` per reason, and the factor from SI to that unit.
_REASON_UNIT = {
    "unreachable": ("(margin)", 1.0),
    "other_assembly": ("(margin)", 1.0),
    "outside_limits": ("deg", 180.0 / np.pi),
    "near_serial_singularity": ("(margin)", 1.0),
    "ill_conditioned": ("(condition number)", 1.0),
    "joint_speed": ("deg/s", 180.0 / np.pi),
    "time_not_increasing": ("s", 1.0),
    "non_finite": ("", 1.0),
}

_REASON_TEXT = {
    "other_assembly": "a platform joint would be on the other side of its crank plane (mirrored assembly)",
    "non_finite": "a pose or time value is NaN or infinite",
    "unreachable": "the leg cannot reach the pose",
    "outside_limits": "the leg's angle is outside its joint limits",
    "near_serial_singularity": "the leg is closer to a serial singularity than min_margin",
    "ill_conditioned": "the condition number exceeds max_condition",
    "joint_speed": "the actuator would move faster than max_joint_speed",
    "time_not_increasing": "sample times do not strictly increase",
}


@dataclass(frozen=True)
class TrajectoryFailure:
    """The first infeasible sample.

    Attributes
    ----------
    sample : int
        0-based sample index.
    leg : int or None
        1-based leg, when the reason concerns one leg.
    reason : str
        Stable code: ``non_finite``, ``unreachable``, ``other_assembly``, ``outside_limits``,
        ``near_serial_singularity``, ``ill_conditioned``, ``joint_speed``, ``time_not_increasing``.
    value : float
        The offending value: angle (rad), margin, condition number, speed (rad/s) or time (s).
    time : float or None
        The sample's time, s, when times were given.
    """

    sample: int
    leg: int | None
    reason: str
    value: float
    time: float | None

    def describe(self) -> str:
        """One line: where and why."""
        where = f"sample {self.sample}" + ("" if self.time is None else f" (t = {self.time:.4f} s)")
        leg = "" if self.leg is None else f", leg {self.leg}"
        unit, factor = _REASON_UNIT[self.reason]
        value = "" if not unit else f" ({self.value * factor:.6g} {unit})"
        return f"{where}{leg}: {_REASON_TEXT[self.reason]}{value}"


@dataclass(frozen=True)
class TrajectoryReport:
    """Feasibility of a trajectory: whether it can be run, and how close it comes to the limits.

    Attributes
    ----------
    feasible : bool
        No sample failed.
    samples : int
        Number of samples checked.
    failing_samples : int
        Number of samples that failed any check.
    first_failure : TrajectoryFailure or None
        The first failing sample.
    worst_margin, worst_margin_sample : float, int
        Smallest IK margin over the reachable samples (0 = serial singularity) and where.
    worst_condition, worst_condition_sample : float, int
        Largest condition number of ``dtheta/dpose`` and where.
    max_joint_speed, max_joint_speed_sample : float, int
        Largest actuator speed (rad/s) and where; 0 without times.
    """

    feasible: bool
    samples: int
    failing_samples: int
    first_failure: TrajectoryFailure | None
    worst_margin: float
    worst_margin_sample: int
    worst_condition: float
    worst_condition_sample: int
    max_joint_speed: float
    max_joint_speed_sample: int

    @classmethod
    def from_core(
        cls, raw: TrajectoryCheck, samples: int, times: NDArray[np.float64] | None
    ) -> TrajectoryReport:
        """Build the report from the dict that ``_core.RobotModel.check_trajectory`` returns."""
        failure = None
        if raw["first_failure"] is not None:
            sample, leg, reason, value = raw["first_failure"]
            failure = TrajectoryFailure(
                sample=int(sample),
                leg=None if leg is None else int(leg) + 1,
                reason=str(reason),
                value=float(value),
                time=None if times is None else float(times[sample]),
            )
        margin, margin_at = raw["worst_margin"]
        condition, condition_at = raw["worst_condition"]
        speed, speed_at = raw["max_joint_speed"]
        return cls(
            feasible=failure is None,
            samples=samples,
            failing_samples=int(raw["failing_samples"]),
            first_failure=failure,
            worst_margin=float(margin),
            worst_margin_sample=int(margin_at),
            worst_condition=float(condition),
            worst_condition_sample=int(condition_at),
            max_joint_speed=float(speed),
            max_joint_speed_sample=int(speed_at),
        )

    def __str__(self) -> str:
        head = (
            f"feasible: {self.samples} samples"
            if self.feasible
            else f"NOT feasible: {self.failing_samples} of {self.samples} samples fail; first at "
            + (self.first_failure.describe() if self.first_failure else "?")
        )
        return (
            f"{head}\n  worst margin {self.worst_margin:.4f} (sample {self.worst_margin_sample}), "
            f"worst condition number {self.worst_condition:.3f} (sample {self.worst_condition_sample}), "
            f"max joint speed {self.max_joint_speed:.4f} rad/s (sample {self.max_joint_speed_sample})"
        )

    def raise_if_infeasible(self) -> None:
        """Raise :class:`~parapose.UnreachablePoseError` naming the first failing sample and leg."""
        failure = self.first_failure
        if failure is not None:
            raise UnreachablePoseError(
                f"trajectory is not feasible: {self.failing_samples} of {self.samples} samples fail; "
                f"first at {failure.describe()}",
                samples=[failure.sample],
                legs=[() if failure.leg is None else (failure.leg,)],
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (infinities as None)."""

        def clean(value: Any) -> Any:
            if isinstance(value, float) and not np.isfinite(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            return value

        return clean(asdict(self))  # type: ignore[no-any-return]
