"""The calibration itself: register the frames, then fit the geometry by robust least squares.

1. **Frames with the nominal geometry.** FK of the nominal robot gives a platform pose per
   measurement; the tracker frame is registered on them by the Kabsch fit of the positions
   (SciPy ``Rotation.align_vectors``), then both frames are refined by least squares on the full
   pose error (12 parameters). This is the "before" model: the ruler geometry with frames aligned,
   as the thesis aligned them by probing.
2. **Geometry and frames together**, on the closure residuals of :mod:`parapose.calibrate.model`
   (IK, no FK inside the objective), over the parameters the structure makes observable
   (:func:`parapose.calibrate.plan.structural_free`; the rest are held at nominal) with
   ``scipy.optimize.least_squares`` (trust-region reflective): first with a linear loss from the
   nominal geometry, then twice with the robust loss (default ``cauchy``) whose scale is 3 robust
   standard deviations (1.4826 · median |r|) of the previous pass's residuals, so that outliers (a
   mis-tracked frame) lose their pull while ordinary noise is fitted by least squares. The Cauchy
   loss redescends (an outlier's influence falls to zero); ``soft_l1`` and ``huber`` only bound it,
   which on a 40-pose plan leaves about 0.1 mm of a 5 mm outlier in the fit. Starting from the
   least-squares solution keeps the non-convex loss in the right basin.

Parameter standard deviations come from ``s² (JᵀJ)⁻¹`` at the solution (``s²`` the residual variance).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from ..errors import CalibrationError
from .frames import compose, pose_error
from .identifiability import Identifiability, analyse, require_full_rank
from .measurements import Measurements
from .model import MeasurementModel, predict_platform
from .parameters import AnyRobot, ParameterSpace
from .plan import require_enough_poses, structural_free
from .validation import PoseErrors, Validation, pose_errors

__all__ = ["LOSSES", "CalibrationResult", "calibrate", "register_frames"]

LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
"""The robust losses of ``scipy.optimize.least_squares``."""
_MAD_TO_SIGMA = 1.4826
_ROBUST_SCALE_SIGMAS = 3.0
_MIN_F_SCALE = 1e-9
_ROBUST_PASSES = 2

Progress = Callable[[str, int, float], None]
"""``progress(stage, evaluations, cost)``: called at every Jacobian evaluation of the solver."""


def _pose_scale(robot: AnyRobot) -> NDArray[np.float64]:
    """Per axis, SI to scaled units: 1/mm for positions, platform radius/mm for angles."""
    return np.array([1.0, 1.0, 1.0, *(3 * [robot.platform_radius])]) / 1e-3


def register_frames(
    nominal: AnyRobot, angles: NDArray[np.float64], measured: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The frames ``(tracker, target)`` that best explain the measurements with the nominal geometry.

    Raises
    ------
    CalibrationError
        ``unexplained_data``: the nominal FK fails on some angles; ``degenerate_plan``: the
        measured positions are (nearly) collinear, so the tracker frame's rotation is undefined.
    """
    platform = predict_platform(nominal, angles)
    failed = np.flatnonzero(~np.isfinite(platform).all(axis=1))
    if failed.size:
        raise CalibrationError(
            f"measurement(s) {failed[:5].tolist()}: the nominal robot '{nominal.name}' has no pose for "
            "these actuator angles (FK fails); check the angle units and that the data belong to this robot",
            code="unexplained_data",
        )
    model_points = platform[:, :3] - platform[:, :3].mean(axis=0)
    tracker_points = measured[:, :3] - measured[:, :3].mean(axis=0)
    spread = np.linalg.svd(model_points, compute_uv=False)
    if spread.size < 2 or spread[1] < 1e-6:
        raise CalibrationError(
            "the measured positions lie on a line (or a point): the tracker frame's orientation is not "
            "determined; measure poses spread in x, y and z",
            code="degenerate_plan",
        )
    rotation, _ = Rotation.align_vectors(tracker_points, model_points)
    offset = measured[:, :3].mean(axis=0) - rotation.apply(platform[:, :3].mean(axis=0))
    start = np.concatenate([offset, rotation.as_euler("xyz"), np.zeros(6)])
    scale = _pose_scale(nominal)

    def residual(frames: NDArray[np.float64]) -> NDArray[np.float64]:
        predicted = compose(frames[:6], compose(platform, frames[6:]))
        return (pose_error(predicted, measured) * scale).ravel()

    fit = least_squares(residual, start, x_scale=np.tile(1.0 / scale, 2), xtol=1e-14, ftol=1e-14, gtol=1e-14)
    return fit.x[:6].copy(), fit.x[6:].copy()


