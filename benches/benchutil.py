"""What the side-by-side benches share: timing by medians and a description of the machine."""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy

import parapose


def median_seconds(work: Callable[[], Any], repeats: int) -> tuple[float, float]:
    """``(median, min)`` wall time of ``work()`` over ``repeats`` runs after one warm-up run."""
    work()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def machine() -> dict[str, Any]:
    """Versions, CPUs, load and BLAS of this run, to print beside the figures."""
    info: dict[str, Any] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "nproc": os.cpu_count(),
        "usable_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "parapose": parapose.__version__,
        "rayon_num_threads": os.environ.get("RAYON_NUM_THREADS"),
        "load_average_1_5_15": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            models = [line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name")]
        info["cpu"] = models[0] if models else None
    except OSError:
        info["cpu"] = None
    try:
        import threadpoolctl  # type: ignore[import-not-found]

        info["blas"] = [
            {k: pool.get(k) for k in ("internal_api", "version", "num_threads", "threading_layer")}
            for pool in threadpoolctl.threadpool_info()
            if pool.get("user_api") == "blas"
        ]
    except ImportError:
        info["blas"] = "skipped (threadpoolctl not installed)"
    return info


def print_machine(title: str, quick: bool, *, cpu: bool = False, scipy: bool = False) -> dict[str, Any]:
    """Print a bench's heading (``title``, `` (--quick)`` when ``quick``) and the :func:`machine` it
    runs on: CPUs and platform, versions, load average; with ``cpu`` the CPU model and the BLAS too,
    with ``scipy`` SciPy's version. Returns the :func:`machine` description, for the JSON."""
    info = machine()
    print(title + (" (--quick)" if quick else ""))
    model = f"{info['cpu']}, " if cpu else ""
    print(f"machine: {model}nproc {info['nproc']} (usable {info['usable_cpus']}), {info['platform']}")
    versions = f"numpy {info['numpy']}, " + (f"scipy {info['scipy']}, " if scipy else "")
    print(f"python {info['python']}, {versions}parapose {info['parapose']}")
    if cpu:
        print(f"numpy BLAS: {info['blas']}")
    print(f"load average at start (1, 5, 15 min): {info['load_average_1_5_15']}")
    return info


def clock_hz() -> float:
    """The CPU clock from ``/proc/cpuinfo`` (the first ``cpu MHz``), Hz; 3 GHz when it does not say."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("cpu MHz"):
                    return float(line.split(":", 1)[1]) * 1e6
    except (OSError, ValueError):
        pass
    return 3e9
