"""The ``[setpoint]`` table of a run file: where the run's setpoints come from (``docs/run-file.md``,
``docs/cooperation.md``).

::

    [setpoint]
    source = "stream"                    # "trajectory" (default: [trajectory] is played) or "stream"
    bind = "0.0.0.0:47200"               # stream: where the setpoint datagrams arrive (port 0: any)
    max_speed_mm_s = 50.0                # the jerk-limited filter's limits, per pose component
    max_angular_speed_deg_s = 28.6
    max_acceleration_mm_s2 = 500.0
    max_angular_acceleration_deg_s2 = 286.5
    max_jerk_mm_s3 = 10000.0
    max_angular_jerk_deg_s3 = 5729.6
    max_joint_speed_deg_s = 171.9        # a target asking a joint for more is refused (too_fast)
    horizon_ms = 50.0                    # a target is extrapolated to the tick by at most this
    stale_after_ms = 100.0               # older: hold it (the filter brings the platform to rest)
    lost_after_ms = 500.0                # nothing accepted for this long: stop 30 (or 31: all refused)
    max_latency_ms = 50.0                # later than the fastest datagram by more: late, not used
    clock_jump_ms = 250.0                # arrival − sender time moved by more: the sender's clock jumped
    offset_window_s = 2.0                # the clock offset's minimum is kept over two such windows
    relative_pose_mm = [10.0, 0.0, -40.0]  # the streamed pose is the tool's T_H, the target T_H · T_rel:
    relative_pose_deg = [0.0, 0.0, 5.7]    # T_rel, the platform's pose in the tool's frame (default: none)

With ``source = "stream"`` the trajectory still gives the start pose (the move to the start goes there,
and the filter starts at rest on it) and the run's length; the streamed poses replace its samples tick
by tick. :func:`read_setpoint` reads the table; the runtime opens the receiver before motion (a port in
use is refused there, ``setpoint_unavailable``). With ``relative_pose_mm`` or ``relative_pose_deg`` (either
one; the other is then zero) the streamed pose is the tool body's ``T_H`` and the platform's target is
``T_H · T_rel`` (``R = Rz(γ)·Ry(β)·Rx(α)``), checked like any streamed target.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..files.tables import Table
from ..files.units import DEG, DEG_S, DEG_S2, DEG_S3, MM, MM_S, MM_S2, MM_S3, MS, S
from ..ranges import Range
from .driver_keys import read_address

if TYPE_CHECKING:
    from .._core import SetpointStreamDict

__all__ = ["DEFAULT_BIND", "SetpointSettings", "read_setpoint"]

DEFAULT_BIND = "0.0.0.0:47200"
"""Where a stream is received when ``bind`` is not given."""
LINEAR_SPEED = Range(0.0, 1.0, open_minimum=True)
"""The filter's speed limit on x, y, z, m/s."""
ANGULAR_SPEED = Range(0.0, 10.0, open_minimum=True)
"""... on α, β, γ, rad/s."""
LINEAR_ACCELERATION = Range(0.0, 100.0, open_minimum=True)
ANGULAR_ACCELERATION = Range(0.0, 1000.0, open_minimum=True)
LINEAR_JERK = Range(0.0, 1.0e4, open_minimum=True)
ANGULAR_JERK = Range(0.0, 1.0e5, open_minimum=True)
JOINT_SPEED = Range(0.0, 100.0, open_minimum=True)
"""A target's joint speed limit, rad/s."""
HORIZON_S = Range(0.0, 1.0)
"""The longest extrapolation of a target, s."""
STREAM_TIME_S = Range(0.0, 60.0, open_minimum=True)
"""Stale, lost, late, jump and window times, s."""


@dataclass(frozen=True)
class SetpointSettings:
    """A streamed setpoint source (``source = "stream"``), SI.

    Attributes
    ----------
    bind : str
        ``HOST:PORT`` where the datagrams arrive (port 0: any free port).
    max_velocity, max_acceleration, max_jerk : tuple of 6 float
        The jerk-limited filter's limits per pose component: m/s, m/s², m/s³ on x, y, z and rad/s,
        rad/s², rad/s³ on α, β, γ.
    max_joint_speed_rad_s : float
        A target asking a joint for more is refused (``too_fast``).
    horizon_s, stale_after_s, lost_after_s : float
        The longest extrapolation of a target to the tick; hold a target older than ``stale_after_s``;
        stop when nothing was accepted for ``lost_after_s``.
    max_latency_s, clock_jump_s, offset_window_s : float
        The receiver's: a datagram later than the fastest by more is ``late``; a change of arrival −
        sender time by more is a clock jump; the clock offset's windows.
    relative_pose : tuple of 6 float or None
        ``T_rel``, the platform's pose in the tool's frame (m, rad): the target is the streamed
        ``T_H · T_rel``; None: the streamed pose is the target.
    """

    bind: str
    max_velocity: tuple[float, ...]
    max_acceleration: tuple[float, ...]
    max_jerk: tuple[float, ...]
    max_joint_speed_rad_s: float
    horizon_s: float
    stale_after_s: float
    lost_after_s: float
    max_latency_s: float
    clock_jump_s: float
    offset_window_s: float
    relative_pose: tuple[float, ...] | None = None

    def core_dict(self) -> SetpointStreamDict:
        """The settings as ``parapose._core.start_run(setpoint=...)`` takes them."""
        settings: SetpointStreamDict = {
            "bind": self.bind,
            "max_velocity": list(self.max_velocity),
            "max_acceleration": list(self.max_acceleration),
            "max_jerk": list(self.max_jerk),
            "max_joint_speed_rad_s": self.max_joint_speed_rad_s,
            "horizon_s": self.horizon_s,
            "stale_after_s": self.stale_after_s,
            "lost_after_s": self.lost_after_s,
            "max_latency_s": self.max_latency_s,
            "clock_jump_s": self.clock_jump_s,
            "offset_window_s": self.offset_window_s,
        }
        if self.relative_pose is not None:
            settings["relative_pose"] = list(self.relative_pose)
        return settings


