"""Synthetic calibration data from a known truth: what the tracker would read on the as-built robot.

The robot is driven to the plan's actuator angles (computed with the nominal model); the truth
robot's FK gives the pose it really takes; the truth frames give the tracker reading, and seeded
Gaussian noise is added as the simulator's tracker does (independent per axis: σ on x, y, z and on
alpha, beta, gamma). The noise-free tracker poses are kept as ``true_poses`` for validation.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from ..errors import CalibrationError, InvalidInputError
from ..robot.robot import Robot
from ..robot.stewart import StewartRobot
from .frames import compose
from .measurements import Measurements
from .model import predict_platform
from .parameters import AnyRobot

__all__ = ["DEFAULT_MRAD_PER_MM", "synthesize", "with_zero_offsets"]

DEFAULT_MRAD_PER_MM = 0.05 / 0.03
"""Angle noise (mrad) per position noise (mm) when only the latter is given: the C-Track of the
scenario presets (0.03 mm, 0.05 mrad)."""


def synthesize(
    truth: AnyRobot,
    angles: ArrayLike,
    *,
    noise_mm: float = 0.0,
    noise_mrad: float | None = None,
    tracker_pose: ArrayLike | None = None,
    target_pose: ArrayLike | None = None,
    angle_noise_deg: float = 0.0,
    seed: int = 0,
    source: str = "<synthetic>",
) -> Measurements:
    """Measurements of the ``truth`` robot driven to ``angles``.

    Parameters
    ----------
    truth : Robot or StewartRobot
        The as-built robot (e.g. ``thesis-as-built``).
    angles : array_like, shape (N, 6)
        Actuator angles the robot is driven to, rad (a plan's angles).
    noise_mm : float
        Tracker noise σ on x, y, z, mm.
    noise_mrad : float, optional
        Tracker noise σ on alpha, beta, gamma, mrad; default ``noise_mm * DEFAULT_MRAD_PER_MM``.
    tracker_pose : array_like, shape (6,), optional
        True pose of the base frame in the tracker frame, m and rad; default identity.
    target_pose : array_like, shape (6,), optional
        True pose of the tracked target in the platform frame, m and rad; default identity.
    angle_noise_deg : float
        σ of the noise on the recorded angles (potentiometers), deg (a 6-RSS robot; 0 for struts).
    seed : int
        Seed of the noise.

    Raises
    ------
    CalibrationError
        ``unexplained_data``: the truth robot's FK fails for some angles.
    """
    rotation = noise_mm * DEFAULT_MRAD_PER_MM if noise_mrad is None else noise_mrad
    for name, value in (
        ("noise_mm", noise_mm),
        ("noise_mrad", rotation),
        ("angle_noise_deg", angle_noise_deg),
    ):
        if not (np.isfinite(value) and value >= 0):
            raise InvalidInputError(f"{name} must be a finite number >= 0, got {value}")
    theta = np.atleast_2d(np.asarray(angles, dtype=np.float64))
    platform = predict_platform(truth, theta)
    failed = np.flatnonzero(~np.isfinite(platform).all(axis=1))
    if failed.size:
        raise CalibrationError(
            f"the truth robot '{truth.name}' has no pose for the angles of row(s) {failed[:5].tolist()}; "
            "plan poses nearer home",
            code="unexplained_data",
        )
    tracker = np.zeros(6) if tracker_pose is None else np.asarray(tracker_pose, dtype=np.float64)
    target = np.zeros(6) if target_pose is None else np.asarray(target_pose, dtype=np.float64)
    true_poses = compose(tracker, compose(platform, target))
    rng = np.random.default_rng(seed)
    sigma = np.array([*(3 * [noise_mm * 1e-3]), *(3 * [rotation * 1e-3])])
    measured = true_poses + rng.standard_normal(true_poses.shape) * sigma
    recorded = theta + rng.standard_normal(theta.shape) * np.radians(angle_noise_deg)
    unit = "m" if isinstance(truth, StewartRobot) else "rad"
    return Measurements.from_arrays(recorded, measured, true_poses=true_poses, source=source, joint_unit=unit)


def with_zero_offsets(robot: Robot, max_deg: float, seed: int = 0) -> tuple[Robot, np.ndarray]:
    """``robot`` with seeded potentiometer zero offsets: each ``theta0_i`` moved by U(-max, max) deg.

    Returns the robot (named ``<name>+zero-offsets``) and the six offsets, rad. These are the
    offsets the simulator's plant draws (``zero_offset_max_deg``), and what ``theta0`` calibrates.
    """
    if not (np.isfinite(max_deg) and max_deg >= 0):
        raise InvalidInputError(f"max_deg must be a finite number >= 0, got {max_deg}")
    offsets = np.radians(np.random.default_rng(seed).uniform(-max_deg, max_deg, len(robot.spec.legs)))
    legs = tuple(
        dataclasses.replace(leg, theta0_rad=leg.theta0_rad + float(offset))
        for leg, offset in zip(robot.spec.legs, offsets, strict=True)
    )
    spec = dataclasses.replace(robot.spec, name=f"{robot.name}+zero-offsets", legs=legs)
    return Robot(spec), offsets
