"""Identification recorded on the emulated robot: the held-out RMS per actuator against the target.

Run ``python benches/bench_identify_record.py [--kind nonlinear|linear] [--joints 1,2,3,4,5,6]
[--together] [--driver udp|python] [--retries N] [--pop N] [--generations N] [--json PATH]``.

Starts a robot emulator (``parapose emulate robot``, its own process) whose six actuators are the
nominal ``--kind`` model spread 5 % (seed 11: the hidden truth), records the thesis's pulse, sine and
held-out validation (chirp + step) through the run file's UDP driver (or ``--driver python``:
``examples/python_actuator_driver.py``) at 1 kHz (:func:`parapose.identify.record.record_on_emulator`,
as ``parapose identify record RUN.toml`` does), identifies the model (``parapose identify KIND``, GA
``--pop`` × ``--generations`` then least squares) and prints, per actuator: the held-out RMS of the
fitted model, the hidden truth's own RMS on the same data (what the recording's timing leaves: the
floor no model beats), the target 0.15 deg, and the relative errors of the identifiable parameter
combinations; and the same identification of the synthetic path (``identify record --synthetic``,
0.05 deg potentiometer noise) beside it. The machine's load is printed: the emulator and the loop
are real-time processes, and on a shared machine their lateness is in the data. This is not a test.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from benchutil import machine
from parapose.identify.record import record_on_emulator
from parapose.run import load_run_string
from runfiles import thesis_run
from test_identify_record import EXAMPLE_DRIVER, SECTIONS, scenario_text, truth_rms_deg

TARGET_DEG = 0.15


def identify(kind: str, data: Path, out: Path, pop: int, generations: int) -> dict[str, Any]:
    command = [sys.executable, "-m", "parapose", "identify", kind, str(data), "--out", str(out)]
    command += [
        "--pop",
        str(pop),
        "--generations",
        str(generations),
        "--no-progress",
        "--no-figures",
        "--json",
    ]
    if kind == "linear":
        command.append("--polish")
    return json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)


def table(title: str, document: dict[str, Any], truth: dict[str, float] | None) -> list[dict[str, Any]]:
    rows = []
    print(f"\n{title}")
    print("actuator  held-out RMS (deg)  truth's own RMS (deg)  target (deg)  meets  worst combination error")
    errors = document.get("truth_relative_error") or {}
    for fit in document["actuators"]:
        label = fit["actuator"]
        rms = fit["errors"]["validation"]["rms_deg"]
        own = None if truth is None else truth[label]
        worst = max(errors.get(label, {}).values(), default=float("nan"))
        rows.append(
            {"actuator": label, "held_out_rms_deg": rms, "truth_rms_deg": own, "combination_error": worst}
        )
        own_text = "-" if own is None else f"{own:.4f}"
        meets = "yes" if rms <= TARGET_DEG else "no"
        print(f"{label:>8}  {rms:18.4f}  {own_text:>21}  {TARGET_DEG:12.2f}  {meets:>5}  {worst:.3f}")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kind", choices=["linear", "nonlinear"], default="nonlinear")
    parser.add_argument("--joints", default="1,2,3,4,5,6")
    parser.add_argument("--together", action="store_true")
    parser.add_argument("--driver", choices=["udp", "python"], default="udp")
    parser.add_argument("--retries", type=int, default=2)
    parser.add_argument("--pop", type=int, default=100)
    parser.add_argument("--generations", type=int, default=60)
    parser.add_argument("--json", metavar="PATH")
    args = parser.parse_args()
    info = machine()
    print(f"machine: {info['nproc']} CPUs, load {info['load_average_1_5_15']}")
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        where = tmp / "scenario.toml"
        where.write_text(scenario_text(args.kind, 11))
        run = load_run_string(thesis_run(1.0, name="bench", sections=SECTIONS), str(tmp))
        driver = f"{EXAMPLE_DRIVER}:UdpActuatorDriver" if args.driver == "python" else None
        started = time.monotonic()
        result = record_on_emulator(
            run,
            tmp / "data",
            where,
            joints=[int(j) for j in args.joints.split(",")],
            together=args.together,
            retries=args.retries,
            python_driver=driver,
            on_progress=print,
        )
        recorded_s = time.monotonic() - started
        robot = identify(args.kind, tmp / "data", tmp / "fit", args.pop, args.generations)
        truth = truth_rms_deg(tmp / "data", where, "validation")
        synthetic_record = [sys.executable, "-m", "parapose", "identify", "record", "--synthetic"]
        synthetic_record += ["--out", str(tmp / "syn"), "--model", args.kind, "--seed", "11"]
        subprocess.run(synthetic_record, check=True, capture_output=True)
        synthetic = identify(args.kind, tmp / "syn", tmp / "syn-fit", args.pop, args.generations)
        mode = "together" if args.together else "joint by joint"
        rows = table(
            f"recorded on the emulator ({args.driver} driver, {mode}, {recorded_s:.0f} s)", robot, truth
        )
        synthetic_rows = table("synthetic (the twin, 0.05 deg noise)", synthetic, None)
        load = info["load_average_1_5_15"]
        print(f"\nreplies interpolated per experiment: {result.interpolated}; load at the start {load}")
    if args.json:
        document = {
            "machine": info,
            "recorded": rows,
            "synthetic": synthetic_rows,
            "interpolated": result.interpolated,
        }
        Path(args.json).write_text(json.dumps(document, indent=2) + "\n")


if __name__ == "__main__":
    main()
