"""The live status of a run while its loop goes on: one line of time, tracking error, tracker rate and
loop timing, rewritten on a terminal or printed every few seconds elsewhere."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any

__all__ = ["StatusCallback", "print_status", "status_line"]

StatusCallback = Callable[[dict[str, Any], float], None]
"""Called about every 0.2 s with the runtime's status and the tracker's rate over the last interval, Hz."""


def status_line(status: dict[str, Any], tracker_rate_hz: float, duration_s: float) -> str:
    """One line: time, tracking error (of the estimate), tracker rate and age, loop timing."""

    def value(key: str, scale: float, fmt: str) -> str:
        number = float(status[key])
        return "  -  " if not math.isfinite(number) else format(number * scale, fmt)

    feedback = "angle-only" if status["angle_only"] else "fused"
    return (
        f"t {value('time_s', 1.0, '6.2f')}/{duration_s:.2f} s"
        f" | error {value('position_error_m', 1e3, '7.3f')} mm"
        f" {value('angle_error_rad', 180 / math.pi, '6.3f')} deg | tracker {tracker_rate_hz:4.1f} Hz"
        f" age {value('tracker_age_s', 1e3, '5.0f')} ms ({feedback}) | period p99"
        f" {value('period_error_p99_s', 1e6, '5.0f')} us max {value('period_error_max_s', 1e6, '6.0f')} us,"
        f" {status['overruns']} overruns"
    )


def print_status(duration_s: float, stream: Any = sys.stderr, every_s: float = 5.0) -> StatusCallback:
    """A status callback: on a terminal it rewrites one line at each call; elsewhere (a log file, CI) it
    prints a line every ``every_s`` seconds."""
    interactive = bool(getattr(stream, "isatty", lambda: False)())
    last = -math.inf

    def show(status: dict[str, Any], tracker_rate_hz: float) -> None:
        nonlocal last, interactive, every_s
        line = status_line(status, tracker_rate_hz, duration_s)
        try:
            if interactive:
                stream.write("\r" + line + "\x1b[K")
                stream.flush()
            elif time.monotonic() - last >= every_s:
                last = time.monotonic()
                print(line, file=stream, flush=True)
        except (OSError, ValueError):  # the terminal is gone (SIGHUP, a dropped SSH session): stop showing
            interactive, every_s = False, math.inf

    return show
