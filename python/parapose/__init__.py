"""Parapose: real-time pose control of 6-DOF parallel robots.

The public API, in SI units (m, rad, s):

- :class:`Robot` — a validated robot (``Robot.preset("thesis")``, ``Robot.from_toml(path)``) with
  its kinematics: ``ik``, ``fk``, ``jacobian``, ``condition_number``, ``singularity``,
  ``check_trajectory``, ``workspace``; :class:`StewartRobot` — the same for a 6-UPS Stewart
  platform (``StewartRobot.preset("linuxcnc-hexapod")``), joint values strut readings in m.
- :mod:`parapose.sim.trajectory` — trajectories: the thesis's, CSV files, jerk-limited moves.
- :mod:`parapose.actuators` — the linear and nonlinear BLDC models behind the PD servo, and
  their responses.
- :func:`simulate` / :func:`simulate_batch` — the closed-loop digital twin on a :class:`Scenario`
  (presets: :func:`list_scenarios`; controllers: :func:`list_controllers`), giving a
  :class:`SimulationResult` with the signals, the status and the metrics.
- :mod:`parapose.protocol` — the wire formats: the thesis ASCII tracker frame, the pose and
  actuator datagrams (``docs/wire-formats.md``).
- Typed errors, all subclasses of :class:`ParaposeError`.

The names load on first use (PEP 562): ``import parapose`` itself imports nothing heavy, so the
``parapose`` command starts at once and a Ctrl-C while it starts lands in its own handling (one line,
exit 130) rather than in NumPy's import.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from . import actuators
    from ._core import __version__
    from .errors import (
        ForwardKinematicsError,
        InvalidInputError,
        ParaposeError,
        ProtocolError,
        RobotConfigError,
        ScenarioError,
        SingularPoseError,
        UnreachablePoseError,
    )
    from .robot.feasibility import TrajectoryFailure, TrajectoryReport
    from .robot.results import Assessment, FkResult, IkResult, SingularityReport
    from .robot.robot import Robot
    from .robot.robot_file import RobotSpec, preset_names
    from .robot.stewart import StewartRobot
    from .robot.workspace import Workspace, WorkspaceSlice
    from .sim.controller_file import list_controllers
    from .sim.result import SimulationResult
    from .sim.scenario import Scenario, list_scenarios
    from .sim.simulation import simulate, simulate_batch
    from .sim.trajectory import (
        Trajectory,
        jerk_limited_move,
        load_trajectory_csv,
        thesis_names,
        thesis_trajectory,
    )

_WHERE = {
    "actuators": "",
    "__version__": "_core",
    **dict.fromkeys(("RobotSpec", "preset_names"), "robot.robot_file"),
    **dict.fromkeys(
        (
            "ForwardKinematicsError",
            "InvalidInputError",
            "ParaposeError",
            "ProtocolError",
            "RobotConfigError",
            "ScenarioError",
            "SingularPoseError",
            "UnreachablePoseError",
        ),
        "errors",
    ),
    **dict.fromkeys(("TrajectoryFailure", "TrajectoryReport"), "robot.feasibility"),
    **dict.fromkeys(("Assessment", "FkResult", "IkResult", "SingularityReport"), "robot.results"),
    "Robot": "robot.robot",
    "StewartRobot": "robot.stewart",
    "list_controllers": "sim.controller_file",
    **dict.fromkeys(("Scenario", "list_scenarios"), "sim.scenario"),
    "SimulationResult": "sim.result",
    **dict.fromkeys(("simulate", "simulate_batch"), "sim.simulation"),
    **dict.fromkeys(
        ("Trajectory", "jerk_limited_move", "load_trajectory_csv", "thesis_names", "thesis_trajectory"),
        "sim.trajectory",
    ),
    **dict.fromkeys(("Workspace", "WorkspaceSlice"), "robot.workspace"),
}
"""Public name → the submodule that defines it (``""``: the name is the submodule)."""

__all__ = [
    "Assessment",
    "FkResult",
    "ForwardKinematicsError",
    "IkResult",
    "InvalidInputError",
    "ParaposeError",
    "ProtocolError",
    "Robot",
    "RobotConfigError",
    "RobotSpec",
    "Scenario",
    "ScenarioError",
    "SimulationResult",
    "SingularPoseError",
    "SingularityReport",
    "StewartRobot",
    "Trajectory",
    "TrajectoryFailure",
    "TrajectoryReport",
    "UnreachablePoseError",
    "Workspace",
    "WorkspaceSlice",
    "__version__",
    "actuators",
    "jerk_limited_move",
    "list_controllers",
    "list_scenarios",
    "load_trajectory_csv",
    "preset_names",
    "simulate",
    "simulate_batch",
    "thesis_names",
    "thesis_trajectory",
]


def __getattr__(name: str) -> Any:
    """Import the submodule of a public name on first use and keep the name in the package."""
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = importlib.import_module(f".{where or name}", __name__)
    if where:
        value = getattr(value, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
