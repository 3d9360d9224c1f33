"""The setpoint sender (``parapose.run.setpoint_stream``) and ``parapose stream``, received on a
real loopback socket and read with the independent decoder of ``test_setpoint_datagram`` (struct
and zlib from the byte table, no Parapose code)."""

from __future__ import annotations

import socket

import numpy as np
import pytest

from parapose.cli.main import main
from parapose.errors import InvalidInputError
from parapose.run.setpoint_stream import SetpointStream, parse_address, play_poses
from test_setpoint_datagram import reference_decode

HOME = [0.0, 0.0, 0.1985, 0.0, 0.0, 0.0]


@pytest.fixture
def receiver():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    yield sock
    sock.close()


def received(sock: socket.socket, count: int) -> list[tuple[int, int, list[float], list[float] | None]]:
    return [reference_decode(sock.recv(512)) for _ in range(count)]


def test_each_setpoint_is_numbered_and_stamped_with_the_senders_clock(receiver):
    ticks = iter([1_000, 2_000, 3_500])
    with SetpointStream(receiver.getsockname(), clock_ns=lambda: next(ticks), first_sequence=7) as stream:
        assert stream.send(HOME) == 7
        assert stream.send(HOME, velocity=[0.02, 0, 0, 0, 0, 0.1]) == 8
        assert stream.send(HOME, time_ns=99) == 9
        assert stream.next_sequence == 10
    got = received(receiver, 3)
    assert [(s, t) for s, t, _, _ in got] == [(7, 1_000), (8, 2_000), (9, 99)]
    assert got[0][2] == HOME and got[0][3] is None
    assert got[1][3] == [0.02, 0, 0, 0, 0, 0.1]


def test_timed_poses_are_sent_at_and_stamped_with_their_times(receiver):
    now = [10_000_000_000]
    waits = []

    def sleep(seconds):
        waits.append(seconds)
        now[0] += round(seconds * 1e9)

    stream = SetpointStream(receiver.getsockname(), clock_ns=lambda: now[0])
    poses = np.tile(HOME, (3, 1))
    assert play_poses(stream, poses, [0.0, 0.01, 0.03], sleep=sleep) == 3
    stream.close()
    stamps = [t for _, t, _, _ in received(receiver, 3)]
    assert stamps == [10_000_000_000, 10_010_000_000, 10_030_000_000]
    assert waits == pytest.approx([0.01, 0.02])


def test_bad_poses_and_addresses_are_refused_before_anything_is_sent(receiver):
    with SetpointStream(receiver.getsockname()) as stream:
        with pytest.raises(InvalidInputError):
            stream.send([0.0, 0.0, float("nan"), 0.0, 0.0, 0.0])
        with pytest.raises(InvalidInputError):
            stream.send(HOME[:5])
        assert stream.next_sequence == 1
    assert parse_address("10.0.0.2") == ("10.0.0.2", 47200)
    assert parse_address("localhost:5000") == ("localhost", 5000)
    for bad in ("host:0", "host:99999", ":5000", "host:x"):
        with pytest.raises(InvalidInputError):
            parse_address(bad)


def test_the_cli_streams_a_pose_csv_in_si(receiver, tmp_path, capsys):
    path = tmp_path / "path.csv"
    path.write_text(
        "t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n0,1,2,198.5,0,0,90\n0.01,2,2,198.5,0,0,90\n"
    )
    host, port = receiver.getsockname()
    assert main(["stream", f"{host}:{port}", "--csv", str(path), "--json"]) == 0
    assert '"setpoints_sent": 2' in capsys.readouterr().out
    first, second = received(receiver, 2)
    assert first[2] == pytest.approx([1e-3, 2e-3, 0.1985, 0.0, 0.0, np.pi / 2])
    assert second[1] - first[1] == 10_000_000
    assert (first[0], second[0]) == (1, 2)


def test_the_cli_streams_stdin_and_refuses_a_bad_line(receiver, monkeypatch, capsys):
    host, port = receiver.getsockname()
    monkeypatch.setattr("sys.stdin", iter(["# x y z a b g\n", "0 0 198.5 0 0 0\n", "1, 0, 198.5, 0, 0, 5\n"]))
    assert main(["stream", f"{host}:{port}", "--csv", "-"]) == 0
    poses = [p for _, _, p, _ in received(receiver, 2)]
    assert poses[1] == pytest.approx([1e-3, 0.0, 0.1985, 0.0, 0.0, np.radians(5)])
    monkeypatch.setattr("sys.stdin", iter(["0 0 198.5 0 0\n"]))
    assert main(["stream", f"{host}:{port}", "--csv", "-"]) == 1
    assert "stdin line 1: expected 6 finite numbers" in capsys.readouterr().err
