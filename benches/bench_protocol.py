"""Side-by-side codec benchmark: parapose's wire-format decoders against what a Python user would write.

Run ``python benches/bench_protocol.py [--quick] [--json PATH]``. Everything runs in one process:

1. ASCII tracker frames: a stream of 2000 frames (random poses of the default bounds), clean and
   with every 20th frame truncated to 40 bytes, decoded by ``parapose.protocol.CtrackDecoder.feed``
   in 4 KiB chunks, and by the decoder a Python user would write from docs/design.md §8: a regular
   expression for the header and six 10-character lines, ``float()`` per field, mm → m, the
   bounds check (it handles one buffer, not a stream split across reads). Both must find the same
   frames; the figure is ns per frame.
2. Pose datagrams: ``PoseDatagram.decode`` (and the bare ``_core.decode_pose_datagram``) against
   ``struct.unpack`` + ``zlib.crc32`` + the checks, per datagram.

Figures are medians of repeated runs (after a warm-up) of wall time; machine noise applies (the
machine may be shared). The Rust codecs alone are timed by ``cargo bench --bench protocol``. This is
not a test.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import struct
import zlib
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from benchutil import median_seconds, print_machine
from parapose import _core  # noqa: PLC2701 - the extension itself
from parapose.protocol import CtrackDecoder, CtrackEncoder, PoseBounds, PoseDatagram

FRAMES = 2000
TRUNCATE_EVERY = 20
CHUNK_BYTES = 4096
DATAGRAMS = 2000
_FRAME_RE = re.compile(rb"0000000000\n((?:[ +\-0-9.]{10}\n){6})")
_POSE_DATAGRAM = struct.Struct("<4sBBHQQ6dI")


def python_ctrack_decode(buffer: bytes, bounds: PoseBounds) -> list[list[float]]:
    """The ASCII decoder a Python user would write: a regex, ``float()``, the bounds."""
    poses = []
    limit = bounds.max_abs_angle_rad
    for match in _FRAME_RE.finditer(buffer):
        fields = match.group(1).split(b"\n")[:6]
        try:
            values = [float(field) for field in fields]
        except ValueError:
            continue
        pose = [v / 1000.0 for v in values[:3]] + values[3:]
        low, high = bounds.position_min_m, bounds.position_max_m
        inside = all(lo <= v <= hi for lo, v, hi in zip(low, pose[:3], high, strict=True))
        if inside and all(abs(a) <= limit for a in pose[3:]) and all(map(math.isfinite, pose)):
            poses.append(pose)
    return poses


def python_pose_datagram_decode(data: bytes) -> tuple[int, int, int, tuple[float, ...]]:
    """The pose datagram decoder a Python user would write from the table."""
    if len(data) != _POSE_DATAGRAM.size:
        raise ValueError("wrong length")
    magic, version, status, length, sequence, capture, *rest = _POSE_DATAGRAM.unpack(data)
    pose, crc = tuple(rest[:6]), rest[6]
    if magic != b"PPTK" or version != 1 or length != 76 or status > 2:
        raise ValueError("bad header")
    if zlib.crc32(data[:-4]) != crc:
        raise ValueError("crc mismatch")
    if not all(map(math.isfinite, pose)):
        raise ValueError("non-finite")
    return sequence, capture, status, pose


def parapose_ctrack_decode(stream: bytes) -> int:
    decoder = CtrackDecoder()
    count = 0
    for start in range(0, len(stream), CHUNK_BYTES):
        count += len(decoder.feed(stream[start : start + CHUNK_BYTES]))
    return count


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results as JSON")
    args = parser.parse_args(argv)
    repeats = 5 if args.quick else 15

    info = print_machine("parapose wire-format codec benchmark", args.quick)
    print("Figures are medians of repeated runs (after a warm-up) of wall time; machine noise applies.\n")

    rng = np.random.default_rng(5)
    poses = np.column_stack([rng.uniform(-5, 5, (FRAMES, 3)), rng.uniform(-math.pi, math.pi, (FRAMES, 3))])
    encoder = CtrackEncoder()
    frames = [encoder.encode(pose) for pose in poses]
    clean = b"".join(frames)
    garbled = b"".join(f[:40] if i % TRUNCATE_EVERY == 0 else f for i, f in enumerate(frames))
    bounds = PoseBounds()
    results: dict[str, Any] = {"machine": info, "ctrack": {}, "pose_datagram": {}}

    for name, stream in (("clean", clean), ("garbled", garbled)):
        expected = len(CtrackDecoder().feed(stream))
        found = len(python_ctrack_decode(stream, bounds))
        assert found == expected, (name, found, expected)
        ours = median_seconds(partial(parapose_ctrack_decode, stream), repeats)[0] / expected
        theirs = median_seconds(partial(python_ctrack_decode, stream, bounds), repeats)[0] / expected
        results["ctrack"][name] = {"frames": expected, "parapose_ns": ours * 1e9, "python_ns": theirs * 1e9}
        print(
            f"ASCII frames, {name:7s} ({expected} frames): parapose {ours * 1e9:7.0f} ns/frame, "
            f"Python regex {theirs * 1e9:7.0f} ns/frame, ratio {theirs / ours:.1f}x"
        )

    datagrams = [PoseDatagram(i, 1000 * i, pose).encode() for i, pose in enumerate(poses[:DATAGRAMS])]
    for data in datagrams[:5]:
        pose = python_pose_datagram_decode(data)[3]
        assert list(pose) == PoseDatagram.decode(data).pose.tolist()
    core_bounds = bounds._to_core()
    timings = {
        "parapose PoseDatagram.decode": lambda: [PoseDatagram.decode(d) for d in datagrams],
        "parapose _core.decode_pose_datagram": lambda: [
            _core.decode_pose_datagram(d, core_bounds) for d in datagrams
        ],
        "Python struct + zlib.crc32": lambda: [python_pose_datagram_decode(d) for d in datagrams],
    }
    per_datagram = {name: median_seconds(work, repeats)[0] / DATAGRAMS for name, work in timings.items()}
    python_ns = per_datagram["Python struct + zlib.crc32"] * 1e9
    for name, seconds in per_datagram.items():
        results["pose_datagram"][name] = seconds * 1e9
        print(
            f"pose datagram, {name:36s} {seconds * 1e9:7.0f} ns/datagram ({python_ns / (seconds * 1e9):.2f}x)"
        )
    print("(ratios: the Python code's time over each; > 1 means parapose is faster)")

    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
