"""The NatNet driver's throughput: frames lost by the runtime's reader at Motive's rates.

A NatNet emulator (``parapose.emulate.natnet``) in a separate process answers the handshake and
streams its two-body NatNet 4.1 frame (pre-encoded, busy-waiting to each period) over loopback
unicast at each rate for --seconds; the runtime's NatNet driver (the probe: the same connection,
reader and decoder a run uses) counts what it received. A frame is lost when its number is skipped
(``frame_gaps``); the physical limit beside it is Motive's own rate (OptiTrack Prime cameras: 360 Hz
at full resolution, up to 1000 Hz windowed). Also the arrival interval's jitter as the reader saw it.

    python benches/bench_tracker_natnet.py [--seconds 3] [--rates 120 360 1000]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import socket
import struct
import time

import numpy as np

from benchutil import machine
from parapose.emulate.natnet import NatNetServer, frame_of_data
from parapose.run.probe import probe_tracker


def _serve(port: int, rate_hz: float, seconds: float, ready: multiprocessing.synchronize.Event) -> None:
    """Answer the handshake with the emulator, then stream one pre-encoded frame (its number patched)
    to the client at ``rate_hz``: the sender's own cost stays far below the period."""
    server = NatNetServer(command_port=port)
    ready.set()
    bodies = server.bodies(np.array([0.0, 0.0, 0.1185, 0.0, 0.0, 0.1]), tracked=True)
    packet = bytearray(frame_of_data((4, 1), 0, bodies, 0.0, 0, 0))
    period_ns = round(1e9 / rate_hz)
    deadline = time.monotonic() + 10.0
    while not server.clients and time.monotonic() < deadline:
        server.poll()
        time.sleep(1e-3)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
        number, next_ns = 0, time.monotonic_ns()
        end = next_ns + round((seconds + 1.0) * 1e9)
        while next_ns < end and server.clients:
            server.poll()
            while time.monotonic_ns() < next_ns:
                pass
            number += 1
            struct.pack_into("<i", packet, 4, number)
            for client in server.clients:
                out.sendto(packet, client)
            next_ns += period_ns
    server.close()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--rates", type=float, nargs="+", default=[120.0, 360.0, 1000.0])
    args = parser.parse_args()
    rows = []
    for rate in args.rates:
        port = _free_port()
        ready = multiprocessing.Event()
        process = multiprocessing.Process(target=_serve, args=(port, rate, args.seconds, ready))
        process.start()
        ready.wait(10)
        report = probe_tracker(
            {"kind": "natnet", "address": f"127.0.0.1:{port}", "local": "127.0.0.1:0"}, args.seconds
        )
        process.join()
        platform = report.bodies[0]
        rows.append(
            {
                "rate_hz": rate,
                "frames": report.frames,
                "frame_gaps": report.frame_gaps,
                "refused": report.refused,
                "lost_percent": 100.0 * report.frame_gaps / max(1, report.frames + report.frame_gaps),
                "received_rate_hz": platform.rate_hz,
                "interval_jitter_us": platform.interval_jitter_s * 1e6,
            }
        )
        print(
            f"{rate:7.0f} Hz: {report.frames} frames, {report.frame_gaps} lost "
            f"({rows[-1]['lost_percent']:.3f} %), received at {platform.rate_hz:.1f} Hz, "
            f"interval jitter {platform.interval_jitter_s * 1e6:.0f} us"
        )
    print(json.dumps({"natnet_rates": rows, "machine": machine()}, indent=1))


if __name__ == "__main__":
    main()
