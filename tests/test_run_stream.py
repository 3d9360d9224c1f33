"""``parapose run`` following a setpoint stream (``[setpoint] source = "stream"``, docs/cooperation.md),
end to end through loopback sockets: the robot emulator and the UDP tracker emulator as separate
processes (one session for the module's runs), the runtime's receiver opened by the run file, and the
stream sent by ``parapose stream`` (a separate process, from a timed CSV) or by
:class:`~parapose.run.setpoint_stream.SetpointStream` in a thread, with bad datagrams among the good
ones: every one counted and none followed."""

from __future__ import annotations

import dataclasses
import math
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from parapose import _core  # noqa: PLC2701 - start_run's own refusal of a setpoint dict
from parapose.emulate.session import EmulatorSession, SessionSettings
from parapose.errors import RunError, ScenarioError
from parapose.protocol import SetpointDatagram
from parapose.run import RunFile, load_run_string, run_experiment
from parapose.run.driver_check import check_drivers
from parapose.run.file import DriverSpec
from parapose.run.log import read_run_log
from parapose.run.setpoint_stream import SetpointStream
from runfiles import thesis_run

STEP_M = 2.0e-3
"""The streamed move on x, m."""


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _run_text(port: int, duration_s: float, extra: str = "") -> str:
    return thesis_run(
        duration_s,
        name="stream",
        sections=f"""
[tracker]
kind = "udp"
[loop]
realtime = false
[safety]
max_missed_replies = 50
[setpoint]
source = "stream"
bind = "127.0.0.1:{port}"
lost_after_ms = 1500
{extra}""",
    )


def _run_beside(run: RunFile, emulators: EmulatorSession, tmp_path, send: Callable[[threading.Event], None]):
    """Runs ``run`` on the emulators while ``send(done)`` streams from a thread; ``done`` is set once
    the run is over (a sender that stops by itself may ignore it)."""
    done = threading.Event()
    sender = threading.Thread(target=send, args=(done,))
    sender.start()
    try:
        return run_experiment(_wired(run, emulators), tmp_path / "out", figures=False)
    finally:
        done.set()
        sender.join()


def _assert_tracked_at(log, pose: np.ndarray) -> None:
    """The tracker's last half second (15 samples) is within 0.3 mm of ``pose`` (the estimate of
    thesis-pi is the nominal model's FK of the angles, the as-built plant's mm away)."""
    measured = log.tracker.pose[log.tracker.accepted][-15:].mean(axis=0)
    assert np.max(np.abs(measured[:3] - pose[:3])) < 0.3e-3, (measured - pose) * 1e3


@pytest.fixture(scope="module")
def session():
    with EmulatorSession(SessionSettings(tracker="udp", realtime=False)) as emulators:
        yield emulators


def _wired(run: RunFile, emulators: EmulatorSession) -> RunFile:
    tracker = emulators.tracker_driver()
    return dataclasses.replace(
        run,
        tracker=DriverSpec(tracker["kind"], tracker),
        actuators=DriverSpec("udp", emulators.actuators_driver()),
    )


def test_the_setpoint_keys_are_read_checked_and_refused_by_name() -> None:
    run = load_run_string(_run_text(47299, 1.0, "max_speed_mm_s = 20\nhorizon_ms = 20\n"))
    settings = run.setpoint
    assert settings is not None and settings.bind == "127.0.0.1:47299"
    assert settings.max_velocity == pytest.approx((0.02, 0.02, 0.02, 0.5, 0.5, 0.5))
    assert settings.horizon_s == pytest.approx(0.02) and settings.lost_after_s == pytest.approx(1.5)
    assert settings.core_dict()["max_jerk"] == [10.0, 10.0, 10.0, 100.0, 100.0, 100.0]
    assert load_run_string(thesis_run(1.0, sections='[tracker]\nkind = "none"\n')).setpoint is None
    with pytest.raises(ScenarioError) as caught:
        load_run_string(_run_text(47299, 1.0).replace("127.0.0.1:47299", "nowhere"))
    assert (caught.value.field, caught.value.code) == ("setpoint.bind", "bad_address")
    with pytest.raises(ScenarioError) as caught:
        load_run_string(thesis_run(1.0, sections='[tracker]\nkind = "none"\n[setpoint]\nbind = "x:1"\n'))
    assert caught.value.code == "unknown_key" and 'source = "stream"' in str(caught.value)
    with pytest.raises(ScenarioError) as caught:
        check_drivers(load_run_string(_run_text(1, 1.0).replace("127.0.0.1:1", "no-such-host.invalid:1")))
    assert (caught.value.field, caught.value.code) == ("setpoint.bind", "bad_address")


