"""A joint program on the robot: joint setpoints played open loop, between slow ramps from and back to
where the robot stood.

:func:`run_joint_program` is :func:`~parapose.run.runner.run_experiment` for joint space (the
identification experiments of ``parapose identify record``): no trajectory, no controller, no tracker.
It reads the actuators' angles, puts a cosine ramp from them to the program's first setpoint in front
of the program and one from its last setpoint back to them behind it (each at half the run file's
``max_joint_speed_deg_s`` at its fastest), and runs the whole as one run of the runtime's joint program
(``_core.start_run(program="joints")``): the supervisor (measured angles within the joint limits and
assembling a platform pose, the setpoints' limits and rate, missed replies), the controlled stop, the
signals (Ctrl-C, SIGTERM, SIGHUP → a controlled stop), the MCAP log ``run.mcap`` and ``report.json``,
as for a pose run. The runtime refuses, before any motion, a setpoint beyond a joint limit or one
whose platform pose the model's FK cannot assemble.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..sim.metrics import json_nulls
from .file import RunFile
from .runner import LOG_NAME, StatusCallback, controlled_run, load_driver, read_start_state

__all__ = ["RAMP_SPEED_FRACTION", "JointRunResult", "joint_ramp", "run_joint_program"]

RAMP_SPEED_FRACTION = 0.5
"""The ramps' peak joint speed, as a fraction of the run file's ``max_joint_speed_deg_s``."""
_MIN_RAMP_S = 0.1
"""The shortest ramp, s (a ramp of a few ticks would be a step to the servo)."""


def joint_ramp(
    start_rad: NDArray[np.float64], end_rad: NDArray[np.float64], speed_rad_s: float, rate_hz: float
) -> NDArray[np.float64]:
    """A cosine ramp in joint space from ``start_rad`` to ``end_rad`` (both (6,), rad), its fastest
    joint at ``speed_rad_s`` at mid-ramp (at least 0.1 s long); ``(n, 6)`` rad at ``rate_hz``, first
    and last rows the ends."""
    distance = float(np.max(np.abs(end_rad - start_rad)))
    duration_s = max(math.pi * distance / (2.0 * speed_rad_s), _MIN_RAMP_S)
    samples = max(round(duration_s * rate_hz), 1) + 1
    fraction = 0.5 * (1.0 - np.cos(np.pi * np.linspace(0.0, 1.0, samples)))
    return start_rad + fraction[:, None] * (end_rad - start_rad)


@dataclass(frozen=True)
class JointRunResult:
    """The outcome of :func:`run_joint_program`.

    Attributes
    ----------
    name : str
        The program's name (in the log's metadata and the report).
    out_dir : Path
        Where ``run.mcap`` and ``report.json`` are.
    start_angles_rad : ndarray, shape (6,)
        The actuators' angles before the run (where the ramp back ends), rad.
    program_start, program_end : int
        The ticks of the program's first and last setpoint (the ramp in is before, the ramp back
        after).
    report : dict
        The runtime's report (as :attr:`RunResult.report <parapose.run.RunResult.report>`).
    signal : str or None
        The stop signal that asked for the stop (``"SIGINT"``, ``"SIGTERM"``, ``"SIGHUP"``), if any.
    """

    name: str
    out_dir: Path
    start_angles_rad: NDArray[np.float64]
    program_start: int
    program_end: int
    report: dict[str, Any]
    signal: str | None

    @property
    def log_path(self) -> Path:
        """The MCAP log."""
        return self.out_dir / LOG_NAME

    @property
    def completed(self) -> bool:
        """Whether the program ran to its last setpoint: the run finished, or stopped after it (in
        the ramp back)."""
        stop = self.report["stop"]
        return bool(stop["finished"]) or int(stop["tick"]) > self.program_end + 1


def run_joint_program(
    run: RunFile,
    program_rad: NDArray[np.float64],
    out_dir: str | os.PathLike[str],
    *,
    name: str = "joints",
    actuators: Any = None,
    on_status: StatusCallback | None = None,
) -> JointRunResult:
    """Ramp from the actuators' angles to ``program_rad[0]``, play ``program_rad`` ((N, 6) rad, one
    row a tick at the run file's rate), ramp back; write ``run.mcap`` and ``report.json`` into
    ``out_dir``.

    Parameters
    ----------
    run : RunFile
        The robot (model robot, actuators, rate, mode, safety limits); its trajectory, controller
        and tracker are not used.
    program_rad : ndarray, shape (N, 6)
        Joint setpoints, rad.
    actuators : object, optional
        A Python actuator driver instance to use in place of the run file's ``[actuators]``.

    Raises
    ------
    RunError
        The robot does not answer or reports a fault, or the runtime refused the program
        (``infeasible_joint_setpoint``: a setpoint of the program or its ramps beyond a joint limit
        or assembling no platform pose; nothing moved).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    driver = load_driver(run.actuators) if actuators is None else actuators
    program = np.asarray(program_rad, dtype=np.float64)
    start = read_start_state(driver)
    speed = RAMP_SPEED_FRACTION * run.max_joint_speed_rad_s
    ramp_in = joint_ramp(start, program[0], speed, run.rate_hz)
    ramp_out = joint_ramp(program[-1], start, speed, run.rate_hz)
    setpoints = np.vstack([ramp_in[:-1], program, ramp_out[1:]])
    first, last = len(ramp_in) - 1, len(ramp_in) - 2 + len(program)
    metadata = {"joint_program": name, "program_start_tick": first, "program_end_tick": last}
    with controlled_run(
        run, driver, setpoints, out, metadata=metadata, program="joints", on_status=on_status
    ) as ended:
        result = JointRunResult(name, out, start, first, last, ended.report, ended.signal)
        document = {
            "program": name,
            "source": run.source,
            "rate_hz": run.rate_hz,
            "mode": run.mode,
            "program_start_tick": first,
            "program_end_tick": last,
            "completed": result.completed,
            "signal": ended.signal,
            "unfinished_logs": [os.fspath(path) for path in ended.unfinished_logs],
            "report": ended.report,
        }
        (out / "report.json").write_text(json.dumps(json_nulls(document), indent=2) + "\n")
    return result
