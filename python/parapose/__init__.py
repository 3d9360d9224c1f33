"""Parapose: real-time pose control of 6-DOF parallel robots.

The public API, in SI units (m, rad, s):

- :class:`Robot` — a validated robot (``Robot.preset("thesis")``, ``Robot.from_toml(path)``) with
  its kinematics: ``ik``, ``fk``, ``jacobian``, ``condition_number``, ``singularity``,
  ``check_trajectory``, ``workspace``.
- :mod:`parapose.trajectory` — trajectories: the thesis's, CSV files, jerk-limited moves.
- :mod:`parapose.actuators` — the linear and nonlinear BLDC models behind the PD servo, and
  their responses.
- :func:`simulate` / :func:`simulate_batch` — the closed-loop digital twin on a :class:`Scenario`
  (presets: :func:`list_scenarios`; controllers: :func:`list_controllers`), giving a
  :class:`SimulationResult` with the signals, the status and the metrics.
- :mod:`parapose.protocol` — the wire formats: the thesis ASCII tracker frame, the pose and
  actuator datagrams (``docs/wire-formats.md``).
- Typed errors, all subclasses of :class:`ParaposeError`.
"""

from . import actuators
from ._core import __version__
from .config import RobotSpec, preset_names
from .errors import (
    ForwardKinematicsError,
    InvalidInputError,
    ParaposeError,
    ProtocolError,
    RobotConfigError,
    SingularPoseError,
    UnreachablePoseError,
)
from .feasibility import TrajectoryFailure, TrajectoryReport
from .robot import Assessment, FkResult, IkResult, Robot, SingularityReport
from .scenario import Scenario, ScenarioError, list_controllers, list_scenarios
from .simulation import SimulationResult, simulate, simulate_batch
from .trajectory import Trajectory, jerk_limited_move, load_trajectory_csv, thesis_names, thesis_trajectory
from .workspace import Workspace, WorkspaceSlice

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