@dataclass(frozen=True)
class CalibrationResult:
    """The outcome of :func:`calibrate`.

    Attributes
    ----------
    nominal : AnyRobot
        The starting ("ruler") model.
    robot : AnyRobot
        The calibrated robot: a normal robot (``robot.to_toml()`` writes its file).
    space : ParameterSpace
        The parameters (names, units, scales).
    start_values, values : ndarray, shape (P,)
        Parameters (SI) before (nominal geometry, registered frames) and after calibration.
    std_si : ndarray, shape (P,)
        One-sigma uncertainty of each estimated parameter, SI; NaN for fixed ones.
    free : ndarray of bool, shape (P,)
        Which parameters were estimated.
    identifiability : Identifiability
        Singular values of the data's identification Jacobian, what was fixed and why.
    fit_before, fit_after : PoseErrors
        Pose errors on the calibration data themselves (a fit, not a validation).
    residuals_before, residuals_after : ndarray, shape (N, 6)
        Closure residuals in scaled units (mm equivalents), for the figures.
    loss : str
        The robust loss used in the second stage.
    f_scale : float
        Its scale, scaled units (mm equivalents).
    evaluations : int
        Residual evaluations of both stages.
    converged : bool
        Whether the solver stopped on a tolerance (not on the evaluation limit).
    message : str
        The solver's message.
    source : str
        Where the measurements came from.
    """

    nominal: AnyRobot
    robot: AnyRobot
    space: ParameterSpace
    start_values: NDArray[np.float64]
    values: NDArray[np.float64]
    std_si: NDArray[np.float64]
    free: NDArray[np.bool_]
    identifiability: Identifiability
    fit_before: PoseErrors
    fit_after: PoseErrors
    residuals_before: NDArray[np.float64]
    residuals_after: NDArray[np.float64]
    loss: str
    f_scale: float
    evaluations: int
    converged: bool
    message: str
    source: str = "<arrays>"
    samples: int = field(default=0)

    @property
    def tracker_pose(self) -> NDArray[np.float64]:
        """Calibrated pose of the base frame in the tracker frame (6,), m and rad."""
        return self.space.frames(self.values)[0]

    @property
    def target_pose(self) -> NDArray[np.float64]:
        """Calibrated pose of the tracked target in the platform frame (6,), m and rad."""
        return self.space.frames(self.values)[1]

    def predict(self, angles: ArrayLike) -> NDArray[np.float64]:
        """Tracker poses (N, 6) the calibrated model predicts for actuator angles (N, 6) rad."""
        return MeasurementModel(self.space, angles, np.zeros((1, 6))).predict(self.values, angles)

    def validate(self, data: Measurements, reference: str | None = None) -> Validation:
        """Before/after pose errors on (held-out) measurements.

        ``reference`` is ``"true"`` (needs ``data.true_poses``) or ``"measured"``; default: true
        poses when the data carry them, else the measured ones.
        """
        use_true = data.true_poses is not None if reference is None else reference == "true"
        if use_true and data.true_poses is None:
            raise CalibrationError(
                f"{data.source}: no true poses (true_x_mm ...) to validate against; use reference='measured'",
                code="no_true_poses",
            )
        poses = data.true_poses if use_true and data.true_poses is not None else data.poses
        start = self.space.frames(self.start_values)
        before = pose_errors(self.nominal, *start, data.angles, poses, "before")
        after = pose_errors(self.robot, self.tracker_pose, self.target_pose, data.angles, poses, "after")
        return Validation(before, after, "true" if use_true else "measured", data.samples, self.noise_rms)

    @property
    def noise_rms(self) -> NDArray[np.float64]:
        """The tracker noise, RMS per axis (6,), m and rad, estimated from the fit's pose errors.

        The RMS of the calibrated model's errors on the calibration data, corrected for the
        parameters fitted to them (``sqrt(6N / (6N - P))``).
        """
        equations = 6 * self.samples
        correction = np.sqrt(equations / max(equations - int(self.free.sum()), 1))
        return np.asarray(self.fit_after.rms * correction, dtype=np.float64)

    def parameter_rows(self) -> list[dict[str, Any]]:
        """Per parameter: name, unit, start, calibrated, change, one-sigma, estimated or fixed.

        ``start`` is the nominal value for the geometry and the registered value for the frames (the
        frames have no nominal value); units are ``unit`` (mm or deg).
        """
        rows = []
        for i, parameter in enumerate(self.space.parameters):
            start = parameter.to_unit(self.start_values[i])
            value = parameter.to_unit(self.values[i])
            rows.append(
                {
                    "name": parameter.name,
                    "unit": parameter.unit,
                    "start": start,
                    "calibrated": value,
                    "change": value - start,
                    "std": parameter.to_unit(self.std_si[i]) if self.free[i] else None,
                    "estimated": bool(self.free[i]),
                }
            )
        return rows

    def to_toml(self) -> str:
        """The calibrated robot file (docs/robot-file.md)."""
        return self.robot.to_toml()

    def frames_toml(self) -> str:
        """The two calibrated frames as TOML (mm, deg): ``[tracker_to_base]`` and ``[platform_to_target]``."""

        def table(pose: NDArray[np.float64]) -> str:
            position = ", ".join(repr(float(v)) for v in pose[:3] * 1e3)
            orientation = ", ".join(repr(float(v)) for v in np.degrees(pose[3:]))
            return f"position_mm = [{position}]\norientation_deg = [{orientation}]\n"

        return (
            "# Frames identified by parapose calibrate (mm, deg; R = Rz(gamma) Ry(beta) Rx(alpha)).\n"
            "# tracker_to_base: the pose of the robot's base frame in the tracker frame;\n"
            "# platform_to_target: the pose of the tracked target in the platform frame.\n"
            "# A tracker reading M corresponds to the platform pose tracker_to_base^-1 . M . "
            "platform_to_target^-1.\n\n"
            f"[tracker_to_base]\n{table(self.tracker_pose)}\n[platform_to_target]\n{table(self.target_pose)}"
        )


