"""The tracker emulator through real I/O: UDP side channel in, a pseudo-terminal or UDP out."""

from __future__ import annotations

import json
import os
import socket
import threading
import time

import numpy as np
import pytest

from parapose.cli.main import main
from parapose.emulate import TrackerEmulator, TrackerEmulatorConfig
from parapose.errors import InvalidInputError
from parapose.protocol import CtrackDecoder, PoseDatagram

HOME = np.array([0.0, 0.0, 0.1985, 0.0, 0.0, 0.0])


def _feed(address: tuple[str, int], stop: threading.Event, sent: list[np.ndarray]) -> None:
    """Send a moving true pose about every millisecond until ``stop``."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
        sequence = 0
        while not stop.is_set():
            pose = HOME + np.array([1e-3 * sequence, 0, 0, 0, 0, 0])
            out.sendto(PoseDatagram(sequence, time.monotonic_ns(), pose).encode(), address)
            sent.append(pose)
            sequence += 1
            time.sleep(1e-3)


def test_ascii_frames_on_a_pty_carry_the_true_pose_at_the_rate() -> None:
    config = TrackerEmulatorConfig(rate_hz=50.0, latency_s=0.02, position_sigma_m=0.0, angle_sigma_rad=0.0)
    with TrackerEmulator(config) as emulator:
        assert emulator.device is not None and emulator.device.startswith("/dev/")
        reader = os.open(emulator.device, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
        stop = threading.Event()
        sent: list[np.ndarray] = []
        feeder = threading.Thread(target=_feed, args=(emulator.source_address, stop, sent))
        feeder.start()
        try:
            emulator.run(0.6)
        finally:
            stop.set()
            feeder.join()
        decoder = CtrackDecoder()
        frames = []
        while True:
            try:
                chunk = os.read(reader, 4096)
            except BlockingIOError:
                break
            if not chunk:
                break
            frames += decoder.feed(chunk)
        os.close(reader)
    assert emulator.stats.emitted == len(frames) >= 15, (emulator.stats, len(frames))
    assert decoder.stats.rejected_frames == 0 and decoder.stats.dropped_bytes == 0
    true_x = np.array([pose[0] for pose in sent])
    for frame in frames:  # each frame is a pose that was sent, to the wire's 0.1 µm
        assert np.min(np.abs(true_x - frame[0])) < 1e-7
        np.testing.assert_allclose(frame[1:], HOME[1:], atol=1e-7)


def test_pose_datagrams_over_udp_with_dropouts_and_noise() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.bind(("127.0.0.1", 0))
        receiver.settimeout(0.05)
        config = TrackerEmulatorConfig(
            output="udp", udp_target=receiver.getsockname(), rate_hz=100.0, dropout=0.5, seed=4
        )
        with TrackerEmulator(config) as emulator:
            stop = threading.Event()
            feeder = threading.Thread(target=_feed, args=(emulator.source_address, stop, []))
            feeder.start()
            try:
                emulator.run(0.5)
            finally:
                stop.set()
                feeder.join()
        received = []
        while True:
            try:
                received.append(PoseDatagram.decode(receiver.recv(512)))
            except TimeoutError:
                break
    stats = emulator.stats
    assert stats.dropped > 0 and stats.emitted > 0
    assert stats.emitted + stats.dropped <= stats.captured
    assert len(received) == stats.emitted
    assert [d.sequence for d in received] == list(range(len(received)))
    spread = np.std([d.pose[1] for d in received])
    assert 1e-6 < spread < 1e-4, spread  # σ = 0.03 mm of noise on y, which the true pose keeps at 0


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"output": "udp"}, "needs a target"),
        ({"rate_hz": 0.0}, "rate"),
        ({"latency_s": -1.0}, "latency"),
        ({"dropout": 1.0}, "dropout"),
        ({"output": "serial"}, r"use 'pty' or 'udp' \(or a motion-capture server"),
    ],
)
def test_bad_settings_are_refused(changes: dict[str, object], fragment: str) -> None:
    with pytest.raises(InvalidInputError, match=fragment):
        TrackerEmulatorConfig(**changes)  # type: ignore[arg-type]


def test_a_busy_source_port_is_a_clear_error() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        with pytest.raises(InvalidInputError, match="choose another --source-port"):
            TrackerEmulator(TrackerEmulatorConfig(source_port=busy.getsockname()[1]))


def test_cli_prints_the_device_then_the_stats(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["emulate", "tracker", "--duration", "0.2", "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err.startswith("pty /dev/")
    report = json.loads(captured.out)
    assert report["output"] == "pty" and report["stats"]["no_pose"] >= 5


def test_cli_refuses_a_bad_target(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["emulate", "tracker", "--udp", "nowhere"]) == 2
    assert "HOST:PORT" in capsys.readouterr().err
