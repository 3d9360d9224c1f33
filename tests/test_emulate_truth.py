"""The tracker emulator's truth recording: the CSV round trip, interpolation and its bounds, and the
recording flushed when ``parapose emulate tracker`` is terminated."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import parapose
from parapose.emulate import TrackerEmulator, TrackerEmulatorConfig
from parapose.emulate.truth import TruthRecorder, TruthRecording, read_truth, truth_at
from parapose.errors import InvalidInputError
from parapose.protocol import PoseDatagram

HOME = np.array([0.0, 0.01, 0.1185, 0.0, 0.0, 0.0])


def _poses(n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    capture_ns = 7_000_000_000_000 + np.arange(n, dtype=np.int64) * 1_000_000 + rng.integers(0, 1000, n)
    return capture_ns, HOME + rng.normal(0, [1e-3] * 3 + [1e-2] * 3, (n, 6))


def test_csv_round_trip_is_exact_across_chunks(tmp_path: Path) -> None:
    capture_ns, poses = _poses(25)
    recorder = TruthRecorder(tmp_path / "truth.csv", chunk_rows=4)
    for ns, pose in zip(capture_ns, poses, strict=True):
        recorder.add(int(ns), pose.copy())
    assert (tmp_path / "truth.csv").read_text().count("\n") == 2 + 24  # 6 chunks of 4 are on disk
    recorder.close()
    recorder.close()  # idempotent
    truth = read_truth(tmp_path / "truth.csv")
    np.testing.assert_array_equal(truth.capture_ns, capture_ns)
    np.testing.assert_array_equal(truth.poses, poses)
    assert recorder.rows == 25


def test_interpolation_is_linear_and_bounded() -> None:
    truth = TruthRecording(
        np.array([1_000_000, 2_000_000, 4_000_000], dtype=np.int64),
        np.array([[0.0, 0, 0, 0, 0, 0], [1e-3, 2e-3, 0, 0.1, 0, 0], [3e-3, 2e-3, 0, 0.3, 0, -0.2]]),
    )
    at = truth.at([1_500_000, 3_000_000, 4_000_000])
    np.testing.assert_allclose(at[0], [0.5e-3, 1e-3, 0, 0.05, 0, 0], atol=1e-15)
    np.testing.assert_allclose(at[1], [2e-3, 2e-3, 0, 0.2, 0, -0.1], atol=1e-15)
    np.testing.assert_array_equal(at[2], truth.poses[2])
    # Within 2 ms outside: the end pose; beyond: an error saying how far.
    np.testing.assert_array_equal(truth_at(truth, [5_999_999])[0], truth.poses[2])
    with pytest.raises(InvalidInputError, match=r"2\.001 ms after"):
        truth.at([6_001_000])
    np.testing.assert_array_equal(truth.at([-999_000])[0], truth.poses[0])
    with pytest.raises(InvalidInputError, match=r"1 instant\(s\).*2\.500 ms before"):
        truth.at([-1_500_000, 1_000_000])


def test_bad_truth_files_are_clear_errors(tmp_path: Path) -> None:
    (tmp_path / "empty.csv").write_text("capture_ns,x_m,y_m,z_m,alpha_rad,beta_rad,gamma_rad\n")
    with pytest.raises(InvalidInputError):
        read_truth(tmp_path / "empty.csv")
    (tmp_path / "nocapture.csv").write_text("x_m,y_m,z_m,alpha_rad,beta_rad,gamma_rad\n0,0,0,0,0,0\n")
    with pytest.raises(InvalidInputError, match="capture_ns"):
        read_truth(tmp_path / "nocapture.csv")
    with pytest.raises(InvalidInputError, match="cannot write"):
        TruthRecorder(tmp_path / "no" / "such" / "dir.csv")


def _send(address: tuple[str, int], capture_ns: np.ndarray, poses: np.ndarray) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
        for i, (ns, pose) in enumerate(zip(capture_ns, poses, strict=True)):
            out.sendto(PoseDatagram(i, int(ns), pose).encode(), address)


def test_emulator_records_every_true_pose(tmp_path: Path) -> None:
    capture_ns, poses = _poses(200)
    config = TrackerEmulatorConfig(output="udp", udp_target=("127.0.0.1", 9))
    with TrackerEmulator(config, record_truth=tmp_path / "truth.csv") as emulator:
        _send(emulator.source_address, capture_ns, poses)
        deadline = time.monotonic() + 5.0
        while emulator.stats.true_poses < 200 and time.monotonic() < deadline:
            emulator.poll()
            time.sleep(1e-3)
    truth = read_truth(tmp_path / "truth.csv")
    assert emulator.stats.true_poses == 200
    np.testing.assert_array_equal(truth.capture_ns, capture_ns)
    np.testing.assert_array_equal(truth.poses, poses)


def test_cli_writes_the_recording_when_terminated(tmp_path: Path) -> None:
    path = tmp_path / "truth.csv"
    env = {**os.environ, "PYTHONPATH": str(Path(parapose.__file__).parent.parent)}
    command = [sys.executable, "-m", "parapose", "emulate", "tracker", "--udp", "127.0.0.1:9"]
    process = subprocess.Popen(
        [*command, "--record-truth", str(path)], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert process.stdout is not None
        process.stdout.readline()  # udp HOST:PORT
        host, port = process.stdout.readline().split()[1].rsplit(":", 1)
        capture_ns, poses = _poses(50)
        _send((host, int(port)), capture_ns, poses)
        time.sleep(0.3)
        process.send_signal(signal.SIGTERM)
        output, _ = process.communicate(timeout=20)
    finally:
        process.kill()
    assert process.returncode == 0, output
    assert "true poses recorded: 50" in output
    truth = read_truth(path)
    np.testing.assert_array_equal(truth.capture_ns, capture_ns)
    np.testing.assert_array_equal(truth.poses, poses)
