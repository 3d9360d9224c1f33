"""The thesis's experiment (chapter 5) on the emulators, once per controller: the ``thesis-experiment``
trajectory on the as-built robot, the controller's model the nominal ``thesis`` robot, the C-Track over
a serial link — each run on fresh emulator processes (:func:`~parapose.run.emulated.run_on_emulators`),
with the metrics of the true pose, the estimate and the tracker, and the loop's timing."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .emulated import run_on_emulators
from .file import RunFile, load_run_string
from .log import read_run_log
from .runner import RunResult

__all__ = [
    "DEMO_CONTROLLERS",
    "EMULATED_MAX_MISSED_REPLIES",
    "QTM_LATENCY_S",
    "QTM_RATE_HZ",
    "compare_on_emulators",
    "cpu_times",
    "experiment_run_file",
    "run_summary",
    "steal_percent",
    "tracker_to_command_latency",
]

QTM_RATE_HZ = 120.0
"""The emulated Qualisys system's frame rate in the comparison (``tracker="qtm"``), Hz."""
QTM_LATENCY_S = 0.005
"""... and its capture-to-stream latency, s (QTM's real-time output: a few ms)."""

DEMO_CONTROLLERS = ("open-loop", "thesis-pi", "parapose-cascade")
"""Without a controller, the thesis's PI (table 5.6), and Parapose's cascade."""

_TEMPLATE = """
[experiment]
name = "{name}"
description = "thesis ch. 5 experiment on the emulators, controller {controller}"
[robot]
model = "{model}"
[controller]
use = "{controller}"
[trajectory]
thesis = "thesis-experiment"
duration_s = {duration_s!r}
[loop]
realtime = {realtime}
{wake_spin}[tracker]
kind = "serial"
device = "(the tracker emulator's pty)"
latency_ms = 35.0
rate_hz = 29.0
[safety]
max_missed_replies = {max_missed_replies}
"""

EMULATED_MAX_MISSED_REPLIES = 50
"""The emulated runs' ``[safety] max_missed_replies`` (50 ms without a reply), not the default 2: the robot
emulator is a process on the same CPUs as the runtime, and on a virtual machine a vCPU is taken away by
the host for milliseconds at a time (steal time); a robot's own controller is not. On the reference VM
the robot emulator's own tick timing showed a 15.5 ms stall while the runtime's longest was 5 ms (a 60 s
run, 0.2 % steal, 28 missed replies); with 20, 3 of 10 runs of 30 s in one sweep stopped. The fault
tests run with the default and check that a stopped robot stops the run within 2 ticks."""


def experiment_run_file(
    controller: str,
    duration_s: float = 20.0,
    *,
    model: str = "thesis",
    realtime: bool = True,
    wake_spin_us: float | None = None,
) -> RunFile:
    """The run file of the thesis's experiment with ``controller`` (tracker and actuators are the
    emulators', filled in by :func:`~parapose.run.emulated.run_on_emulators`); ``wake_spin_us`` None
    leaves ``[loop] wake_spin_us`` at the run file's default."""
    text = _TEMPLATE.format(
        name=controller,
        controller=controller,
        model=model,
        duration_s=float(duration_s),
        realtime="true" if realtime else "false",
        wake_spin="" if wake_spin_us is None else f"wake_spin_us = {float(wake_spin_us)!r}\n",
        max_missed_replies=EMULATED_MAX_MISSED_REPLIES,
    )
    return load_run_string(text, name=controller)


