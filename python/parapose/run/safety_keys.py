"""The run file's ``[safety]`` and ``[move_to_start]`` sections (``docs/run-file.md``): the
supervisor's limits and the jerk-limited move to the trajectory's start, SI."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..files.tables import Table
from ..files.units import DEG, DEG_S, DEG_S2, DEG_S3, HZ, MM, MM_S, MM_S2, MM_S3, S, Unit, V
from ..ranges import (
    MISSED_REPLIES,
    MOVE_ANGULAR_ACCELERATION,
    MOVE_ANGULAR_JERK,
    MOVE_ANGULAR_SPEED,
    MOVE_LINEAR_ACCELERATION,
    MOVE_LINEAR_JERK,
    MOVE_LINEAR_SPEED,
    STOP_PHASE_S,
    TRACKER_TIMEOUT_S,
)
from ..sim.metrics import AXES
from ..sim.trajectory import Trajectory

__all__ = ["MoveLimits", "read_move", "read_safety"]


@dataclass(frozen=True)
class MoveLimits:
    """The jerk-limited move to the trajectory's start: per-axis limits (x, y, z in m, angles in rad).

    Attributes
    ----------
    velocity, acceleration, jerk : tuple of 6 float
        m/s, m/s², m/s³ on x, y, z and rad/s, rad/s², rad/s³ on α, β, γ.
    tolerance_m, tolerance_rad : float
        A robot closer than this to the start pose (position, angle) needs no move.
    """

    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    jerk: tuple[float, ...]
    tolerance_m: float
    tolerance_rad: float


def read_safety(table: Table) -> tuple[dict[str, Any], float]:
    """``[safety]``: the supervisor's limits (the core's keys, SI) and the joint speed limit, rad/s."""
    limits = {
        "joint_limit_margin_rad": table.number("joint_limit_margin_deg", DEG, math.radians(2.0), minimum=0.0),
        "max_position_error_m": table.number("max_position_error_mm", MM, 0.02, positive=True),
        "max_angle_error_rad": table.number("max_angle_error_deg", DEG, 0.2, positive=True),
        "tracker_degrade_after_s": table.number("tracker_degrade_after_s", S, 0.2, within=TRACKER_TIMEOUT_S),
        "tracker_stop_after_s": table.number("tracker_stop_after_s", S, 1.0, within=TRACKER_TIMEOUT_S),
        "max_missed_replies": table.integer("max_missed_replies", 2, within=MISSED_REPLIES),
        "voltage_limit_v": table.number("voltage_limit_v", V, 10.0, positive=True, maximum=10.0),
        "hold_s": table.number("hold_s", S, 0.1, within=STOP_PHASE_S),
        "ramp_s": table.number("ramp_s", S, 0.1, within=STOP_PHASE_S),
    }
    if limits["tracker_stop_after_s"] < limits["tracker_degrade_after_s"]:
        raise table.error(
            "tracker_stop_after_s",
            "out_of_range",
            "must be >= tracker_degrade_after_s (degrade first, then stop)",
        )
    limits.update(_motion_limits(table))
    speed = table.number("max_joint_speed_deg_s", DEG_S, math.radians(120.0), positive=True)
    return table.finished(limits), speed


def _motion_limits(table: Table) -> dict[str, Any]:
    """The joint setpoints' rate and oscillation limits: a number, derived from the trajectory when
    absent (None for the core), off (inf) when its ``check_`` key is false."""

    def limit(key: str, unit: Unit, check: str) -> float | None:
        value = table.number(key, unit, math.nan, positive=True)
        if not table.boolean(check, True):
            return math.inf
        return None if math.isnan(value) else value

    return {
        "max_setpoint_rate_rad_s": limit("max_setpoint_rate_deg_s", DEG_S, "check_setpoint_rate"),
        "max_oscillation_rad": limit("max_setpoint_oscillation_deg", DEG, "check_setpoint_oscillation"),
        "oscillation_cutoff_hz": table.number(
            "oscillation_cutoff_hz", HZ, 10.0, positive=True, maximum=1000.0
        ),
        "oscillation_window_s": table.number("oscillation_window_s", S, 0.5, positive=True, maximum=10.0),
    }


def _check_handover(table: Table, limits: MoveLimits, trajectory: Trajectory) -> None:
    """The move arrives with the trajectory's initial velocity and acceleration (no jump at the
    hand-over): refused, naming the key, when they are beyond the move's limits."""
    velocity, acceleration = trajectory.start_rates()
    deg = math.degrees(1.0)
    checks = (
        (
            velocity,
            limits.velocity,
            ("max_speed_mm_s", "mm/s", 1e3),
            ("max_angular_speed_deg_s", "deg/s", deg),
        ),
        (
            acceleration,
            limits.acceleration,
            ("max_acceleration_mm_s2", "mm/s²", 1e3),
            ("max_angular_acceleration_deg_s2", "deg/s²", deg),
        ),
    )
    for rates, bounds, linear, angular in checks:
        over = np.flatnonzero(np.abs(rates) > np.asarray(bounds))
        if over.size:
            axis = int(over[0])
            key, unit, scale = linear if axis < 3 else angular
            raise table.error(
                key,
                "out_of_range",
                f"the trajectory starts at {abs(rates[axis]) * scale:.4g} {unit} on {AXES[axis]}, above "
                f"this limit ({bounds[axis] * scale:.4g} {unit}); the move to the start arrives with the "
                "trajectory's rates, so raise it",
            )


def read_move(table: Table, trajectory: Trajectory) -> MoveLimits:
    """The move's limits, refused when the trajectory starts faster than the move may arrive."""

    def six(linear: float, angular: float) -> tuple[float, ...]:
        return (linear,) * 3 + (angular,) * 3

    limits = table.finished(
        MoveLimits(
            velocity=six(
                table.number("max_speed_mm_s", MM_S, 0.02, within=MOVE_LINEAR_SPEED),
                table.number("max_angular_speed_deg_s", DEG_S, math.radians(5.0), within=MOVE_ANGULAR_SPEED),
            ),
            acceleration=six(
                table.number("max_acceleration_mm_s2", MM_S2, 0.1, within=MOVE_LINEAR_ACCELERATION),
                table.number(
                    "max_angular_acceleration_deg_s2",
                    DEG_S2,
                    math.radians(25.0),
                    within=MOVE_ANGULAR_ACCELERATION,
                ),
            ),
            jerk=six(
                table.number("max_jerk_mm_s3", MM_S3, 1.0, within=MOVE_LINEAR_JERK),
                table.number(
                    "max_angular_jerk_deg_s3", DEG_S3, math.radians(250.0), within=MOVE_ANGULAR_JERK
                ),
            ),
            tolerance_m=table.number("tolerance_mm", MM, 0.05e-3, positive=True),
            tolerance_rad=table.number("tolerance_deg", DEG, math.radians(0.005), positive=True),
        ),
    )
    _check_handover(table, limits, trajectory)
    return limits