BAD_KEYS = {
    "stale_after_ms = 2000": ("setpoint.lost_after_ms", "out_of_range"),
    "clock_jump_ms = 10": ("setpoint.clock_jump_ms", "out_of_range"),
    "max_speed_mm_s = 0": ("setpoint.max_speed_mm_s", "out_of_range"),
    "horizon_ms = -1": ("setpoint.horizon_ms", "out_of_range"),
    "spead = 1": ("setpoint.spead", "unknown_key"),
}
"""A line added to ``[setpoint]`` → the refusal's field and code."""


def _refusal(extra: str) -> tuple[str | None, str]:
    try:
        load_run_string(_run_text(47299, 1.0, extra))
    except ScenarioError as error:
        return error.field, error.code
    raise AssertionError(f"{extra!r} was accepted")


def test_a_bad_setpoint_key_is_refused_naming_it() -> None:
    assert {extra: _refusal(extra) for extra in BAD_KEYS} == BAD_KEYS


def test_run_check_validates_the_setpoint_keys(tmp_path) -> None:
    check_drivers(load_run_string(_run_text(47299, 1.0)))  # what --check does of a good file
    bad = tmp_path / "bad.toml"
    bad.write_text(_run_text(47299, 1.0, "stale_after_ms = 2000"))
    command = [sys.executable, "-m", "parapose", "run", "--check", str(bad)]
    refused = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert refused.returncode == 1 and "setpoint.lost_after_ms" in refused.stderr, refused.stderr
    assert "must be > stale_after_ms" in refused.stderr