def _six(linear: float, angular: float) -> tuple[float, ...]:
    return (linear,) * 3 + (angular,) * 3


def _relative_pose(table: Table) -> tuple[float, ...] | None:
    """``relative_pose_mm`` and ``relative_pose_deg`` as ``T_rel`` (m, rad); None when neither is set."""
    given = table.has("relative_pose_mm") or table.has("relative_pose_deg")
    position = table.numbers("relative_pose_mm", 3, MM, (0.0,) * 3)
    rotation = table.numbers("relative_pose_deg", 3, DEG, (0.0,) * 3)
    return position + rotation if given else None


def read_setpoint(table: Table) -> SetpointSettings | None:
    """``[setpoint]``: None for the trajectory (the default), the stream's settings otherwise.

    Raises
    ------
    ScenarioError
        ``unknown_choice`` (``source``), ``bad_address`` (``bind``), ``out_of_range`` (a limit, or
        ``lost_after_ms`` not above ``stale_after_ms``, ``clock_jump_ms`` not above
        ``max_latency_ms``), ``unknown_key``.
    """
    source = table.text("source", "trajectory", choices=["trajectory", "stream"])
    if source == "trajectory":
        table.finish('the trajectory source has no other key; write source = "stream" for a stream')
        return None
    velocity = _six(
        table.number("max_speed_mm_s", MM_S, 0.05, within=LINEAR_SPEED),
        table.number("max_angular_speed_deg_s", DEG_S, 0.5, within=ANGULAR_SPEED),
    )
    acceleration = _six(
        table.number("max_acceleration_mm_s2", MM_S2, 0.5, within=LINEAR_ACCELERATION),
        table.number("max_angular_acceleration_deg_s2", DEG_S2, 5.0, within=ANGULAR_ACCELERATION),
    )
    jerk = _six(
        table.number("max_jerk_mm_s3", MM_S3, 10.0, within=LINEAR_JERK),
        table.number("max_angular_jerk_deg_s3", DEG_S3, 100.0, within=ANGULAR_JERK),
    )
    settings = SetpointSettings(
        bind=read_address(table, "bind", DEFAULT_BIND, any_port=True),
        max_velocity=velocity,
        max_acceleration=acceleration,
        max_jerk=jerk,
        max_joint_speed_rad_s=table.number("max_joint_speed_deg_s", DEG_S, 3.0, within=JOINT_SPEED),
        horizon_s=table.number("horizon_ms", MS, 0.05, within=HORIZON_S),
        stale_after_s=table.number("stale_after_ms", MS, 0.1, within=STREAM_TIME_S),
        lost_after_s=table.number("lost_after_ms", MS, 0.5, within=STREAM_TIME_S),
        max_latency_s=table.number("max_latency_ms", MS, 0.05, within=STREAM_TIME_S),
        clock_jump_s=table.number("clock_jump_ms", MS, 0.25, within=STREAM_TIME_S),
        offset_window_s=table.number("offset_window_s", S, 2.0, within=STREAM_TIME_S),
        relative_pose=_relative_pose(table),
    )
    for later, earlier, rule in (
        ("lost_after_ms", "stale_after_ms", "hold first, then stop"),
        ("clock_jump_ms", "max_latency_ms", "a late datagram is not a jump of the clock"),
    ):
        later_s = getattr(settings, later.replace("_ms", "_s"))
        earlier_s = getattr(settings, earlier.replace("_ms", "_s"))
        if not later_s > earlier_s:
            raise table.error(
                later,
                "out_of_range",
                f"{later_s * 1e3:g} ms must be > {earlier} ({earlier_s * 1e3:g} ms): {rule}",
            )
    return table.finished(settings)
