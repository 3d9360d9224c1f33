"""Fuzzing the run-log reader beyond what ``make test`` runs: ``read_run_log`` on damaged copies of logs
the runtime wrote, checked with the contract of ``tests/test_runlog_damage.py`` (``check_damaged``:
nothing raised but ``RunLogError`` ``not_mcap``; only ticks of the original, with its values; no
problems listed only for the original, whole).

Run ``python benches/fuzz_runlog.py [--cases N] [--seed S] [--json PATH]``:

- every byte offset of a 5-tick log (~17 kB) as a cut (``make test`` takes every 5th in its middle);
- N random damages of a 0.6 s, 1 kHz log (several chunks): 1–8 bytes flipped, a span overwritten
  with random bytes, or both and a cut, anywhere in the file.

Prints the counts per outcome (not_mcap, problems listed, harmless) and the reads per second. Not a
test: it takes minutes (machine noise applies, the machine may be shared).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _benchutil import machine
from parapose.runlog import read_run_log

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from test_runlog_damage import check_damaged, runtime_log


def _every_cut(work: Path) -> dict[str, int]:
    path = runtime_log(work / "small.mcap", 2, 100.0, 0.01)
    original = read_run_log(path)
    data = path.read_bytes()
    cut = work / "cut.mcap"
    cut.write_bytes(data)
    counts = {"cuts": 0, "not_mcap": 0, "with_problems": 0}
    for size in range(len(data), -1, -1):
        os.truncate(cut, size)
        log = check_damaged(cut, original)
        counts["cuts"] += 1
        if log is None:
            counts["not_mcap"] += 1
        elif log.problems:
            counts["with_problems"] += 1
    return counts


def _random_damages(work: Path, cases: int, seed: int) -> dict[str, int]:
    path = runtime_log(work / "chunked.mcap", 501, 1000.0, 0.05)
    original = read_run_log(path)
    data = path.read_bytes()
    rng = np.random.default_rng(seed)
    damaged_path = work / "damaged.mcap"
    counts = {"cases": 0, "not_mcap": 0, "with_problems": 0, "harmless": 0}
    for _ in range(cases):
        damaged = bytearray(data)
        kind = rng.integers(3)
        if kind in (0, 2):
            for at in rng.integers(0, len(data), int(rng.integers(1, 9))):
                damaged[at] ^= int(rng.integers(1, 256))
        if kind in (1, 2):
            at = int(rng.integers(0, len(data)))
            span = min(int(rng.integers(1, 200)), len(data) - at)
            damaged[at : at + span] = rng.integers(0, 256, span, dtype=np.uint8).tobytes()
        if kind == 2:
            damaged = damaged[: int(rng.integers(0, len(data) + 1))]
        damaged_path.write_bytes(bytes(damaged))
        log = check_damaged(damaged_path, original)
        counts["cases"] += 1
        if log is None:
            counts["not_mcap"] += 1
        elif log.problems:
            counts["with_problems"] += 1
        else:
            counts["harmless"] += 1
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=2000, help="random damages of the 1 kHz log (2000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="PATH", help="write the counts as JSON")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        started = time.perf_counter()
        cuts = _every_cut(work)
        cut_s = time.perf_counter() - started
        started = time.perf_counter()
        damages = _random_damages(work, args.cases, args.seed)
        damage_s = time.perf_counter() - started
    document = {
        "machine": machine(),
        "every_cut": {**cuts, "seconds": cut_s},
        "random_damages": {**damages, "seconds": damage_s},
    }
    print(f"every cut of the 5-tick log: {cuts} in {cut_s:.0f} s ({cuts['cuts'] / cut_s:.0f} reads/s)")
    print(f"random damages of the 1 kHz log: {damages} in {damage_s:.0f} s")
    print("the reader's contract held on every one (check_damaged)")
    if args.json:
        Path(args.json).write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
