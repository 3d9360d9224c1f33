"""What a Python actuator driver costs in loop timing, against the built-in UDP driver.

Run ``python benches/bench_actuator_driver.py [--duration S] [--repeats N] [--quick] [--json PATH]``.
Starts the two emulator processes once (:class:`~parapose.emulate.session.EmulatorSession`: the robot
emulator, ``thesis-experiment``'s as-built plant at 1 kHz, and the UDP tracker emulator), then runs the
same experiment through ``run_experiment`` — as ``parapose run`` does: the move to the start, the
trajectory (``thesis-experiment``, ``--duration`` s, default 5), 1 kHz, setpoint mode, the loop's
``realtime`` left at the run file's default (asked for; a refusal is not fatal and is printed), the log
staged in RAM — once with ``[actuators] kind = "udp"`` (the runtime's Rust driver) and once with
``kind = "python"`` naming ``examples/python_actuator_driver.py:UdpActuatorDriver``, which speaks the
same protocol to the same emulator from Python. The two alternate, ``--repeats`` times (default 3).

From each run's report: the per-tick compute time (wake-up to the end of the tick's work, the exchange
with the robot included) p50 and p99, the period error ``|Δwake − T|`` p99 and max, overruns, skipped
deadlines and missed replies (``safety.max_missed_replies`` is raised to ``--max-missed-replies``, so
that on a loaded machine both drivers still run the whole experiment). Printed: the median of each
over the repeats per driver, and the ratio Python / built-in of the medians; and, in this process,
what one command encode and one state decode cost through :mod:`parapose.protocol` (the example
driver's codecs) and through the bare ``_core`` functions under them, and the example driver's
``exchange`` round trip called from the main thread (no loop thread, no GIL hand-over). The machine
may be shared with other work (the load average is in the JSON): the ratios are the figures to read,
not the absolute times. This is not a test.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from benchutil import machine, median_seconds
from parapose import _core  # noqa: PLC2701 - the extension itself
from parapose.emulate.session import EmulatorSession, SessionSettings
from parapose.protocol import ActuatorCommand, ActuatorState
from parapose.run import DriverSpec, RunError, load_driver, load_run_string, run_experiment
from runfiles import thesis_run

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "python_actuator_driver.py"

SECTIONS = """
[tracker]
kind = "udp"
bind = "{tracker_bind}"
[safety]
max_missed_replies = {max_missed_replies}
[actuators]
{actuators}
"""
"""What the bench's run adds to the thesis experiment (``tests/runfiles.thesis_run``)."""

DRIVERS = ("built-in", "python")

# (key in the figures, how to read it from a report, label, scale to print, unit)
METRICS: tuple[tuple[str, Any, str, float, str], ...] = (
    ("compute_p50_s", lambda r: r["timing"]["compute"]["p50_s"], "compute p50", 1e6, "us"),
    ("compute_p99_s", lambda r: r["timing"]["compute"]["p99_s"], "compute p99", 1e6, "us"),
    ("period_error_p99_s", lambda r: r["timing"]["period_error"]["p99_s"], "period error p99", 1e6, "us"),
    ("period_error_max_s", lambda r: r["timing"]["period_error"]["max_s"], "period error max", 1e6, "us"),
    ("overruns", lambda r: r["timing"]["overruns"], "overruns", 1.0, ""),
    ("skipped_deadlines", lambda r: r["timing"]["skipped_deadlines"], "skipped deadlines", 1.0, ""),
    ("missed_replies", lambda r: r["missed_replies"], "missed replies", 1.0, ""),
)


