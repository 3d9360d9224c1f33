"""Fuzzing the run-log reader beyond what ``make test`` runs: ``read_run_log`` on damaged copies of logs
the runtime wrote, checked with the contract of ``tests/test_runlog_damage.py`` (``damaged_outcome``:
nothing raised but ``RunLogError`` ``not_mcap`` or, strict, an incomplete log's code with the readable
log; only ticks of the original, with its values; no problems listed only for the original, whole).
One strict read per input: its error carries what ``strict=False`` returns (``make test`` checks both).

Run ``python benches/fuzz_runlog.py [--cases N] [--seed-log small|chunked] [--jobs J] [--seed S]
[--json PATH]``:

- every byte offset of a 5-tick log (~17 kB) as a cut (``make test`` takes every 5th in its middle);
- N random damages (default 10⁶) of the seed log: the 5-tick log (``small``, default) or a 0.6 s,
  1 kHz log of several chunks (``chunked``, ~0.9 MB, ~100 times slower a read): 1–8 bytes flipped, a
  span of 1–199 bytes overwritten with random bytes, or both and a cut, anywhere in the file. The
  cases are split over J processes (default: every usable CPU), each with its own generator
  (``SeedSequence(S).spawn``), so a run is reproducible for a given S and J.

Prints the inputs per second, the counts per outcome (``not_mcap``, ``harmless``, and per code strict
reading raises: ``truncated_log``, ``corrupt_log``, ``no_stop``, ``bad_message``) and the contract
violations (the first few in full); exits 1 when there is any. Not a test: 10⁶ inputs take tens of
minutes (machine noise applies, the machine may be shared).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from benchutil import machine
from parapose.run.log import RunLog, read_run_log

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from test_runlog_damage import damaged_outcome, runtime_log

_SHOWN_VIOLATIONS = 5
"""Violations kept in full (the damage and the traceback) per process."""


def _scratch() -> str | None:
    """A RAM-backed folder for the damaged copies when there is one (``/dev/shm``), else the default."""
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None


def _every_cut(work: Path) -> Counter[str]:
    path = runtime_log(work / "small.mcap", 2, 100.0, 0.01)
    original = read_run_log(path)
    data = path.read_bytes()
    cut = work / "cut.mcap"
    cut.write_bytes(data)
    counts: Counter[str] = Counter()
    for size in range(len(data), -1, -1):
        os.truncate(cut, size)
        counts[damaged_outcome(cut, original)[1]] += 1
    return counts


def _damage(data: bytes, rng: np.random.Generator) -> bytes:
    """One random damage of ``data``: flips, an overwritten span, or both and a cut."""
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
    return bytes(damaged)


def _fuzz_part(job: tuple[bytes, RunLog, int, np.random.SeedSequence]) -> dict[str, Any]:
    """``cases`` random damages of ``data`` checked against ``original``: counts and violations."""
    data, original, cases, seed = job
    rng = np.random.default_rng(seed)
    counts: Counter[str] = Counter()
    violations: list[str] = []
    with tempfile.TemporaryDirectory(dir=_scratch()) as folder:
        path = Path(folder) / "damaged.mcap"
        for _ in range(cases):
            damaged = _damage(data, rng)
            path.write_bytes(damaged)
            try:
                counts[damaged_outcome(path, original)[1]] += 1
            except Exception:  # a contract violation: kept, the fuzzing goes on
                counts["violation"] += 1
                if len(violations) < _SHOWN_VIOLATIONS:
                    changed = [i for i, (a, b) in enumerate(zip(data, damaged, strict=False)) if a != b][:20]
                    violations.append(
                        f"length {len(damaged)} of {len(data)}, bytes changed at {changed}:\n"
                        + traceback.format_exc()
                    )
    return {"counts": counts, "violations": violations}


def _random_damages(work: Path, seed_log: str, cases: int, jobs: int, seed: int) -> dict[str, Any]:
    if seed_log == "small":
        path = runtime_log(work / "small.mcap", 2, 100.0, 0.01)
    else:
        path = runtime_log(work / "chunked.mcap", 501, 1000.0, 0.05)
    original = read_run_log(path)
    data = path.read_bytes()
    shares = [cases // jobs + (1 if i < cases % jobs else 0) for i in range(jobs)]
    parts = [
        (data, original, n, s) for n, s in zip(shares, np.random.SeedSequence(seed).spawn(jobs), strict=True)
    ]
    started = time.perf_counter()
    if jobs == 1:
        results = [_fuzz_part(parts[0])]
    else:
        with multiprocessing.get_context("fork").Pool(jobs) as pool:
            results = pool.map(_fuzz_part, parts)
    seconds = time.perf_counter() - started
    counts: Counter[str] = Counter()
    for result in results:
        counts.update(result["counts"])
    return {
        "seed_log": seed_log,
        "seed_log_bytes": len(data),
        "cases": cases,
        "jobs": jobs,
        "seconds": seconds,
        "inputs_per_s": cases / seconds,
        "outcomes": dict(sorted(counts.items())),
        "violations": counts["violation"],
        "violation_examples": [v for result in results for v in result["violations"]],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=1_000_000, help="random damages (10⁶)")
    parser.add_argument("--seed-log", choices=("small", "chunked"), default="small")
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    parser.add_argument("--jobs", type=int, default=usable, help=f"processes ({usable}: the usable CPUs)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-cuts", action="store_true", help="skip the every-cut pass")
    parser.add_argument("--json", metavar="PATH", help="write the figures as JSON")
    args = parser.parse_args()
    if args.cases < 0 or args.jobs < 1:
        parser.error("--cases must be >= 0 and --jobs >= 1")
    document: dict[str, Any] = {"machine": machine()}
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        if not args.no_cuts:
            started = time.perf_counter()
            cuts = _every_cut(work)
            cut_s = time.perf_counter() - started
            total = sum(cuts.values())
            document["every_cut"] = {"cuts": total, "outcomes": dict(sorted(cuts.items())), "seconds": cut_s}
            print(
                f"every cut of the 5-tick log: {total} cuts, {dict(sorted(cuts.items()))}, "
                f"{cut_s:.1f} s ({total / cut_s:.0f} inputs/s, 1 process)"
            )
        damages = _random_damages(work, args.seed_log, args.cases, args.jobs, args.seed)
    document["random_damages"] = damages
    print(
        f"random damages of the {damages['seed_log']} log ({damages['seed_log_bytes']} bytes): "
        f"{damages['cases']} inputs in {damages['seconds']:.0f} s with {damages['jobs']} processes = "
        f"{damages['inputs_per_s']:.0f} inputs/s ({1e6 / damages['inputs_per_s'] / 60:.1f} min per 10⁶)"
    )
    print(f"outcomes: {damages['outcomes']}")
    print(f"contract violations: {damages['violations']}")
    for example in damages["violation_examples"]:
        print(example)
    if args.json:
        Path(args.json).write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    if damages["violations"]:
        sys.exit(1)


if __name__ == "__main__":
    main()
