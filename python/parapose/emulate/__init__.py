"""Emulators of the hardware around the runtime, as separate processes speaking the wire formats of
``docs/wire-formats.md``: the tracker (:mod:`~parapose.emulate.tracker`) and the robot
(:mod:`~parapose.emulate.robot`: the twin's plant in Rust behind the actuator datagrams)."""

from __future__ import annotations

from .robot import RobotEmulator, RobotEmulatorError
from .tracker import TrackerEmulator, TrackerEmulatorConfig, TrackerEmulatorStats

__all__ = [
    "RobotEmulator",
    "RobotEmulatorError",
    "TrackerEmulator",
    "TrackerEmulatorConfig",
    "TrackerEmulatorStats",
]
