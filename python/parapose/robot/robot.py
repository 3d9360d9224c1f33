"""The robot: geometry and kinematics behind one object, NumPy in and out, SI units.

A :class:`Robot` wraps the validated Rust model (``parapose._core.RobotModel``). Poses are
``(x, y, z, alpha, beta, gamma)`` in m and rad with ``R = Rz(gamma) Ry(beta) Rx(alpha)``; joint
angles are rad. Every method takes one sample, shape ``(6,)``, or a batch, shape ``(N, 6)``, and
returns the same leading shape.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._arrays import MAX_ABS_VALUE, as_rows, as_vector
from ..errors import (
    ForwardKinematicsError,
    InvalidInputError,
    RobotConfigError,
    SingularPoseError,
    UnreachablePoseError,
)
from .feasibility import TrajectoryReport
from .results import (
    FK_STATUS_NAMES,
    SINGULARITY_NAMES,
    Assessment,
    FkResult,
    IkResult,
    SingularityReport,
)
from .robot_file import RobotSpec, load_preset, load_robot_file, parse_robot_toml, spec_to_toml, toml_key
from .workspace import Workspace, sample_workspace

__all__ = ["Robot"]

_LISTED_SAMPLES = 5


def _config_error(error: _core.ModelError, source: str) -> RobotConfigError:
    """The robot-file error of a core ``ModelError``: the file's key, and the leg counted from 1."""
    code, leg, field, message = error.args
    key = toml_key(field)
    # Home and tool are robot-level keys even when one leg is the cause.
    path = key if leg is None or field in ("home", "tool") else f"legs[{leg}].{key}"
    detail = message.split(": ", 1)[1] if ": " in message else message
    where = path if leg is None else f"{path} (leg {leg + 1})"
    return RobotConfigError(f"{where}: {detail}", field=path, source=source, code=code)


