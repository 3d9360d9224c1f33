"""Cost of reading a run log: ``read_run_log`` against the ``mcap`` package's own record iteration.

Run ``python benches/bench_runlog.py [--ticks N] [--repeats R] [--log PATH] [--json PATH]``. Writes a
synthetic log of N ticks at 1 kHz with a 29 Hz tracker (``tests/runlog_synth.py``, the runtime's
topics and fields), or reads ``--log`` (e.g. the rt_sim example's), and times by medians:

- ``mcap``: iterating every record with ``mcap.stream_reader.StreamReader`` (CRC checked), the floor;
- ``read_run_log``: that plus JSON decoding, the per-tick join and the quaternion → angles.

Prints both medians, the ratio, the time per tick and what that makes for a long run's log (10 min
at 1 kHz: 600 000 ticks, ~0.85 GB as the runtime writes it). ``--log`` with a runtime log (e.g. one
minute at 1 kHz written by ``tests/test_runlog_damage.py``'s ``runtime_log``) measures the runtime's
own message sizes (its JSON numbers are longer than the synthetic ones). Machine noise applies (the
machine may be shared). This is not a test.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from benchutil import machine, median_seconds
from parapose.run.log import read_run_log

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from runlog_synth import moving_run, write_log


def _synthetic(path: Path, ticks: int) -> None:
    run = moving_run(n=ticks)
    read = np.arange(10, ticks, 34)
    run.tracker_tick = read
    run.tracker_arrival_ns = run.monotonic_ns[read] - 100_000
    run.tracker_capture_ns = [None] * read.size
    run.tracker_accepted = [True] * read.size
    run.tracker_pose = run.pose_setpoint[read]
    write_log(path, run)


def _iterate(path: Path) -> int:
    from mcap.stream_reader import StreamReader

    with path.open("rb") as stream:
        return sum(1 for _ in StreamReader(stream, validate_crcs=True).records)


def measure(path: Path, repeats: int) -> dict[str, Any]:
    """Median seconds of both readers on ``path``."""
    records = _iterate(path)
    floor, _ = median_seconds(lambda: _iterate(path), repeats)
    full, _ = median_seconds(lambda: read_run_log(path, strict=False), repeats)
    ticks = len(read_run_log(path, strict=False))
    return {
        "log": str(path),
        "records": records,
        "ticks": ticks,
        "mcap_iterate_s": floor,
        "read_run_log_s": full,
        "ratio": full / floor,
        "read_run_log_us_per_tick": full / ticks * 1e6,
        "log_bytes": path.stat().st_size,
        "read_run_log_mb_per_s": path.stat().st_size / full / 1e6,
        "ten_minutes_at_1khz_s": full / ticks * 600_000,
        "machine": machine(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--ticks", type=int, default=5000, help="ticks of the synthetic log (5000)")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per reader (5)")
    parser.add_argument("--log", type=Path, help="read this .mcap instead of a synthetic one")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = args.log
        if path is None:
            path = Path(folder) / "bench.mcap"
            _synthetic(path, args.ticks)
        result = measure(path, args.repeats)
    print(
        f"{result['ticks']} ticks, {result['records']} records: "
        f"mcap iterate {result['mcap_iterate_s']:.3f} s, "
        f"read_run_log {result['read_run_log_s']:.3f} s (x{result['ratio']:.2f}), "
        f"{result['read_run_log_us_per_tick']:.0f} us/tick, {result['read_run_log_mb_per_s']:.1f} MB/s; "
        f"a 10 min log at 1 kHz: {result['ten_minutes_at_1khz_s']:.0f} s"
    )
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
