"""Joint angle ↔ drive position counts, per joint (``docs/canopen.md``, "Scaling").

A CiA 402 drive counts its motor's encoder: the position actual value 0x6064 and the target position
0x607A are in counts. The joint angle (rad) is

    angle_rad = direction · (counts − zero_offset_counts) · 2π / (counts_per_rev · ratio)

with ``counts_per_rev`` the encoder's counts per motor revolution (after the drive's quadrature
multiplication), ``ratio`` the transmission (motor revolutions per joint revolution, a gearbox's
reduction), ``direction`` +1 or −1 (the motor turns the joint the other way) and
``zero_offset_counts`` the counts at the joint's zero angle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from ..errors import InvalidInputError

__all__ = ["INT32_MAX", "INT32_MIN", "JointScaling"]

INT32_MIN = -(2**31)
"""The smallest position a CiA 402 position object (INTEGER32) holds, counts."""
INT32_MAX = 2**31 - 1
"""The largest position a CiA 402 position object (INTEGER32) holds, counts."""


@dataclass(frozen=True)
class JointScaling:
    """The six joints' scaling, actuator 1 first.

    Attributes
    ----------
    counts_per_rev : tuple of 6 int
        Encoder counts per motor revolution (> 0).
    direction : tuple of 6 int
        +1 or −1.
    zero_offset_counts : tuple of 6 int
        Counts at the joint's zero angle.
    ratio : tuple of 6 float
        Motor revolutions per joint revolution (> 0).
    """

    counts_per_rev: tuple[int, ...]
    direction: tuple[int, ...] = (1,) * 6
    zero_offset_counts: tuple[int, ...] = (0,) * 6
    ratio: tuple[float, ...] = (1.0,) * 6
    counts_per_rad: tuple[float, ...] = field(init=False, repr=False)
    """Signed counts per joint radian, per joint (direction included)."""

    def __post_init__(self) -> None:
        for name in ("counts_per_rev", "direction", "zero_offset_counts", "ratio"):
            if len(getattr(self, name)) != 6:
                raise InvalidInputError(f"JointScaling.{name}: give 6 values, one per joint")
        if any(c <= 0 for c in self.counts_per_rev) or any(not r > 0 for r in self.ratio):
            raise InvalidInputError("JointScaling: counts_per_rev and ratio must be > 0")
        if any(d not in (1, -1) for d in self.direction):
            raise InvalidInputError("JointScaling.direction: each is 1 or -1")
        per_rad = zip(self.direction, self.counts_per_rev, self.ratio, strict=True)
        object.__setattr__(self, "counts_per_rad", tuple(d * c * r / (2.0 * math.pi) for d, c, r in per_rad))

    def angle_rad(self, joint: int, counts: int) -> float:
        """Joint ``joint``'s angle (rad) at the drive's position ``counts``."""
        return (counts - self.zero_offset_counts[joint]) / self.counts_per_rad[joint]

    def counts(self, joint: int, angle_rad: float) -> int:
        """The drive position (counts, rounded) of joint ``joint`` at ``angle_rad``.

        Raises
        ------
        InvalidInputError
            The position does not fit the drive's INTEGER32 (an angle far out of range, NaN).
        """
        value = self.zero_offset_counts[joint] + angle_rad * self.counts_per_rad[joint]
        if not INT32_MIN <= value <= INT32_MAX:  # NaN fails this too
            raise InvalidInputError(
                f"joint {joint + 1}: {angle_rad!r} rad is {value!r} counts, outside the drive's INTEGER32 "
                "position; check counts_per_rev, ratio and zero_offset_counts"
            )
        return round(value)

    def all_angles_rad(self, counts: Sequence[int]) -> tuple[float, ...]:
        """The six joint angles (rad) at the six drive positions (counts)."""
        return tuple(self.angle_rad(joint, value) for joint, value in enumerate(counts))
