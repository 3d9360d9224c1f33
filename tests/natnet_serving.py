"""A NatNet emulator served from a thread, for the NatNet tests (loopback, any free port)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np

from parapose.emulate.natnet import NatNetServer


@contextmanager
def serving(
    pose: Sequence[float],
    frame_transform: Sequence[float],
    version: tuple[int, int] = (4, 1),
    untracked_every: int = 0,
    period_s: float = 0.004,
) -> Iterator[NatNetServer]:
    """A server of ``version`` streaming the platform at ``pose`` every ``period_s``, untracked one
    frame in ``untracked_every`` (0: never), until the block ends."""
    server = NatNetServer(command_port=0, version=version, frame_transform=frame_transform)
    stop = threading.Event()
    platform = np.asarray(pose, dtype=float)

    def serve() -> None:
        frame = 0
        while not stop.is_set():
            server.poll()
            frame += 1
            server.send(
                time.monotonic_ns(), platform, tracked=not untracked_every or frame % untracked_every != 0
            )
            time.sleep(period_s)

    thread = threading.Thread(target=serve)
    thread.start()
    try:
        yield server
    finally:
        stop.set()
        thread.join()
        server.close()