class Robot:
    """A 6-RSS parallel robot: its validated geometry and its kinematics.

    Build one with :meth:`preset`, :meth:`from_toml` or :meth:`from_toml_string`.

    Examples
    --------
    >>> import parapose
    >>> robot = parapose.Robot.preset("thesis")
    >>> theta = robot.ik(robot.home)          # (6,) rad, zero at home
    >>> pose = robot.fk(theta)                # (6,) m and rad
    """

    def __init__(self, spec: RobotSpec) -> None:
        self._spec = spec
        legs = spec.legs
        try:
            self._model = _core.RobotModel(
                np.array([leg.base_joint_m for leg in legs], dtype=np.float64),
                np.array([leg.crank_axis for leg in legs], dtype=np.float64),
                np.array([leg.crank_reference for leg in legs], dtype=np.float64),
                np.array([leg.theta0_rad for leg in legs], dtype=np.float64),
                np.array([leg.l_z_m for leg in legs], dtype=np.float64),
                np.array([leg.l_bt_m for leg in legs], dtype=np.float64),
                np.array([leg.l_at_m for leg in legs], dtype=np.float64),
                np.array([leg.platform_joint_m for leg in legs], dtype=np.float64),
                np.array([leg.joint_limits_rad for leg in legs], dtype=np.float64),
                np.array([leg.ik_branch for leg in legs], dtype=np.int8),
                np.array(spec.home, dtype=np.float64),
                None if spec.tool is None else np.array(spec.tool, dtype=np.float64),
            )
        except _core.ModelError as error:
            raise _config_error(error, spec.source) from None

    # ----------------------------------------------------------------------------------------
    # Construction and description

    @classmethod
    def preset(cls, name: str) -> Robot:
        """The built-in robot ``name`` (see :func:`parapose.robot.robot_file.preset_names`)."""
        return cls(load_preset(name))

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Robot:
        """The robot described by the TOML file at ``path`` (format: ``docs/robot-file.md``)."""
        return cls(load_robot_file(path))

    @classmethod
    def from_toml_string(cls, text: str, source: str = "<string>") -> Robot:
        """The robot described by TOML ``text``."""
        return cls(parse_robot_toml(text, source))

    def to_toml(self) -> str:
        """The robot file (TOML, mm and deg) that rebuilds this robot."""
        return spec_to_toml(self._spec)

    @property
    def spec(self) -> RobotSpec:
        """The description this robot was built from."""
        return self._spec

    @property
    def name(self) -> str:
        """The robot's name."""
        return self._spec.name

    @property
    def description(self) -> str:
        """Free-text description from the robot file."""
        return self._spec.description

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, source={self._spec.source!r})"

    @property
    def home(self) -> NDArray[np.float64]:
        """Home pose, shape (6,), m and rad."""
        return self._model.home

    @property
    def tool(self) -> NDArray[np.float64] | None:
        """Tool frame relative to the platform frame, shape (6,), m and rad; or None."""
        return self._model.tool

    @property
    def base_joints(self) -> NDArray[np.float64]:
        """Base joint centres ``B_i``, shape (6, 3), m."""
        return self._model.base_joints

    @property
    def platform_joints(self) -> NDArray[np.float64]:
        """Platform joints ``a_i`` in the platform frame, shape (6, 3), m."""
        return self._model.platform_joints

    @property
    def crank_axes(self) -> NDArray[np.float64]:
        """Unit crank axes ``u_i``, shape (6, 3)."""
        return self._model.crank_axes

    @property
    def crank_references(self) -> NDArray[np.float64]:
        """Unit directions ``e1_i`` from which crank angles are measured, shape (6, 3)."""
        return self._model.crank_references

    @property
    def crank_lengths(self) -> NDArray[np.float64]:
        """Crank lengths ``L_BT``, shape (6,), m."""
        return self._model.crank_lengths

    @property
    def coupler_lengths(self) -> NDArray[np.float64]:
        """Coupler lengths ``L_AT``, shape (6,), m."""
        return self._model.coupler_lengths

    @property
    def crank_offsets(self) -> NDArray[np.float64]:
        """Crank plane offsets ``L_z`` along the axes, shape (6,), m."""
        return self._model.crank_offsets

    @property
    def theta0(self) -> NDArray[np.float64]:
        """Crank directions at zero actuator angle, shape (6,), rad."""
        return self._model.theta0

    @property
    def joint_limits(self) -> NDArray[np.float64]:
        """Actuator angle limits, shape (6, 2), rad (columns min, max)."""
        return self._model.joint_limits

    @property
    def ik_branch(self) -> NDArray[np.int8]:
        """Resolved IK branch per leg, shape (6,): +1 or -1."""
        return self._model.ik_branch

    @property
    def platform_radius(self) -> float:
        """Mean platform-joint radius, m: the length that scales rotations in conditioning."""
        return float(self._model.platform_radius)

    # ----------------------------------------------------------------------------------------
    # Geometry at a configuration

    def platform_points(self, pose: ArrayLike) -> NDArray[np.float64]:
        """Platform joints ``A_i = p + R a_i`` in the base frame at ``pose`` (6,), shape (6, 3), m."""
        return self._model.platform_points(as_vector(pose, 6, "pose"))

    def crank_tips(self, theta: ArrayLike) -> NDArray[np.float64]:
        """Crank tips ``T_i`` in the base frame for actuator angles ``theta`` (6,) rad; (6, 3) m."""
        return self._model.crank_tips(as_vector(theta, 6, "theta"))

    # ----------------------------------------------------------------------------------------
    # Inverse kinematics

    def ik_details(self, poses: ArrayLike) -> IkResult:
        """IK of poses (6,) or (N, 6) with per-leg angles, margins and status, always (N, 6)."""
        rows, _ = as_rows(poses, 6, "poses")
        angles, margins, status = self._model.ik(rows)
        return IkResult(angles, margins, status)

    def ik(self, poses: ArrayLike, strict: bool = True) -> Any:
        """Actuator angles for platform poses.

        Parameters
        ----------
        poses : array_like, shape (6,) or (N, 6)
            Poses, m and rad.
        strict : bool
            With True, raise when any pose cannot be reached within the joint limits. With False,
            return NaN rows for those poses and a boolean mask of the good ones.

        Returns
        -------
        theta : ndarray, shape (6,) or (N, 6)
            Actuator angles, rad in (-pi, pi].
        ok : ndarray of bool, shape () or (N,)
            Only with ``strict=False``: True where the row is valid.

        Raises
        ------
        InvalidInputError
            Wrong shape or dtype; with ``strict=True`` also NaN/inf in a pose.
        UnreachablePoseError
            With ``strict=True``: the offending sample indices and legs.
        """
        if strict:
            # The fast path: a float64 (6,) pose or C-contiguous (N, 6) poses, checked and solved in
            # one call; None for anything else (another input, a value to refuse, a leg not ok),
            # which the batch path below then returns or refuses with its error.
            angles = self._model.ik_strict(poses, MAX_ABS_VALUE)
            if angles is not None:
                return angles
        return self._ik_batch(poses, strict)

    def _ik_batch(self, poses: ArrayLike, strict: bool) -> Any:
        """:meth:`ik` through the batch call: every input, every check, every error."""
        rows, single = as_rows(poses, 6, "poses")
        angles, _, status = self._model.ik(rows)
        ok = (status == 0).all(axis=1)
        if strict and not ok.all():
            bad = np.flatnonzero(~ok)
            nonfinite = bad[(status[bad] == 3).any(axis=1)]
            if nonfinite.size:
                raise InvalidInputError(
                    f"poses: sample(s) {nonfinite[:_LISTED_SAMPLES].tolist()} contain NaN or infinite "
                    f"values; give finite poses (m, rad)"
                )
            raise self._unreachable_error(rows, angles, status, bad)
        if not strict:
            angles[~ok] = np.nan
            return (angles[0], ok[0]) if single else (angles, ok)
        return angles[0] if single else angles

    def _unreachable_error(
        self,
        rows: NDArray[np.float64],
        angles: NDArray[np.float64],
        status: NDArray[np.uint8],
        bad: NDArray[np.intp],
    ) -> UnreachablePoseError:
        legs = [tuple(int(leg) + 1 for leg in np.flatnonzero(status[s] != 0)) for s in bad]
        limits_deg = np.degrees(self.joint_limits)
        parts = []
        for sample, sample_legs in zip(bad[:_LISTED_SAMPLES], legs[:_LISTED_SAMPLES], strict=True):
            reasons = []
            for leg in sample_legs:
                if status[sample, leg - 1] == 1:
                    lo, hi = limits_deg[leg - 1]
                    reasons.append(
                        f"leg {leg} needs {np.degrees(angles[sample, leg - 1]):.2f} deg, "
                        f"outside its limits [{lo:.1f}, {hi:.1f}] deg"
                    )
                elif status[sample, leg - 1] == 4:
                    reasons.append(
                        f"leg {leg} would close on the other side of its crank plane (a mirrored assembly "
                        f"the robot cannot reach)"
                    )
                else:
                    reasons.append(f"leg {leg} cannot reach it")
            pose_mm_deg = np.concatenate([rows[sample, :3] * 1e3, np.degrees(rows[sample, 3:])])
            parts.append(
                f"sample {sample} {np.round(pose_mm_deg, 3).tolist()} (mm, deg): " + "; ".join(reasons)
            )
        more = f" and {bad.size - _LISTED_SAMPLES} more" if bad.size > _LISTED_SAMPLES else ""
        message = (
            f"{bad.size} of {rows.shape[0]} pose(s) are not reachable within the joint limits: "
            + " | ".join(parts)
            + more
            + ". Move the poses into the workspace (see `parapose workspace`) or widen the joint limits."
        )
        return UnreachablePoseError(message, samples=bad.tolist(), legs=legs)

    # ----------------------------------------------------------------------------------------
    # Forward kinematics

    def fk_details(
        self,
        theta: ArrayLike,
        guess: ArrayLike | None = None,
        chained: bool = True,
        max_iterations: int = 50,
        tolerance_m: float = 1e-14,
        verify_tolerance_rad: float | None = None,
    ) -> FkResult:
        """FK of angle sets (6,) or (N, 6) with per-sample iterations and status, always (N,).

        Parameters
        ----------
        theta : array_like, shape (6,) or (N, 6)
            Actuator angles, rad.
        guess : array_like, shape (6,), optional
            Starting pose, m and rad; default the home pose.
        chained : bool
            True: a trajectory, each solve starting from the extrapolation of the previous three
            solutions (sequential). False: independent solves from ``guess`` (all cores for
            N >= 4096).
        max_iterations : int
            Newton steps at most per solve.
        tolerance_m : float
            Converged when every leg-length error is at most this, m.
        verify_tolerance_rad : float, optional
            How closely ``IK(pose)`` must reproduce ``theta``, rad; default
            ``max(1e-9, 1e3 * tolerance_m)`` (a leg-length error moves an angle by about
            25 rad/m on this robot, more near a serial singularity).
        """
        rows, _ = as_rows(theta, 6, "theta")
        start = self._model.home if guess is None else as_vector(guess, 6, "guess")
        if not max_iterations >= 1:
            raise InvalidInputError(f"max_iterations: must be >= 1, got {max_iterations}")
        if not tolerance_m > 0:
            raise InvalidInputError(f"tolerance_m: must be > 0, got {tolerance_m}")
        verify = max(1e-9, 1e3 * tolerance_m) if verify_tolerance_rad is None else verify_tolerance_rad
        if not verify > 0:
            raise InvalidInputError(f"verify_tolerance_rad: must be > 0, got {verify_tolerance_rad}")
        poses, iterations, status = self._model.fk(
            rows, start, chained, int(max_iterations), float(tolerance_m), float(verify)
        )
        return FkResult(poses, iterations, status)

    def _outside_limits(self, rows: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Per sample and leg, shape (N, 6): a finite angle outside the joint limits (NaN and
        infinities are reported as such)."""
        limits = self.joint_limits
        return ((rows < limits[:, 0]) | (rows > limits[:, 1])) & np.isfinite(rows)

    def _limits_error(self, rows: NDArray[np.float64], outside: NDArray[np.bool_]) -> InvalidInputError:
        samples = np.flatnonzero(outside.any(axis=1))
        sample = int(samples[0])
        leg = int(np.flatnonzero(outside[sample])[0])
        low, high = np.degrees(self.joint_limits[leg])
        where = f"sample {sample}, " if rows.shape[0] > 1 else ""
        count = f" ({samples.size} of {rows.shape[0]} samples are)" if rows.shape[0] > 1 else ""
        return InvalidInputError(
            f"theta: {where}leg {leg + 1}: {np.degrees(rows[sample, leg]):.6g} deg is outside its joint "
            f"limits [{low:g}, {high:g}] deg{count}; forward kinematics is defined within them only (an "
            "angle is not taken modulo 360 deg): give angles within the limits, or widen joint_limits_deg "
            "in the robot file",
            code="outside_joint_limits",
        )

    def check_joint_limits(self, theta: ArrayLike) -> None:
        """Refuse actuator angles (6,) or (N, 6), rad, outside the joint limits.

        Raises
        ------
        InvalidInputError
            ``outside_joint_limits``, naming the first sample and leg, the angle and the limits.
        """
        rows, _ = as_rows(theta, 6, "theta")
        outside = self._outside_limits(rows)
        if outside.any():
            raise self._limits_error(rows, outside)

    def fk(self, theta: ArrayLike, guess: ArrayLike | None = None, strict: bool = True) -> Any:
        """Platform poses for actuator angles, by Newton–Raphson verified with IK.

        Parameters
        ----------
        theta : array_like, shape (6,) or (N, 6)
            Actuator angles, rad. A batch is treated as a trajectory: each solve warm-starts from
            the previous results.
        guess : array_like, shape (6,), optional
            Starting pose of the (first) solve, m and rad; default the home pose.
        strict : bool
            With True, raise when any solve fails. With False, return NaN rows and a mask.

        Returns
        -------
        poses : ndarray, shape (6,) or (N, 6)
            Poses, m and rad (angles in (-pi, pi]).
        ok : ndarray of bool, shape () or (N,)
            Only with ``strict=False``: True where the solve converged and was verified.

        Raises
        ------
        InvalidInputError
            Wrong shape or dtype; with ``strict=True`` also NaN/inf angles and angles outside the
            joint limits (``outside_joint_limits``; with ``strict=False`` such samples are NaN and
            not ok); a non-finite guess; ``out_of_range`` for a value beyond 1e6.
        ForwardKinematicsError
            With ``strict=True``: the status of the first failing sample and all failing indices.
        """
        if strict:
            # The per-call fast path (as in :meth:`ik`): None unless one float64 (6,) set of angles
            # (and guess) within range and limits converged.
            pose = self._model.fk_one(theta, guess, MAX_ABS_VALUE)
            if pose is not None:
                return pose
        return self._fk_batch(theta, guess, strict)

    def _fk_batch(self, theta: ArrayLike, guess: ArrayLike | None, strict: bool) -> Any:
        """:meth:`fk` through the batch call: every input, every check, every error."""
        rows, single = as_rows(theta, 6, "theta")
        start = self._model.home if guess is None else as_vector(guess, 6, "guess")
        outside = self._outside_limits(rows)
        if strict and outside.any():
            raise self._limits_error(rows, outside)
        poses, iterations, status = self._model.fk(rows, start)
        if not strict and outside.any():
            poses[outside.any(axis=1)] = np.nan
            status = np.where(outside.any(axis=1), np.maximum(status, 1), status)
        if strict and status.any():
            failed = np.flatnonzero(status)
            if (status[failed] == 1).any():
                nonfinite = failed[status[failed] == 1]
                raise InvalidInputError(
                    f"theta: sample(s) {nonfinite[:_LISTED_SAMPLES].tolist()} contain NaN or infinite "
                    f"values; give finite actuator angles (rad)"
                )
            name = FK_STATUS_NAMES[int(status[failed[0]])]
            raise ForwardKinematicsError(
                f"forward kinematics failed for {failed.size} of {rows.shape[0]} sample(s) "
                f"(first: sample {failed[0]}, status {name}, after {int(iterations[failed[0]])} "
                f"iterations). The angles may be outside the workspace or in another assembly mode; "
                f"give a guess near the expected pose (e.g. the previous pose) or check the angles.",
                status=name,
                samples=failed.tolist(),
            )
        if not strict:
            ok = status == 0
            return (poses[0], ok[0]) if single else (poses, ok)
        return poses[0] if single else poses

    # ----------------------------------------------------------------------------------------
    # Jacobians, conditioning, singularities

    def _checked(self, call: Any, pose: NDArray[np.float64]) -> Any:
        try:
            return call(pose)
        except _core.KinematicsError as error:
            code, leg, message = error.args
            if code == "serial_singularity":
                raise SingularPoseError(
                    f"{message}; the Jacobian is undefined here, move away from it"
                ) from None
            if code == "non_finite":
                raise InvalidInputError(
                    f"pose: {message} (a value is NaN, infinite, or so large that it overflows); "
                    f"give a pose in m and rad"
                ) from None
            raise UnreachablePoseError(
                f"{message}; the Jacobian needs a reachable pose", samples=[0], legs=[(leg + 1,)]
            ) from None

    def jacobian(self, pose: ArrayLike) -> NDArray[np.float64]:
        """The joint-rate Jacobian ``dtheta/dpose`` at ``pose``, shape (6, 6).

        Columns are x, y, z (rad/m) and alpha, beta, gamma (rad/rad, roll/pitch/yaw parameters).

        Raises
        ------
        UnreachablePoseError, SingularPoseError, InvalidInputError
        """
        # The per-call fast path (as in :meth:`ik`); the checked call decides everything else.
        joint_rates = self._model.jacobian_one(pose, MAX_ABS_VALUE)
        if joint_rates is not None:
            return joint_rates
        return self._jacobian_checked(pose)

    def _jacobian_checked(self, pose: ArrayLike) -> NDArray[np.float64]:
        """:meth:`jacobian` through the checked call: every input, every check, every error."""
        return self._checked(self._model.jacobians, as_vector(pose, 6, "pose"))[0]

    def platform_jacobian(self, pose: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The closure Jacobians at ``pose``: ``J_x = df/dpose`` (6, 6) and ``diag(J_theta)`` (6,).

        With ``f_i = |A_i - T_i|^2 - L_AT,i^2`` (m^2): ``dtheta/dpose = -J_theta^-1 J_x``.
        """
        _, platform, actuator = self._checked(self._model.jacobians, as_vector(pose, 6, "pose"))
        return platform, actuator

    def condition_number(self, poses: ArrayLike) -> Any:
        """Condition number of ``dtheta/dpose`` (rotations scaled by the platform radius).

        Returns a float for a (6,) pose, an (N,) array for (N, 6) poses; ``inf`` where a pose is
        unreachable or at a serial singularity.
        """
        rows, single = as_rows(poses, 6, "poses")
        condition = self._model.assess(rows)[3]
        return float(condition[0]) if single else condition

    def assess(self, poses: ArrayLike) -> Assessment:
        """IK detail and conditioning of poses (6,) or (N, 6), in one pass; always (N, ...)."""
        rows, _ = as_rows(poses, 6, "poses")
        return Assessment(*self._model.assess(rows))

    def singularity(
        self, pose: ArrayLike, serial_margin: float = 1e-6, parallel_condition: float = 1e6
    ) -> SingularityReport:
        """Classify the singularity of a reachable pose (serial, parallel, both or none)."""
        kind, legs, margin, condition = self._checked(
            lambda p: self._model.singularity(p, serial_margin, parallel_condition),
            as_vector(pose, 6, "pose"),
        )
        serial = tuple(i + 1 for i, flag in enumerate(legs) if flag)
        return SingularityReport(SINGULARITY_NAMES[kind], serial, float(margin), float(condition))

    # ----------------------------------------------------------------------------------------
    # Feasibility

    def check_trajectory(
        self,
        poses: ArrayLike,
        times: ArrayLike | None = None,
        *,
        min_margin: float = 0.0,
        max_condition: float = float("inf"),
        max_joint_speed: float = float("inf"),
    ) -> TrajectoryReport:
        """Check a whole trajectory before anything moves.

        Parameters
        ----------
        poses : array_like, shape (N, 6)
            The trajectory, m and rad.
        times : array_like, shape (N,), optional
            Sample times, s; enables the time-order and joint-speed checks.
        min_margin : float
            Smallest acceptable IK margin (distance to the serial singularity).
        max_condition : float
            Largest acceptable condition number of ``dtheta/dpose``.
        max_joint_speed : float
            Largest acceptable actuator speed, rad/s (needs ``times``).

        Returns
        -------
        TrajectoryReport
        """
        rows, _ = as_rows(poses, 6, "poses")
        time_array = None
        if times is not None:
            time_array = np.ascontiguousarray(times, dtype=np.float64)
            if time_array.shape != (rows.shape[0],):
                raise InvalidInputError(
                    f"times: expected shape ({rows.shape[0]},) (one per pose), got {time_array.shape}"
                )
        raw = self._model.check_trajectory(rows, time_array, min_margin, max_condition, max_joint_speed)
        return TrajectoryReport.from_core(raw, rows.shape[0], time_array)

    def workspace(self, **options: Any) -> Workspace:
        """Constant-orientation workspace slices; see :func:`parapose.robot.workspace.sample_workspace`."""
        return sample_workspace(self, **options)
