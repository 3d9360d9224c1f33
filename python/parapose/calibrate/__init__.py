"""Geometric calibration: identify the as-built robot and the tracker frames from measurements.

The thesis (§5.1) calibrated by hand, probing each link with the tracker; here the geometry is
fitted to (actuator angles, tracker pose) pairs. One concept per module:

- :mod:`~parapose.calibrate.parameters` — the parameter vector (per-leg lengths, ``theta0``, joint
  positions, the two frames) ↔ robot description, with scales;
- :mod:`~parapose.calibrate.frames` — rigid transforms as poses;
- :mod:`~parapose.calibrate.model` — the measurement model (FK prediction) and the IK closure
  residual the solver minimises;
- :mod:`~parapose.calibrate.identifiability` — singular values, unobservable combinations, what is fixed;
- :mod:`~parapose.calibrate.plan` — feasible, well-conditioned calibration poses (greedy D-optimal);
- :mod:`~parapose.calibrate.data` — measurements and their sources (CSV; the runtime's MCAP log);
- :mod:`~parapose.calibrate.logdata` — measurements from a run's MCAP log (still samples only);
- :mod:`~parapose.calibrate.synthesize` — measurements of a known truth robot, with tracker noise;
- :mod:`~parapose.calibrate.solve` — the robust least-squares fit (:func:`calibrate`);
- :mod:`~parapose.calibrate.validation` — before/after pose errors (the thesis's table 5.5);
- :mod:`~parapose.calibrate.figures` — residuals and singular values.

Examples
--------
>>> import parapose
>>> from parapose import calibrate as cal
>>> ruler = parapose.Robot.preset("thesis-ruler")
>>> plan = cal.plan_poses(ruler, 60, seed=1)                                   # doctest: +SKIP
>>> truth = parapose.Robot.preset("thesis-as-built")
>>> data = cal.synthesize(truth, plan.angles, noise_mm=0.03)                  # doctest: +SKIP
>>> result = cal.calibrate(ruler, data.angles, data.poses)                     # doctest: +SKIP
>>> result.robot.to_toml()                                                     # doctest: +SKIP
"""

from __future__ import annotations

from .data import read_measurements, register_source, write_measurements_csv
from .identifiability import Identifiability
from .measurements import Measurements
from .parameters import Parameter, ParameterSpace
from .plan import CalibrationPlan, PlanLimits, check_plan, plan_poses, read_plan_csv
from .solve import LOSSES, CalibrationResult, calibrate, register_frames
from .synthesize import synthesize, with_zero_offsets
from .validation import THESIS_TABLE_5_5_MM, PoseErrors, Validation

__all__ = [
    "LOSSES",
    "THESIS_TABLE_5_5_MM",
    "CalibrationPlan",
    "CalibrationResult",
    "Identifiability",
    "Measurements",
    "Parameter",
    "ParameterSpace",
    "PlanLimits",
    "PoseErrors",
    "Validation",
    "calibrate",
    "check_plan",
    "plan_poses",
    "read_measurements",
    "read_plan_csv",
    "register_frames",
    "register_source",
    "synthesize",
    "with_zero_offsets",
    "write_measurements_csv",
]