def run_text(driver: str, duration_s: float, session: EmulatorSession, max_missed_replies: int) -> str:
    """The run file of one run: ``driver`` is ``"built-in"`` or ``"python"``."""
    robot = session.robot_address
    if driver == "built-in":
        actuators = f'kind = "udp"\nrobot = "{robot}"\nbind = "127.0.0.1:0"'
    else:
        actuators = (
            f'kind = "python"\ndriver = "{EXAMPLE}:UdpActuatorDriver"\n'
            f'[actuators.options]\nrobot = "{robot}"\nbind = "127.0.0.1:0"'
        )
    sections = SECTIONS.format(
        tracker_bind=session.tracker_driver()["bind"],
        max_missed_replies=max_missed_replies,
        actuators=actuators,
    )
    return thesis_run(duration_s, name="bench-actuator-driver", sections=sections)


_ATTEMPTS = 3
"""Runs refused before motion (``no_initial_state``: the runtime's own first state query waits only the
exchange timeout, once) are tried again, this many times in all."""


def one_run(
    driver: str, duration_s: float, session: EmulatorSession, out: Path, max_missed: int
) -> dict[str, Any]:
    """The figures of one run's report (and how it ended, and how many attempts were refused)."""
    run = load_run_string(run_text(driver, duration_s, session, max_missed))
    for attempt in range(_ATTEMPTS):
        try:
            result = run_experiment(run, out / f"attempt-{attempt}", figures=False)
            break
        # _core.RunError: the runtime's refusal comes out of the run handle's wait() unconverted.
        except (RunError, _core.RunError) as error:
            code = getattr(error, "code", None) or error.args[0]
            if code != "no_initial_state" or attempt + 1 == _ATTEMPTS:
                raise
            print(f"  refused before motion ({code}); again", flush=True)
    report = result.report
    result.log_path.unlink(missing_ok=True)  # tmpfs/disk space: only the report is wanted
    figures: dict[str, Any] = {key: float(read(report)) for key, read, *_ in METRICS}
    figures.update(
        stop=report["stop"]["name"],
        ticks=report["timing"]["ticks"],
        refused_attempts=attempt,
        sched_fifo=report["sched_fifo"],
        memory_lock=report["memory_lock"],
    )
    return figures


def codec_cost_s(repeats: int = 5, calls: int = 2000) -> dict[str, float]:
    """Median time of one command encode + one state decode, s: :mod:`parapose.protocol`'s classes (what
    the example driver calls) and the bare ``_core`` functions under them."""
    values, state = [0.01] * 6, ActuatorState(7, np.zeros(6)).encode()

    def public() -> None:
        for _ in range(calls):
            ActuatorCommand(7, values, "setpoint").encode()
            ActuatorState.decode(state)

    def bare() -> None:
        for _ in range(calls):
            _core.encode_actuator_command(7, 1, values)
            _core.decode_actuator_state(state)

    return {
        "parapose_protocol_s": median_seconds(public, repeats)[0] / calls,
        "core_functions_s": median_seconds(bare, repeats)[0] / calls,
    }


def direct_exchange_s(session: EmulatorSession, calls: int = 2000) -> float:
    """Median round trip of the example driver's ``exchange`` called from this (the main) thread against
    the emulator, s: the driver's own cost and the emulator's reply, without the loop thread's taking of
    the GIL. The robot is held where it is (setpoint mode, its own angles)."""
    options = {"robot": session.robot_address, "bind": "127.0.0.1:0"}
    driver = load_driver(DriverSpec("python", {"driver": f"{EXAMPLE}:UdpActuatorDriver", "options": options}))
    try:
        state = driver.read_state(1.0)
        if state is None:
            raise RuntimeError("the robot emulator does not answer")
        hold = [float(angle) for angle in state[0]]
        times = np.empty(calls)
        for k in range(calls):
            start = time.perf_counter()
            driver.exchange(k + 1, "setpoint", hold, 0.1)
            times[k] = time.perf_counter() - start
            time.sleep(0.0005)  # about the loop's pace
    finally:
        driver.close()
    return float(np.median(times))


