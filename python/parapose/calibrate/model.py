"""The measurement model: what the tracker should read for given actuator angles and geometry.

Two forms of the same model:

- **prediction** (:meth:`MeasurementModel.predict`): angles → FK of the candidate geometry → the
  two frames → the tracker pose. This is how the calibrated model is *used* and how it is validated.
- **closure residual** (:meth:`MeasurementModel.residuals`), which the solver minimises: for each
  measured tracker pose ``M`` the platform pose ``P = tracker⁻¹ ∘ M ∘ target⁻¹``, then the
  closed-form IK of the candidate geometry at ``P``, minus the measured angles (a 6-UPS robot:
  the strut lengths minus the readings). It needs no iterative FK (no convergence, no
  assembly-mode choice inside the objective, one vectorised IK call per evaluation), and it is
  exact: zero where the geometry explains the data. The joint residual is mapped to a pose-space
  residual by a fixed weight ``W = S · (dq/dpose)⁻¹`` per pose (``S`` scales rotations by the
  platform radius), so that to first order it *is* the tracker's pose error — the quantity the
  noise acts on — and the least-squares fit weighs poses as the FK residual would. Residuals are
  in scaled units (mm equivalents, see :mod:`parapose.calibrate.parameters`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import CalibrationError
from ..robot.stewart import StewartRobot
from .frames import compose, from_matrices, rotation_matrices, wrap_angle
from .parameters import AnyRobot, ParameterSpace

__all__ = ["MeasurementModel", "finite_difference_jacobian"]

UNREACHABLE_PENALTY = 1e3
"""Residual (scaled units: mm equivalents) of a leg that cannot reach its measured pose."""
_STEP_SCALED = 1e-4
"""Central-difference step, scaled units (0.1 µm, or the angle that moves a joint 0.1 µm)."""


def finite_difference_jacobian(
    function: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    x: NDArray[np.float64],
    columns: NDArray[np.intp],
    step: float = _STEP_SCALED,
) -> NDArray[np.float64]:
    """Central differences of ``function`` (a vector of M values) in the coordinates ``columns`` of x.

    Returns shape (M, len(columns)). The residuals are smooth polynomial-trigonometric functions,
    so the truncation error is ``O(step²)`` (about 1e-8 relative at the default step).
    """
    jac = np.empty((function(x).size, columns.size))
    for k, column in enumerate(columns):
        up, down = x.copy(), x.copy()
        up[column] += step
        down[column] -= step
        jac[:, k] = (function(up) - function(down)) / (2.0 * step)
    return jac


class MeasurementModel:
    """The tracker poses that a geometry and two frames predict, and the closure residuals.

    Parameters
    ----------
    space : ParameterSpace
        The parameters (names, scales, mapping to a robot).
    angles : array_like, shape (N, 6)
        Measured joint values: actuator angles, rad (6-RSS), or strut readings, m (6-UPS).
    measured : array_like, shape (N, 6)
        Measured tracker poses (the target in the tracker frame), m and rad.
    """

    def __init__(self, space: ParameterSpace, angles: ArrayLike, measured: ArrayLike) -> None:
        self.space = space
        self.angles = np.asarray(angles, dtype=np.float64)
        self.measured = np.asarray(measured, dtype=np.float64)
        self._weights: NDArray[np.float64] | None = None
        self._measured_rotation = rotation_matrices(self.measured[:, 3:])
        self._last_frames: bytes = b""
        self._last_platform = np.empty((0, 6))

    @property
    def samples(self) -> int:
        """Number of measurements N."""
        return int(self.angles.shape[0])

    # --- the model used forwards ------------------------------------------------------------------

    def predict(self, values_si: ArrayLike, angles: ArrayLike | None = None) -> NDArray[np.float64]:
        """Tracker poses (N, 6) predicted for ``angles`` (default the measured ones); NaN where FK fails.

        FK solves start from the home pose, each independently (the poses of a plan are scattered).
        """
        robot = self.space.robot(values_si)
        tracker, target = self.space.frames(values_si)
        theta = self.angles if angles is None else np.asarray(angles, dtype=np.float64)
        platform = predict_platform(robot, theta)
        return compose(tracker, compose(platform, target))

    def platform_poses(self, values_si: ArrayLike) -> NDArray[np.float64]:
        """The measured poses expressed as platform poses in the base frame: ``tracker⁻¹ ∘ M ∘ target⁻¹``."""
        tracker, target = self.space.frames(values_si)
        key = tracker.tobytes() + target.tobytes()
        if key != self._last_frames:  # most Jacobian columns move the geometry, not the frames
            tracker_rotation, target_rotation = rotation_matrices(tracker[3:]), rotation_matrices(target[3:])
            # P = tracker^-1 ∘ M ∘ target^-1: R = Rt^T RM Rg^T, p = Rt^T (pM - RM Rg^T pg - pt)
            rotation = tracker_rotation.T @ self._measured_rotation @ target_rotation.T
            offset = self._measured_rotation @ (target_rotation.T @ target[:3])
            position = (self.measured[:, :3] - offset - tracker[:3]) @ tracker_rotation
            self._last_platform = from_matrices(position, rotation)
            self._last_frames = key
        return self._last_platform.copy()

    # --- the residual the solver minimises --------------------------------------------------------

    def set_weights(self, values_si: ArrayLike) -> None:
        """Fix the pose-space weights ``W_i = S (dθ/dpose)⁻¹`` at the geometry ``values_si``.

        The Jacobian is taken at the pose this geometry gives the measured angles (FK), which is
        regular whenever FK succeeds, even if the measured pose itself is out of this geometry's reach;
        where FK fails, at the measured pose seen from the base frame.

        Raises
        ------
        CalibrationError
            ``unexplained_data``: neither pose is a regular pose of this geometry.
        """
        robot = self.space.robot(values_si)
        poses = predict_platform(robot, self.angles)
        failed = ~np.isfinite(poses).all(axis=1)
        poses[failed] = self.platform_poses(values_si)[failed]
        scale = np.array([1.0, 1.0, 1.0, *(3 * [robot.platform_radius])]) / 1e-3
        weights = np.empty((self.samples, 6, 6))
        for i, pose in enumerate(poses):
            try:
                weights[i] = scale[:, None] * np.linalg.inv(robot.jacobian(pose))
            except (ValueError, np.linalg.LinAlgError) as error:
                raise CalibrationError(
                    f"measurement {i}: robot '{robot.name}' has no regular pose for these angles and "
                    f"cannot reach the measured pose ({error}); check the units of the data, the "
                    "nominal robot and the initial frames",
                    code="unexplained_data",
                ) from None
        self._weights = weights

    def angle_residuals(self, values_si: ArrayLike) -> NDArray[np.float64]:
        """``IK(platform pose) - measured joint values`` (N, 6): rad, wrapped, NaN where a leg cannot
        reach (6-RSS); m, the strut lengths of the closed form (6-UPS: a strut always has a length,
        past its stroke or cone too)."""
        robot = self.space.robot(values_si)
        if isinstance(robot, StewartRobot):
            return np.asarray(robot.assess(self.platform_poses(values_si)).joints - self.angles)
        details = robot.ik_details(self.platform_poses(values_si))
        reachable = details.status <= 1  # ok, or outside the joint limits (which still has an angle)
        residual = wrap_angle(details.angles - self.angles)
        residual[~reachable | ~np.isfinite(details.angles)] = np.nan
        return residual

    def residuals(self, values_si: ArrayLike) -> NDArray[np.float64]:
        """Weighted closure residuals, flat (6N,), scaled units (mm equivalents).

        A leg that cannot reach its measured pose contributes :data:`UNREACHABLE_PENALTY`.
        """
        if self._weights is None:
            self.set_weights(values_si)
        assert self._weights is not None
        angle = self.angle_residuals(values_si)
        bad = ~np.isfinite(angle)
        pose = np.einsum("nij,nj->ni", self._weights, np.where(bad, 0.0, angle))
        pose[bad.any(axis=1)] = UNREACHABLE_PENALTY
        return pose.ravel()

    def jacobian(self, values_si: ArrayLike, free: NDArray[np.intp]) -> NDArray[np.float64]:
        """The identification Jacobian d residuals / d scaled parameters, shape (6N, len(free))."""
        x0 = np.asarray(values_si, dtype=np.float64)
        if self._weights is None:
            self.set_weights(x0)
        scale = self.space.scale_si

        def scaled(z: NDArray[np.float64]) -> NDArray[np.float64]:
            return self.residuals(x0 + scale * z)

        return finite_difference_jacobian(scaled, np.zeros(x0.size), free)


def predict_platform(robot: AnyRobot, angles: ArrayLike) -> NDArray[np.float64]:
    """Platform poses (N, 6) of ``robot`` for joint values (N, 6) (rad, or m for struts); independent
    FK solves from home, NaN where they fail."""
    joints = np.atleast_2d(np.asarray(angles, dtype=np.float64))
    if isinstance(robot, StewartRobot):  # its batch FK is a trajectory: solve each row from home
        solves = [robot.fk_details(row) for row in joints]
        poses = np.vstack([solve.poses for solve in solves]).reshape(-1, 6)
        poses[[not solve.ok[0] for solve in solves]] = np.nan
        return poses
    result = robot.fk_details(joints, chained=False)
    poses = result.poses.copy()
    poses[~result.ok] = np.nan
    return poses