def test_parapose_run_follows_parapose_stream_on_the_emulators(session, tmp_path) -> None:
    port = _free_port()
    run = load_run_string(_run_text(port, 5.0))
    start = run.trajectory.poses[0]
    # `parapose stream HOST:PORT --csv -`, a separate process fed one pose a line at 100 Hz: it is
    # seen sending on a probe socket on the port first (its start-up takes seconds on a loaded
    # machine), then the runtime takes the port. The start pose for 2.5 s, a 2 mm ramp on x over
    # 1 s, then the end pose until the run is over.
    sender = subprocess.Popen(
        [sys.executable, "-m", "parapose", "stream", f"127.0.0.1:{port}", "--csv", "-"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert sender.stdin is not None
    done = threading.Event()

    def line(pose: np.ndarray) -> str:
        return " ".join(f"{v:.6f}" for v in [*(pose[:3] * 1e3), *np.degrees(pose[3:])]) + "\n"

    def feed(ramp_from: float) -> None:
        while not done.is_set():
            pose = start.copy()
            pose[0] += STEP_M * min(max(time.monotonic() - ramp_from, 0.0), 1.0)
            sender.stdin.write(line(pose))
            sender.stdin.flush()
            time.sleep(0.01)

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", port))
        probe.settimeout(60.0)
        feeder = threading.Thread(target=feed, args=(math.inf,))
        feeder.start()
        probe.recv(256)
        done.set()
        feeder.join()
    done.clear()
    feeder = threading.Thread(target=feed, args=(time.monotonic() + 2.5,))
    feeder.start()
    try:
        result = run_experiment(_wired(run, session), tmp_path / "out", figures=False)
    finally:
        done.set()
        feeder.join()
        _, sender_errors = sender.communicate(timeout=60)
    report = result.report
    assert report["stop"]["name"] == "finished", (report["stop"], report["setpoint"], sender_errors)
    assert sender.returncode == 0, sender_errors
    stream = report["setpoint"]
    receiver = {"datagrams", "published", "refused", "duplicates", "out_of_order", "late", "clock_jumps"}
    receiver |= {"sequence_gaps", "max_lateness_ns", "last_lateness_ns", "clock_offset_ns"}
    follower = {"accepted", "unreachable", "too_fast", "held_ticks", "extrapolated_ticks"}
    assert set(stream) == receiver | follower  # _core.pyi's SetpointStreamReport
    assert stream["accepted"] > 300 and stream["published"] >= stream["accepted"], stream
    refusals = ("refused", "duplicates", "out_of_order", "late", "clock_jumps", "unreachable", "too_fast")
    for refusal in refusals:
        assert stream[refusal] == 0, (refusal, stream)
    assert result.to_dict()["setpoint_source"] == "stream"
    # The setpoint ends on the stream's last pose (2 mm from the start), not the trajectory's, and
    # the platform there: the tracker's last half second (thesis-pi closes on the tracker's pose).
    log = read_run_log(result.log_path)
    end = start.copy()
    end[0] += STEP_M
    running = log.pose_setpoint[np.all(np.isfinite(log.pose_setpoint), axis=1)]
    np.testing.assert_allclose(running[-1], end, atol=1e-6)
    _assert_tracked_at(log, end)


def test_bad_datagrams_are_counted_never_followed_and_a_lost_stream_stops(session, tmp_path) -> None:
    port = _free_port()
    run = load_run_string(_run_text(port, 20.0, "max_joint_speed_deg_s = 60"))
    start = run.trajectory.poses[0]

    def send(_done: threading.Event) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
            with SetpointStream(("127.0.0.1", port)) as stream:
                deadline = time.monotonic() + 3.0
                while time.monotonic() < deadline:
                    stream.send(start)
                    time.sleep(0.005)
                good = stream.send(start)
            now = time.monotonic_ns()
            corrupt = bytearray(SetpointDatagram(good + 1, now, start).encode())
            corrupt[40] ^= 0xFF
            far, unreachable = start.copy(), start.copy()
            far[0] += 0.03  # 30 mm away in 5 ms: the joints would move far beyond 60 deg/s
            unreachable[2] += 0.15  # 150 mm up: beyond the cranks' reach
            bad = [
                bytes(corrupt),
                SetpointDatagram(good, now, start).encode(),  # a duplicate
                SetpointDatagram(good - 5, now, start).encode(),  # out of order
                SetpointDatagram(good + 1, now - 120_000_000, start).encode(),  # 120 ms late
                SetpointDatagram(good + 2, now + 5_000_000, far).encode(),
                SetpointDatagram(good + 3, now + 10_000_000, unreachable).encode(),
            ]
            for data in bad:
                raw.sendto(data, ("127.0.0.1", port))
                time.sleep(0.005)
        with SetpointStream(("127.0.0.1", port), first_sequence=good + 4) as stream:
            for _ in range(40):  # back on the start: good again
                stream.send(start)
                time.sleep(0.005)
        # ... then silence: hold, then the controlled stop 30.

    result = _run_beside(run, session, tmp_path, send)
    report = result.report
    assert report["stop"]["code"] == 30 and report["stop"]["name"] == "setpoint_stream_lost", report["stop"]
    stream = report["setpoint"]
    for count in ("refused", "duplicates", "out_of_order", "late"):
        assert stream[count] == 1, (count, stream)
    assert stream["too_fast"] + stream["unreachable"] == 2, stream
    assert stream["held_ticks"] > 100, stream
    # Every bad one was held over: the platform stayed on the start pose.
    _assert_tracked_at(read_run_log(result.log_path), start)


def test_a_port_in_use_is_refused_before_motion(session, tmp_path) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        run = load_run_string(_run_text(port, 1.0))
        with pytest.raises(RunError) as caught:
            run_experiment(_wired(run, session), tmp_path / "out", figures=False)
    assert caught.value.code == "setpoint_unavailable" and str(port) in str(caught.value)


def test_thesis_pi_overshoots_a_fast_ramp_on_the_twin_without_any_stream(tmp_path) -> None:
    """The noticed defect (a 5 mm streamed step under thesis-pi overshooting to 6.5 mm and ending
    0.4-0.5 mm off, crates/parapose-rt/tests/setpoint_stream.rs) is the controller's: the twin plays
    the same half-cosine ramp (5 mm in 0.4 s: 20 mm/s, 150 mm/s²) from a trajectory file, no stream,
    and thesis-pi — a PI closed on the 35 ms late, 29 Hz tracker pose — overshoots more (7.8 mm)
    and is still 1.5 mm off at 1 s; parapose-cascade on the same plant ends within 0.15 mm."""
    from parapose import Robot, simulate

    home = np.asarray(Robot.preset("thesis").home)
    times = np.arange(0.0, 1.0 + 1e-9, 1e-3)
    poses = np.tile(home, (len(times), 1))
    poses[:, 0] += 5e-3 * (1.0 - np.cos(np.clip((times - 0.1) / 0.4, 0.0, 1.0) * np.pi)) / 2.0
    columns = np.column_stack([times, poses[:, :3] * 1e3, np.degrees(poses[:, 3:])])
    (tmp_path / "ramp.csv").write_text(
        "t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n"
        + "\n".join(",".join(f"{value:.9f}" for value in row) for row in columns)
        + "\n"
    )
    scenario = tmp_path / "ramp.toml"
    scenario.write_text(
        '[scenario]\nname = "ramp"\nseed = 3\n[robots]\nplant = "thesis"\nmodel = "thesis"\n'
        '[trajectory]\ncsv = "ramp.csv"\n[actuators]\nkind = "nonlinear"\nspread_percent = 3.0\nseed = 5\n'
        '[feedback]\nkind = "tracker"\nrate_hz = 29.0\nlatency_ms = 35.0\nnoise_sigma_mm = 0.03\n'
        "noise_sigma_mrad = 0.05\n[simulation]\nstep_ms = 1.0\n"
    )
    x_mm = {}
    for controller in ("thesis-pi", "parapose-cascade"):
        true = simulate(scenario, controller).pose_true
        assert true is not None
        x_mm[controller] = (true[:, 0] - home[0]) * 1e3
    assert x_mm["thesis-pi"].max() > 7.0 and abs(x_mm["thesis-pi"][-1] - 5.0) > 1.0
    assert abs(x_mm["parapose-cascade"][-1] - 5.0) < 0.15


RELATIVE_KEYS = "relative_pose_mm = [20.0, -10.0, 50.0]\nrelative_pose_deg = [2.0, -1.0, 5.0]"
"""``T_rel``: the platform 20 mm along the tool's x, −10 mm along its y, 50 mm along its z, turned."""


def _rotation(pose: np.ndarray) -> Rotation:
    """``R = Rz(γ)·Ry(β)·Rx(α)``: SciPy's extrinsic x-y-z angles (design §2)."""
    return Rotation.from_euler("xyz", pose[3:])


def test_the_relative_pose_keys_are_read_in_si_and_refused_by_name() -> None:
    base = '[tracker]\nkind = "none"\n[setpoint]\nsource = "stream"\n'
    settings = load_run_string(thesis_run(1.0, sections=base + RELATIVE_KEYS)).setpoint
    assert settings is not None and settings.relative_pose is not None
    np.testing.assert_allclose(settings.relative_pose[:3], [0.02, -0.01, 0.05])
    np.testing.assert_allclose(settings.relative_pose[3:], np.radians([2.0, -1.0, 5.0]))
    assert settings.core_dict()["relative_pose"] == list(settings.relative_pose)
    only_rotation = load_run_string(thesis_run(1.0, sections=base + "relative_pose_deg = [0, 0, 90]"))
    assert only_rotation.setpoint is not None and only_rotation.setpoint.relative_pose is not None
    assert only_rotation.setpoint.relative_pose[:3] == (0.0, 0.0, 0.0)
    absolute = load_run_string(thesis_run(1.0, sections=base)).setpoint
    assert absolute is not None and absolute.relative_pose is None
    assert "relative_pose" not in absolute.core_dict()
    with pytest.raises(ScenarioError) as caught:
        load_run_string(thesis_run(1.0, sections=base + "relative_pose_mm = [1.0, 2.0]"))
    assert caught.value.field == "setpoint.relative_pose_mm", caught.value


def test_the_platform_follows_the_streamed_tool_pose_at_the_relative_pose(session, tmp_path) -> None:
    """The stream sends the tool's ``T_H`` (SciPy's ``T_target · T_rel⁻¹``); the run's target, its
    setpoint and the platform are at ``T_H · T_rel`` = the target, not at ``T_H``."""
    port = _free_port()
    run = load_run_string(_run_text(port, 4.0, RELATIVE_KEYS))
    assert run.setpoint is not None and run.setpoint.relative_pose is not None
    relative = np.array(run.setpoint.relative_pose)
    target = run.trajectory.poses[0] + np.array([1.5e-3, -1.0e-3, 0.5e-3, 0.0, 0.0, np.radians(0.3)])
    tool_rotation = _rotation(target) * _rotation(relative).inv()
    tool = np.concatenate([target[:3] - tool_rotation.apply(relative[:3]), tool_rotation.as_euler("xyz")])
    assert np.linalg.norm(tool[:3] - target[:3]) > 0.04  # the tool is far from the platform

    def send(done: threading.Event) -> None:
        with SetpointStream(("127.0.0.1", port)) as stream:
            while not done.is_set():
                stream.send(tool)
                time.sleep(0.005)

    result = _run_beside(run, session, tmp_path, send)
    report = result.report
    assert report["stop"]["name"] == "finished", (report["stop"], report["setpoint"])
    stream = report["setpoint"]
    assert stream["accepted"] > 100 and stream["unreachable"] == stream["too_fast"] == 0, stream
    np.testing.assert_allclose(stream["relative_pose"], relative, atol=1e-12)
    np.testing.assert_allclose(stream["tool_pose"], tool, atol=1e-12)
    composed = stream["target_pose"]
    assert composed is not None
    np.testing.assert_allclose(composed, target, atol=1e-9)
    log = read_run_log(result.log_path)
    running = log.pose_setpoint[np.all(np.isfinite(log.pose_setpoint), axis=1)]
    np.testing.assert_allclose(running[-1], target, atol=1e-6)
    _assert_tracked_at(log, target)


@pytest.mark.parametrize(
    ("relative_pose", "named"),
    [([0.0, math.nan, 0.0, 0.0, 0.0, 0.0], "must be finite"), ([0.0, 0.0], "expected 6 numbers")],
)
def test_start_run_refuses_a_bad_relative_pose_before_anything_opens(relative_pose, named) -> None:
    model = _core.RobotModel.builtin_thesis()
    setpoints = np.zeros((2, 6))
    with pytest.raises(_core.RunError) as caught:
        _core.start_run(model, setpoints, actuators=None, setpoint={"relative_pose": relative_pose})  # type: ignore[arg-type]
    code, message = caught.value.args
    assert code == "invalid_argument" and message.startswith("setpoint.relative_pose: "), message
    assert named in message, message