def _solve(
    fun: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    jac: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    z0: NDArray[np.float64],
    loss: str,
    f_scale: float,
    max_evaluations: int,
    stage: str,
    progress: Progress | None,
) -> Any:
    evaluations = [0]

    def counted_jac(z: NDArray[np.float64]) -> NDArray[np.float64]:
        evaluations[0] += 1
        matrix = jac(z)
        if progress is not None:
            progress(stage, evaluations[0], 0.5 * float(np.sum(fun(z) ** 2)))
        return matrix

    return least_squares(
        fun,
        z0,
        jac=counted_jac,
        loss=cast(Literal["linear", "soft_l1", "huber", "cauchy", "arctan"], loss),  # one of LOSSES
        f_scale=f_scale,
        method="trf",
        x_scale=1.0,
        xtol=1e-10,
        ftol=1e-10,
        gtol=1e-10,
        max_nfev=max_evaluations,
    )


def calibrate(
    nominal: AnyRobot,
    angles: ArrayLike,
    poses: ArrayLike,
    *,
    fix: Sequence[str] = (),
    loss: str = "cauchy",
    max_evaluations: int = 100,
    progress: Progress | None = None,
    source: str = "<arrays>",
) -> CalibrationResult:
    """Identify the as-built geometry and the two frames from (actuator angles, tracker pose) pairs.

    Parameters
    ----------
    nominal : AnyRobot
        The starting model (e.g. the "ruler" robot); its axes, limits, home and branches are kept.
    angles : array_like, shape (N, 6)
        Measured actuator angles, rad.
    poses : array_like, shape (N, 6)
        Measured tracker poses of the target in the tracker frame, m and rad.
    fix : sequence of str
        Parameters to hold at nominal besides the unobservable ones (names as in
        :mod:`parapose.calibrate.parameters`, e.g. ``["a[1].z", "theta0[2]"]``).
    loss : str
        Robust loss of the second stage, one of :data:`LOSSES` (default ``"cauchy"``; ``"linear"``:
        plain least squares).
    max_evaluations : int
        Residual evaluations per stage at most.
    progress : callable(stage, evaluations, cost), optional
        Called at each solver iteration.
    source : str
        Where the data came from, for messages.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    CalibrationError
        ``mismatched_rows``, ``too_few_poses``, ``degenerate_plan`` (the data leave a parameter
        combination unobservable: named), ``unexplained_data``, ``unknown_parameter``.
    InvalidInputError
        Arrays of the wrong shape or with NaN.
    """
    if loss not in LOSSES:
        raise CalibrationError(f"unknown loss {loss!r}; use one of {', '.join(LOSSES)}", code="unknown_loss")
    data = Measurements.from_arrays(angles, poses, source=source)
    space = ParameterSpace(nominal)
    forced = space.index(list(fix))
    free = structural_free(space, fix)
    require_enough_poses(data.samples, int(free.sum()), f"the calibration data ({source})")
    tracker, target = register_frames(nominal, data.angles, data.poses)
    start = space.with_frames(space.values(), tracker, target)
    model = MeasurementModel(space, data.angles, data.poses)
    model.set_weights(start)
    everything = np.arange(len(space))
    analysis = analyse(model.jacobian(start, everything), space.names, forced, free=free)
    require_full_rank(analysis, f"the calibration data ({source}, {data.samples} poses)")
    free_index = np.flatnonzero(free)
    scale = space.scale_si[free_index]

    def values_of(z: NDArray[np.float64]) -> NDArray[np.float64]:
        values = start.copy()
        values[free_index] += scale * z
        return values

    def fun(z: NDArray[np.float64]) -> NDArray[np.float64]:
        return model.residuals(values_of(z))

    def jac(z: NDArray[np.float64]) -> NDArray[np.float64]:
        return model.jacobian(values_of(z), free_index)

    residuals_before = fun(np.zeros(free_index.size)).reshape(-1, 6)
    first = _solve(
        fun, jac, np.zeros(free_index.size), "linear", 1.0, max_evaluations, "least squares", progress
    )
    evaluations = int(first.nfev)
    final, f_scale = first, 1.0
    if loss != "linear":
        model.set_weights(values_of(first.x))
        # The scale comes from the residuals of the previous pass; the second pass takes it from the
        # robust fit itself, whose residuals an outlier no longer inflates.
        for _ in range(_ROBUST_PASSES):
            median = float(np.median(np.abs(fun(final.x))))
            f_scale = max(_ROBUST_SCALE_SIGMAS * _MAD_TO_SIGMA * median, _MIN_F_SCALE)
            final = _solve(fun, jac, final.x, loss, f_scale, max_evaluations, loss, progress)
            evaluations += int(final.nfev)
    values = values_of(final.x)
    residuals_after = fun(final.x)
    robot = space.robot(
        values,
        name=f"{nominal.name}-calibrated",
        description=(
            f"{nominal.name} calibrated by parapose calibrate from {data.samples} measurements "
            f"({source}); {free_index.size} parameters estimated, {len(space) - free_index.size} "
            f"held at nominal ({', '.join(analysis.fixed)}). Nominal description: {nominal.description}"
        ),
    )
    std = np.full(len(space), np.nan)
    dof = residuals_after.size - free_index.size
    if dof > 0:
        jacobian = jac(final.x)
        variance = float(residuals_after @ residuals_after) / dof
        try:
            covariance = np.linalg.inv(jacobian.T @ jacobian) * variance
            std[free_index] = np.sqrt(np.clip(np.diag(covariance), 0.0, None)) * scale
        except np.linalg.LinAlgError:
            pass
    start_tracker, start_target = space.frames(start)
    return CalibrationResult(
        nominal=nominal,
        robot=robot,
        space=space,
        start_values=start,
        values=values,
        std_si=std,
        free=free,
        identifiability=analysis,
        fit_before=pose_errors(nominal, start_tracker, start_target, data.angles, data.poses, "before"),
        fit_after=pose_errors(robot, *space.frames(values), data.angles, data.poses, "after"),
        residuals_before=residuals_before,
        residuals_after=residuals_after.reshape(-1, 6),
        loss=loss,
        f_scale=f_scale,
        evaluations=evaluations,
        converged=bool(final.status > 0),
        message=str(final.message),
        source=source,
        samples=data.samples,
    )
