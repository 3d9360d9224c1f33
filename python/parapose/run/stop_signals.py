"""The signals that stop a run under control (Ctrl-C, SIGTERM, SIGHUP) rather than ending the process."""

from __future__ import annotations

import signal
import threading
from typing import Any

__all__ = ["STOP_SIGNALS", "StopSignals"]

STOP_SIGNALS = {
    signal.SIGINT: "stop_requested",
    signal.SIGTERM: "termination_signal",
    signal.SIGHUP: "termination_signal",
}
"""The signals that stop a run under control, and the runtime's stop code of each."""


class StopSignals:
    """While a run goes on (and its results are written), :data:`STOP_SIGNALS` ask for its controlled
    stop instead of ending the process; the first one's code wins and later ones change nothing, so a
    second Ctrl-C or SIGTERM cannot skip the safe state. Python runs the handler in the main thread
    (``RuntimeRun.wait`` lets it run every 5 ms); elsewhere the process's handlers are left alone."""

    def __init__(self) -> None:
        self.received: int | None = None
        self._handle: Any = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for number in STOP_SIGNALS:
                self._previous[number] = signal.signal(number, self._on_signal)
        return self

    def __exit__(self, *_: object) -> None:
        for number, previous in self._previous.items():
            signal.signal(number, signal.SIG_DFL if previous is None else previous)

    @property
    def name(self) -> str | None:
        """The first signal's name, e.g. ``"SIGTERM"``."""
        return None if self.received is None else signal.Signals(self.received).name

    def _on_signal(self, number: int, _frame: Any) -> None:
        if self.received is None:
            self.received = number
        if self._handle is not None:
            self._handle.stop(STOP_SIGNALS[signal.Signals(self.received)])

    def attach(self, handle: Any) -> None:
        """Stop ``handle`` at the next signal (at once when one came while it started)."""
        self._handle = handle
        if self.received is not None:
            handle.stop(STOP_SIGNALS[signal.Signals(self.received)])