def tracker_to_command_latency(result: RunResult) -> dict[str, float | int | None]:
    """From a tracker sample's arrival to the end of the tick that used it (its command sent and
    answered), s: median, p99, max and the count, over the run's accepted samples (None without a
    clock for the log's ticks)."""
    log = read_run_log(result.log_path, strict=False)
    samples = log.tracker.select(log.tracker.accepted)
    if log.monotonic_ns is None or len(samples) == 0:
        return {"median_s": None, "p99_s": None, "max_s": None, "samples": 0}
    index = np.searchsorted(log.tick, samples.tick)
    known = (index < len(log)) & (log.tick[np.minimum(index, len(log) - 1)] == samples.tick)
    ticks = index[known]
    done_ns = log.monotonic_ns[ticks] + log.compute_ns[ticks]
    latency_s = (done_ns - samples.arrival_ns[known]) * 1e-9
    if latency_s.size == 0:
        return {"median_s": None, "p99_s": None, "max_s": None, "samples": 0}
    return {
        "median_s": float(np.median(latency_s)),
        "p99_s": float(np.percentile(latency_s, 99)),
        "max_s": float(latency_s.max()),
        "samples": int(latency_s.size),
    }


def cpu_times() -> tuple[int, ...] | None:
    """The machine's cumulative CPU times (Linux ``/proc/stat``: user, nice, system, idle, iowait, irq,
    softirq, steal, in clock ticks), or None elsewhere."""
    try:
        with open("/proc/stat", encoding="ascii") as stat:
            fields = stat.readline().split()
    except OSError:
        return None
    return tuple(int(value) for value in fields[1:9]) if fields[:1] == ["cpu"] and len(fields) >= 9 else None


def steal_percent(before: tuple[int, ...] | None, after: tuple[int, ...] | None) -> float | None:
    """The share of the CPU time the hypervisor gave to other machines between two :func:`cpu_times`, %
    (a virtual machine's *steal*: its vCPUs stopped; no priority inside the machine helps)."""
    if before is None or after is None:
        return None
    delta = [b - a for a, b in zip(before, after, strict=True)]
    total = sum(delta)
    return 100.0 * delta[7] / total if total > 0 else None


def compare_on_emulators(
    out_dir: str | os.PathLike[str],
    controllers: Sequence[str] = DEMO_CONTROLLERS,
    *,
    duration_s: float = 20.0,
    model: str = "thesis",
    realtime: bool = True,
    progress: Callable[[str], None] | None = None,
    tracker: Literal["pty", "udp", "natnet", "vrpn", "qtm"] = "pty",
    protocol: Literal["udp", "dynamixel"] = "udp",
) -> list[RunResult]:
    """One run per controller on fresh emulators (``tracker``: the tracker emulator's output, the
    robot's ``protocol``: :func:`~parapose.run.emulated.run_on_emulators`; with ``"qtm"`` at
    :data:`QTM_RATE_HZ` with :data:`QTM_LATENCY_S`), results in ``out_dir/<controller>/``."""
    results = []
    for index, controller in enumerate(controllers, start=1):
        run = experiment_run_file(controller, duration_s, model=model, realtime=realtime)
        if progress is not None:
            progress(f"[{index}/{len(controllers)}] {controller}: starting the emulators and the run")
        before = cpu_times()
        if tracker == "qtm":
            run = dataclasses.replace(run, tracker_rate_hz=QTM_RATE_HZ, tracker_latency_s=QTM_LATENCY_S)
        result = run_on_emulators(run, Path(out_dir) / controller, tracker=tracker, protocol=protocol)
        result.report["cpu_steal_percent"] = steal_percent(before, cpu_times())
        if progress is not None:
            stop = result.report["stop"]
            progress(
                f"[{index}/{len(controllers)}] {controller}: {stop['name']} at t = {stop['time_s']:.2f} s"
            )
        results.append(result)
    return results


def run_summary(result: RunResult) -> dict[str, Any]:
    """The JSON of one run of a comparison: what it did, its metrics and its loop timing."""
    report = result.report
    return {
        "controller": result.run.controller.name,
        "stop": report["stop"],
        "metrics": result.metrics,
        "timing": report["timing"],
        "sched_fifo": report["sched_fifo"],
        "memory_lock": report["memory_lock"],
        "wake_spin_s": result.run.wake_spin_s,
        "tracker": report["tracker"],
        "actuators": report["actuators"],
        "missed_replies": report["missed_replies"],
        "tracker_to_command": tracker_to_command_latency(result),
        "cpu_steal_percent": report.get("cpu_steal_percent"),
        "out_dir": os.fspath(result.out_dir),
    }
