"""A run on the emulated robot: the run file's experiment against the robot emulator and the tracker
emulator as separate processes (:class:`~parapose.emulate.session.EmulatorSession`), through a serial
pseudo-terminal (or UDP) and the actuator UDP protocol, with the emulator's true pose recorded so that
the metrics are also those of the true pose."""

from __future__ import annotations

import dataclasses
import os
from typing import Literal

from ..emulate.session import EmulatorSession, SessionSettings
from ..emulate.truth import read_truth
from . import outputs
from .file import DriverSpec, RunFile
from .runner import RunResult, StatusCallback, run_experiment

__all__ = ["TRUTH_NAME", "run_on_emulators"]

TRUTH_NAME = "truth.csv"
"""The true-pose recording's file name in the output folder."""


def run_on_emulators(
    run: RunFile,
    out_dir: str | os.PathLike[str],
    *,
    scenario: str = "thesis-experiment",
    tracker: Literal["pty", "udp", "natnet", "vrpn", "qtm"] = "pty",
    robot_seed: int | None = None,
    tracker_seed: int = 0,
    on_status: StatusCallback | None = None,
    figures: bool = True,
    frame_transform: tuple[float, ...] = (0.0,) * 6,
    protocol: Literal["udp", "dynamixel"] = "udp",
) -> RunResult:
    """Run ``run`` on fresh emulators (its ``[tracker]`` and ``[actuators]`` replaced by theirs).

    The tracker emulator has the run file's rate and latency and the thesis's C-Track noise (σ 0.03 mm,
    0.05 mrad; with a motion-capture ``tracker`` a server whose frame is ``frame_transform`` from the
    robot's base, read as the platform body relative to the base body); the robot emulator is
    ``scenario``'s plant at rest at its home pose, behind the actuator datagrams (``protocol = "udp"``)
    or six Dynamixel servos on a pty (``"dynamixel"``). The results are
    written once both processes have ended, with the metrics against the true pose (``truth.csv``).
    """
    out = os.fspath(out_dir)
    os.makedirs(out, exist_ok=True)
    truth_path = os.path.join(out, TRUTH_NAME)
    settings = SessionSettings(
        scenario=scenario,
        robot_seed=robot_seed,
        tracker=tracker,
        frame_transform=frame_transform,
        tracker_rate_hz=run.tracker_rate_hz,
        tracker_latency_s=run.tracker_latency_s,
        tracker_seed=tracker_seed,
        record_truth=truth_path,
        realtime=run.realtime,
        protocol=protocol,
    )
    with EmulatorSession(settings) as session:
        settings_of = session.tracker_driver()
        wired = dataclasses.replace(
            run,
            tracker=DriverSpec(settings_of["kind"], settings_of),
            actuators=DriverSpec(protocol, session.actuators_driver()),
        )
        result = run_experiment(wired, out, on_status=on_status, write=False)
    outputs.write_results(result, figures=figures, truth=read_truth(truth_path))
    result.files.append(result.out_dir / TRUTH_NAME)
    return result
