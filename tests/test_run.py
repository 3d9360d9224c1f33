"""``parapose run``: the run file's validation, the move to the start, and a short run through real I/O
(a serial pseudo-terminal and loopback UDP) against the emulator processes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from parapose import ScenarioError, UnreachablePoseError
from parapose.cli.main import main
from parapose.emulate.session import EmulatorSession, SessionSettings
from parapose.run import (
    RunError,
    check_trajectory,
    load_run_file,
    load_run_string,
    plan_start,
    run_experiment,
)
from runfiles import thesis_run

BASE = thesis_run(1.0, sections='[tracker]\nkind = "serial"\ndevice = "/dev/null"\n')


def test_a_valid_file_is_read_in_si_units() -> None:
    run = load_run_string(
        BASE + "[safety]\nmax_position_error_mm = 5\n[loop]\nexchange_timeout_ms = 0.6\nwake_spin_us = 150\n"
    )
    assert run.rate_hz == 1000.0 and run.exchange_timeout_s == pytest.approx(0.6e-3)
    assert run.wake_spin_s == pytest.approx(150e-6)
    assert run.limits["max_position_error_m"] == pytest.approx(5e-3)
    assert len(run.trajectory) == 1001 and run.tracker.settings["device"] == "/dev/null"
    assert run.actuators.settings == {"kind": "udp", "robot": "127.0.0.1:9100", "bind": "0.0.0.0:0"}


@pytest.mark.parametrize(
    ("extra", "field", "code"),
    [
        ("[loop]\nrate_hz = 1000\nexchange_timeout_ms = 1.0\n", "loop.exchange_timeout_ms", "out_of_range"),
        ("[loop]\nrate_hz = 1000\nwake_spin_us = 1000\n", "loop.wake_spin_us", "out_of_range"),
        ("[loop]\nwake_spin_us = -1\n", "loop.wake_spin_us", "out_of_range"),
        ("[safety]\nmax_speed = 3\n", "safety.max_speed", "unknown_key"),
        ("[safety]\ntracker_stop_after_s = 0.1\n", "safety.tracker_stop_after_s", "out_of_range"),
        ('[actuators]\nkind = "python"\ndriver = "nocolon"\n', "actuators.driver", "wrong_type"),
        ("[safety]\nmax_setpoint_rate_deg_s = 0\n", "safety.max_setpoint_rate_deg_s", "out_of_range"),
        (
            "[safety]\nmax_setpoint_oscillation_deg = -1\n",
            "safety.max_setpoint_oscillation_deg",
            "out_of_range",
        ),
        ("[safety]\noscillation_window_s = 0\n", "safety.oscillation_window_s", "out_of_range"),
        ('[safety]\ncheck_setpoint_rate = "no"\n', "safety.check_setpoint_rate", "wrong_type"),
        ("[safety]\nmax_setpoint_oscilation_deg = 1\n", "safety.max_setpoint_oscilation_deg", "unknown_key"),
    ],
)
def test_a_bad_file_names_the_field(extra: str, field: str, code: str) -> None:
    with pytest.raises(ScenarioError) as caught:
        load_run_string(BASE + extra)
    assert (caught.value.field, caught.value.code) == (field, code)


def test_an_unknown_controller_and_a_serial_tracker_without_device_are_refused() -> None:
    with pytest.raises(ScenarioError, match="unknown controller"):
        load_run_string(BASE.replace('"thesis-pi"', '"thesis-p"'))
    with pytest.raises(ScenarioError) as caught:
        load_run_string(BASE.replace('device = "/dev/null"\n', ""))
    assert caught.value.field == "tracker.device"


def test_check_validates_without_opening_anything(tmp_path, capsys) -> None:
    path = tmp_path / "r.toml"
    path.write_text(BASE, encoding="utf-8")
    assert main(["run", str(path), "--check", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["feasible"] and data["samples"] == 1001


def test_the_move_to_the_start_is_jerk_limited_and_ends_at_the_start() -> None:
    run = load_run_string(BASE)
    home = run.model.ik(run.model.home)
    plan = plan_start(run, home)
    assert plan.move is not None and plan.trajectory_start == len(plan.move) - 1
    np.testing.assert_allclose(plan.setpoints[plan.trajectory_start], run.trajectory.poses[0])
    speed = np.abs(np.diff(plan.move.poses[:, :3], axis=0)).max() * run.rate_hz
    assert speed <= run.move.velocity[0] * (1 + 1e-9)
    at_start = plan_start(run, run.model.ik(run.trajectory.poses[0]))
    assert at_start.move is None and at_start.trajectory_start == 0


def test_the_move_hands_over_to_the_moving_trajectory_without_a_velocity_jump() -> None:
    # thesis-experiment starts at 10 mm/s in x and z: the move arrives with that speed.
    run = load_run_string(BASE)
    plan = plan_start(run, run.model.ik(run.model.home))
    k = plan.trajectory_start
    velocity = np.diff(plan.setpoints, axis=0) * run.rate_hz  # (N - 1, 6): interval k is k..k+1
    start_velocity, _ = run.trajectory.start_rates()
    assert abs(start_velocity[0]) > 5e-3
    # Across the hand-over the sampled velocity changes by what the acceleration limit allows in a
    # few samples, not by the trajectory's 10 mm/s.
    jump = np.abs(velocity[k] - velocity[k - 1])
    assert (jump[:3] <= 3 * run.move.acceleration[0] / run.rate_hz).all(), jump
    np.testing.assert_allclose(velocity[k - 1], start_velocity, atol=2e-4)


def test_a_trajectory_starting_faster_than_the_move_may_arrive_is_refused_naming_the_key() -> None:
    with pytest.raises(ScenarioError) as caught:
        load_run_string(BASE + "[move_to_start]\nmax_speed_mm_s = 5\n")
    assert (caught.value.field, caught.value.code) == ("move_to_start.max_speed_mm_s", "out_of_range")
    assert "starts at 10 mm/s on x" in str(caught.value)


def test_a_too_fast_trajectory_is_refused_before_motion() -> None:
    run = load_run_string(BASE + "[safety]\nmax_joint_speed_deg_s = 0.5\n")
    with pytest.raises(UnreachablePoseError, match="trajectory thesis-experiment"):
        check_trajectory(run)


def test_a_robot_that_does_not_answer_is_refused(tmp_path) -> None:
    run = load_run_string(BASE + '[actuators]\nrobot = "127.0.0.1:9"\n')
    with pytest.raises(RunError) as caught:
        run_experiment(run, tmp_path)
    assert caught.value.code == "no_initial_state"
    assert not (tmp_path / "run.mcap").exists()


def test_a_short_run_through_a_pty_and_udp_finishes_and_logs(tmp_path) -> None:
    with EmulatorSession(SessionSettings(realtime=False)) as session:
        path = tmp_path / "run.toml"
        text = BASE.replace("/dev/null", session.tracker_device or "")
        # Real I/O, not timing, is under test: a loaded machine may miss a reply now and then.
        tolerant = "[safety]\nmax_missed_replies = 50\n[loop]\nrealtime = false\nexchange_timeout_ms = 0.9\n"
        path.write_text(text + f'[actuators]\nrobot = "{session.robot_address}"\n' + tolerant)
        run = load_run_file(path)
        result = run_experiment(run, tmp_path / "out", figures=False)
    report = result.report
    assert result.finished, report["stop"]
    assert result.log_path.is_file() and report["log"]["path"] == str(result.log_path)
    # A 29 Hz tracker over the move and the 1 s trajectory: every frame decoded, none dropped.
    duration_s = report["timing"]["ticks"] * 1e-3
    assert report["tracker"]["frames"] >= math.floor(duration_s * 29) - 3
    assert report["tracker"]["rejected_frames"] == 0
    # One command per tick run (deadlines the loop missed on a busy machine are skipped, and counted).
    timing = report["timing"]
    assert report["commands_sent"] >= report["ticks_run"]
    assert report["ticks_run"] + timing["skipped_deadlines"] >= len(result.plan.setpoints) - 1
    assert (tmp_path / "out" / "report.json").is_file()


class _RobotAtHome:
    """A robot that answers its state at the thesis robot's home and accepts every command."""

    def __init__(self) -> None:
        from parapose import Robot

        self.angles = tuple(float(a) for a in Robot.preset("thesis").ik(Robot.preset("thesis").home))
        self.commands: list[tuple[int, str, tuple[float, ...]]] = []

    def read_state(self, timeout_s: float) -> tuple[tuple[float, ...], None, int]:
        return self.angles, None, 0

    def exchange(
        self, sequence: int, mode: str, values: tuple[float, ...], timeout_s: float
    ) -> tuple[tuple[float, ...], None, int]:
        self.commands.append((sequence, mode, values))
        return self.angles, None, 0


def test_a_missing_serial_port_is_refused_naming_it_before_any_command(tmp_path) -> None:
    run = load_run_string(BASE.replace("/dev/null", "/dev/ttyNOPE9"))
    robot = _RobotAtHome()
    with pytest.raises(RunError) as caught:
        run_experiment(run, tmp_path, actuators=robot)
    assert caught.value.code == "tracker_unavailable" and "/dev/ttyNOPE9" in str(caught.value)
    assert robot.commands == []
