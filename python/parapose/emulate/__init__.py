"""Emulators of the hardware around the runtime, as separate processes speaking the wire formats of
``docs/wire-formats.md``: the tracker (:mod:`~parapose.emulate.tracker`)."""

from __future__ import annotations

from .tracker import TrackerEmulator, TrackerEmulatorConfig, TrackerEmulatorStats

__all__ = ["TrackerEmulator", "TrackerEmulatorConfig", "TrackerEmulatorStats"]