def measure(duration_s: float, repeats: int, max_missed: int, progress: bool = True) -> dict[str, Any]:
    """Alternating runs of the two drivers against one emulator session; medians and ratios."""
    runs: dict[str, list[dict[str, Any]]] = {driver: [] for driver in DRIVERS}
    with EmulatorSession(SessionSettings(tracker="udp")) as session, tempfile.TemporaryDirectory() as tmp:
        direct_s = direct_exchange_s(session)
        for repeat in range(repeats):
            order = DRIVERS if repeat % 2 == 0 else DRIVERS[::-1]  # neither always first
            for driver in order:
                if progress:
                    print(f"repeat {repeat + 1}/{repeats}: {driver} driver ...", flush=True)
                figures = one_run(driver, duration_s, session, Path(tmp) / f"{driver}-{repeat}", max_missed)
                if figures["stop"] != "finished":
                    print(f"  the run stopped: {figures['stop']} (its timing is still counted)", flush=True)
                runs[driver].append(figures)
    medians = {
        driver: {key: statistics.median(run[key] for run in runs[driver]) for key, *_ in METRICS}
        for driver in DRIVERS
    }
    ratios = {
        key: (medians["python"][key] / medians["built-in"][key] if medians["built-in"][key] > 0 else None)
        for key, *_ in METRICS
    }
    return {
        "duration_s": duration_s,
        "repeats": repeats,
        "max_missed_replies": max_missed,
        "runs": runs,
        "medians": medians,
        "ratio_python_to_builtin": ratios,
        "codec_per_exchange": codec_cost_s(),
        "direct_exchange_s": direct_s,
    }


def table(result: dict[str, Any]) -> str:
    """The medians and the ratios, one row per figure."""
    lines = [
        f"{'median over ' + str(result['repeats']) + ' runs':<24}{'built-in':>12}{'python':>12}{'ratio':>9}"
    ]
    for key, _, label, scale, unit in METRICS:
        builtin, python = (result["medians"][driver][key] * scale for driver in DRIVERS)
        ratio = result["ratio_python_to_builtin"][key]
        name = f"{label} ({unit})" if unit else label
        ratio_text = "-" if ratio is None else f"{ratio:.2f}"
        lines.append(f"{name:<24}{builtin:>12.1f}{python:>12.1f}{ratio_text:>9}")
    first = result["runs"]["built-in"][0]
    stops = {driver: [run["stop"] for run in result["runs"][driver]] for driver in DRIVERS}
    refused = {driver: sum(run["refused_attempts"] for run in result["runs"][driver]) for driver in DRIVERS}
    lines.append(f"SCHED_FIFO {first['sched_fifo']}, mlockall {first['memory_lock']}; stops {stops}")
    lines.append(f"runs refused before motion and run again (no_initial_state): {refused}")
    codec = result["codec_per_exchange"]
    lines.append(
        "one command encode + one state decode: parapose.protocol "
        f"{codec['parapose_protocol_s'] * 1e6:.1f} us, "
        f"the bare _core functions {codec['core_functions_s'] * 1e6:.1f} us; the example driver's exchange "
        "called from the main thread (round trip to the emulator): "
        f"{result['direct_exchange_s'] * 1e6:.1f} us"
    )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--duration", type=float, default=5.0, help="trajectory duration, s (default 5)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per driver (default 3)")
    parser.add_argument(
        "--max-missed-replies",
        type=int,
        default=100,
        help="the run file's safety.max_missed_replies (default 100, not the run file's 2: on a loaded "
        "machine a run should still run its whole length, so that both drivers are timed over the same work; "
        "the missed replies are counted in the table)",
    )
    parser.add_argument("--quick", action="store_true", help="1 s trajectory, 1 repeat (a smoke run)")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    duration_s, repeats = (1.0, 1) if args.quick else (args.duration, args.repeats)
    if repeats < 1 or duration_s <= 0 or args.max_missed_replies < 1:
        parser.error("--repeats and --max-missed-replies must be >= 1 and --duration > 0")
    result = measure(duration_s, repeats, args.max_missed_replies)
    print(f"thesis-experiment, {duration_s:g} s at 1 kHz (plus the move to the start), setpoint mode")
    print(table(result))
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), **result}, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
