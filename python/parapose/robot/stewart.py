"""The 6-UPS (Stewart–Gough) robot: geometry and kinematics behind one object, NumPy in and out.

A :class:`StewartRobot` wraps the validated Rust model (``parapose._core.UpsModel``). Poses are
``(x, y, z, alpha, beta, gamma)`` in m and rad with ``R = Rz(gamma) Ry(beta) Rx(alpha)``, as for
:class:`~parapose.robot.robot.Robot`; **joint values are strut readings in m** (``joint_unit ==
"m"``): ``q_i = |p + R a_i - B_i| + o_i``, LinuxCNC's genhexkins convention. Every method takes one
sample, shape ``(6,)``, or a batch, shape ``(N, 6)``, and returns the same leading shape.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._arrays import MAX_ABS_VALUE, as_rows, as_vector
from ..errors import ForwardKinematicsError, InvalidInputError, RobotConfigError, UnreachablePoseError
from .results import FK_STATUS_NAMES, SINGULARITY_NAMES, FkResult, UpsAssessment, ups_assessment
from .ups_file import (
    UpsRobotSpec,
    load_ups_preset,
    load_ups_robot_file,
    parse_ups_robot_toml,
    ups_spec_to_toml,
    ups_toml_key,
)

__all__ = ["StewartRobot", "UpsTrajectoryReport"]

_LISTED_SAMPLES = 5
_NAN_AXIS = (math.nan, math.nan, math.nan)


def _config_error(error: _core.ModelError, source: str) -> RobotConfigError:
    """The robot-file error of a core ``ModelError``: the file's key, and the leg counted from 1."""
    code, leg, field, message = error.args
    key = ups_toml_key(field)
    path = key if leg is None or field in ("home", "tool") else f"legs[{leg}].{key}"
    detail = message.split(": ", 1)[1] if ": " in message else message
    where = path if leg is None else f"{path} (leg {leg + 1})"
    return RobotConfigError(f"{where}: {detail}", field=path, source=source, code=code)


def _describe_failure(reason: str, value: float, limit: float) -> str:
    """A failure's value against its limit, in the units people read (mm, deg, mm/s)."""
    if reason == "outside_stroke":
        return f"strut reading {value * 1e3:.3f} mm past its stroke end {limit * 1e3:.3f} mm"
    if reason in ("base_cone", "platform_cone"):
        joint = "base" if reason == "base_cone" else "platform"
        angle_deg, limit_deg = math.degrees(value), math.degrees(limit)
        return f"{joint} joint tilted {angle_deg:.3f} deg, past its cone limit {limit_deg:.3f} deg"
    if reason == "joint_speed":
        return f"strut speed {value * 1e3:.3f} mm/s, above {limit * 1e3:.3f} mm/s"
    if reason == "ill_conditioned":
        return f"condition number {value:.4g}, above {limit:.4g}"
    if reason == "time_not_increasing":
        return f"time {value:.6g} s not after {limit:.6g} s"
    return "a value is NaN or infinite"


@dataclass(frozen=True)
class UpsTrajectoryReport:
    """The feasibility of a whole trajectory on a 6-UPS robot.

    Attributes
    ----------
    samples : int
        Samples checked.
    first_failure : tuple or None
        ``(sample, leg (1-based) or None, reason, value, limit)`` of the first failing sample
        (value and limit in m, rad, m/s or s), ``None`` when feasible.
    failing_samples : int
        Samples that fail any check.
    worst_stroke_margin_m, worst_base_cone_rad, worst_platform_cone_rad, worst_condition, max_joint_speed_m_s
        ``(value, sample)`` of the worst values over the trajectory.
    """

    samples: int
    first_failure: tuple[int, int | None, str, float, float] | None
    failing_samples: int
    worst_stroke_margin_m: tuple[float, int]
    worst_base_cone_rad: tuple[float, int]
    worst_platform_cone_rad: tuple[float, int]
    worst_condition: tuple[float, int]
    max_joint_speed_m_s: tuple[float, int]

    @property
    def feasible(self) -> bool:
        """True when no sample failed."""
        return self.first_failure is None

    def describe(self) -> str:
        """One line: feasible, or the first failure with its sample, leg and limit."""
        if self.first_failure is None:
            return f"feasible: {self.samples} samples within the strokes and cone limits"
        sample, leg, reason, value, limit = self.first_failure
        where = f"sample {sample}" + (f", leg {leg}" if leg is not None else "")
        return (
            f"{self.failing_samples} of {self.samples} samples infeasible; first: {where}: "
            f"{_describe_failure(reason, value, limit)} ({reason})"
        )

    def raise_if_infeasible(self) -> None:
        """Raise :class:`~parapose.UnreachablePoseError` naming the first failing sample, leg and limit."""
        if self.first_failure is not None:
            sample, leg, _, _, _ = self.first_failure
            raise UnreachablePoseError(
                self.describe()
                + "; move the trajectory into the workspace or change the limits in the robot file",
                samples=[sample],
                legs=[(leg,)] if leg is not None else [()],
            )


class StewartRobot:
    """A 6-UPS (Stewart–Gough) parallel robot: its validated geometry and its kinematics.

    Examples
    --------
    >>> import parapose
    >>> robot = parapose.StewartRobot.preset("linuxcnc-hexapod")
    >>> q = robot.ik(robot.home)              # (6,) m: the struts, 755.558-755.567 mm
    >>> pose = robot.fk(q)                    # (6,) m and rad
    """

    kind = "ups"
    """The robot kind of its file (``[robot] kind``)."""
    joint_unit = "m"
    """The unit of a joint value: a strut reading."""

    def __init__(self, spec: UpsRobotSpec) -> None:
        self._spec = spec
        legs = spec.legs

        def rows(attr: str) -> NDArray[np.float64]:
            return np.array([getattr(leg, attr) for leg in legs], dtype=np.float64)

        def axes(attr: str) -> NDArray[np.float64]:
            values = [getattr(leg, attr) for leg in legs]
            return np.array([_NAN_AXIS if axis is None else axis for axis in values], dtype=np.float64)

        try:
            self._model = _core.UpsModel(
                rows("base_joint_m"),
                rows("platform_joint_m"),
                rows("strut_offset_m"),
                rows("stroke_m"),
                rows("base_cone_limit_rad"),
                rows("platform_cone_limit_rad"),
                axes("base_neutral_axis"),
                axes("platform_neutral_axis"),
                np.array(spec.home, dtype=np.float64),
                None if spec.tool is None else np.array(spec.tool, dtype=np.float64),
            )
        except _core.ModelError as error:
            raise _config_error(error, spec.source) from None

    @classmethod
    def preset(cls, name: str) -> StewartRobot:
        """The built-in 6-UPS robot ``name`` (see :func:`parapose.robot.ups_file.ups_preset_names`)."""
        return cls(load_ups_preset(name))

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> StewartRobot:
        """The robot described by the ``kind = "ups"`` TOML file at ``path`` (``docs/robot-file.md``)."""
        return cls(load_ups_robot_file(path))

    @classmethod
    def from_toml_string(cls, text: str, source: str = "<string>") -> StewartRobot:
        """The robot described by TOML ``text``."""
        return cls(parse_ups_robot_toml(text, source))

    def to_toml(self) -> str:
        """The robot file (TOML, mm and deg) that rebuilds this robot."""
        return ups_spec_to_toml(self._spec)

    @property
    def spec(self) -> UpsRobotSpec:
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
        return f"StewartRobot({self.name!r}, source={self._spec.source!r})"

    @property
    def home(self) -> NDArray[np.float64]:
        """Home pose, shape (6,), m and rad."""
        return self._model.home

    @property
    def tool(self) -> NDArray[np.float64] | None:
        """Tool frame relative to the platform frame, shape (6,), or None."""
        return self._model.tool

    @property
    def base_joints(self) -> NDArray[np.float64]:
        """Base joints ``B_i``, shape (6, 3), m."""
        return self._model.base_joints

    @property
    def platform_joints(self) -> NDArray[np.float64]:
        """Platform joints ``a_i`` in the platform frame, shape (6, 3), m."""
        return self._model.platform_joints

    @property
    def strut_offsets(self) -> NDArray[np.float64]:
        """Strut offsets ``o_i``, shape (6,), m."""
        return self._model.strut_offsets

    @property
    def strokes(self) -> NDArray[np.float64]:
        """Strokes ``(q_min, q_max)``, shape (6, 2), m."""
        return self._model.strokes

    @property
    def cone_limits(self) -> NDArray[np.float64]:
        """Cone limits, shape (6, 2): base joint, platform joint, rad."""
        return np.column_stack([self._model.base_cone_limits, self._model.platform_cone_limits])

    @property
    def platform_radius(self) -> float:
        """Mean distance of the platform joints from the platform origin, m."""
        return self._model.platform_radius

    def platform_points(self, pose: ArrayLike) -> NDArray[np.float64]:
        """Platform joints ``A_i = p + R a_i`` in the base frame at ``pose`` (6,), shape (6, 3), m."""
        return self._model.platform_points(as_vector(pose, 6, "pose"))

    def ik_details(
        self, poses: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.uint8]]:
        """IK of poses (6,) or (N, 6) with every detail, always (N, 6): strut readings (m), base and
        platform cone angles (rad), per-leg status (index into ``UPS_LEG_STATUS_NAMES``)."""
        rows, _ = as_rows(poses, 6, "poses")
        return self._model.ik(rows)

    def ik(self, poses: ArrayLike, strict: bool = True) -> Any:
        """Strut readings for platform poses.

        Parameters
        ----------
        poses : array_like, shape (6,) or (N, 6)
            Poses, m and rad.
        strict : bool
            With True, raise when a pose puts a strut outside its stroke or a passive joint past its
            cone. With False, return NaN rows for those poses and a boolean mask of the good ones.

        Returns
        -------
        joints : ndarray, shape (6,) or (N, 6)
            Strut readings, m.
        ok : ndarray of bool, shape () or (N,)
            Only with ``strict=False``.

        Raises
        ------
        InvalidInputError
            Wrong shape; with ``strict=True`` NaN or infinite values.
        UnreachablePoseError
            With ``strict=True``: the first samples and legs, each with its value and limit.
        """
        if strict:
            # The fast path (as Robot.ik's): a float64 (6,) pose or C-contiguous (N, 6) poses,
            # checked and solved in one call; None for anything else, which the batch path below
            # then returns or refuses with its error.
            joints = self._model.ik_strict(poses, MAX_ABS_VALUE)
            if joints is not None:
                return joints
        return self._ik_batch(poses, strict)

    def _ik_batch(self, poses: ArrayLike, strict: bool) -> Any:
        """:meth:`ik` through the batch call: every input, every check, every error."""
        rows, single = as_rows(poses, 6, "poses")
        joints, _, _, status = self.ik_details(rows)
        ok = (status == 0).all(axis=1)
        if strict and not ok.all():
            bad = np.flatnonzero(~ok)
            if (status[bad] == 4).any():
                raise InvalidInputError(
                    f"poses: sample(s) {bad[(status[bad] == 4).any(axis=1)][:_LISTED_SAMPLES].tolist()} "
                    "contain NaN or infinite values; give finite poses (m, rad)"
                )
            first = self.check_trajectory(rows[bad[:1]]).first_failure
            assert first is not None  # the IK refused this pose, so its check does
            _, leg, reason, value, limit = first
            raise UnreachablePoseError(
                f"{bad.size} of {rows.shape[0]} pose(s) are outside the strokes or cone limits (first: "
                f"sample {bad[0]}, leg {leg}: {_describe_failure(reason, value, limit)}); move the poses "
                "into the workspace",
                samples=bad.tolist(),
                legs=[tuple(int(leg) + 1 for leg in np.flatnonzero(status[s])) for s in bad],
            )
        if not strict:
            joints[~ok] = np.nan
            return (joints[0], ok[0]) if single else (joints, ok)
        return joints[0] if single else joints

    def fk(self, joints: ArrayLike, guess: ArrayLike | None = None, strict: bool = True) -> Any:
        """Platform poses for strut readings, by damped Newton verified with IK.

        Parameters
        ----------
        joints : array_like, shape (6,) or (N, 6)
            Strut readings, m. A batch is a trajectory: each solve starts from the previous result.
        guess : array_like, shape (6,), optional
            Starting pose of the (first) solve, m and rad; default the home pose.
        strict : bool
            With True, raise when a reading is outside its stroke or a solve fails. With False,
            return NaN rows and a mask.

        Raises
        ------
        InvalidInputError
            Wrong shape, NaN, or (``strict``) a reading outside its stroke (``outside_stroke``).
        ForwardKinematicsError
            With ``strict=True``: the status of the first failing sample and all failing indices.
        """
        rows, single = as_rows(joints, 6, "joints")
        start = self._model.home if guess is None else as_vector(guess, 6, "guess")
        strokes = self.strokes
        outside = ((rows < strokes[:, 0]) | (rows > strokes[:, 1])) & np.isfinite(rows)
        if strict and outside.any():
            sample = int(np.flatnonzero(outside.any(axis=1))[0])
            leg = int(np.flatnonzero(outside[sample])[0])
            low, high = strokes[leg] * 1e3
            raise InvalidInputError(
                f"joints: sample {sample}, leg {leg + 1}: {rows[sample, leg] * 1e3:.3f} mm is outside its "
                f"stroke [{low:.3f}, {high:.3f}] mm; give strut readings within the stroke (stroke_mm in "
                "the robot file)",
                code="outside_stroke",
            )
        poses, iterations, status = self._model.fk(rows, start)
        ok = (status == 0) & ~outside.any(axis=1)
        if strict and not ok.all():
            failed = np.flatnonzero(~ok)
            name = FK_STATUS_NAMES[int(status[failed[0]])]
            if name == "non_finite_input":
                raise InvalidInputError(
                    f"joints: sample(s) {failed[:_LISTED_SAMPLES].tolist()} are not finite"
                )
            raise ForwardKinematicsError(
                f"forward kinematics failed for {failed.size} of {rows.shape[0]} sample(s) (first: sample "
                f"{failed[0]}, status {name}, after {int(iterations[failed[0]])} iterations); give a guess "
                "near the expected pose (e.g. the previous pose) or check the readings",
                status=name,
                samples=failed.tolist(),
            )
        poses[~ok] = np.nan
        if not strict:
            return (poses[0], ok[0]) if single else (poses, ok)
        return poses[0] if single else poses

    def fk_details(self, joints: ArrayLike, guess: ArrayLike | None = None) -> FkResult:
        """FK of strut readings (6,) or (N, 6) m as a trajectory (each solve from the previous result,
        the first from ``guess``, default home), always (N, ...): poses, iterations and status per
        sample, nothing raised for a failed solve (the stroke is not checked: see :meth:`fk`)."""
        rows, _ = as_rows(joints, 6, "joints")
        start = self._model.home if guess is None else as_vector(guess, 6, "guess")
        return FkResult(*self._model.fk(rows, start))

    def jacobian(self, pose: ArrayLike) -> NDArray[np.float64]:
        """``dq/dpose`` at ``pose``, shape (6, 6): m/m for x, y, z, m/rad for alpha, beta, gamma."""
        return self._jacobians(pose)[0]

    def line_jacobian(self, pose: ArrayLike) -> NDArray[np.float64]:
        """The struts' lines at ``pose``, shape (6, 6): rows ``[n_i, (R a_i) x n_i]``, ``q' = L (v, w)``."""
        return self._jacobians(pose)[1]

    def _jacobians(self, pose: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        try:
            return self._model.jacobians(as_vector(pose, 6, "pose"))
        except _core.KinematicsError as error:
            raise InvalidInputError(
                f"pose: {error.args[-1]}; give a finite pose with struts of non-zero length"
            ) from None

    def condition_number(self, poses: ArrayLike) -> Any:
        """Condition number of ``dq/dpose`` (rotations scaled by the platform radius): a float for a
        (6,) pose, an (N,) array for (N, 6) poses."""
        rows, single = as_rows(poses, 6, "poses")
        condition = self._model.assess(rows)[4]
        return float(condition[0]) if single else condition

    def assess(self, poses: ArrayLike) -> UpsAssessment:
        """Strut IK, cone angles, per-leg margins (nearest limit as a fraction of its range) and the
        conditioning of poses (6,) or (N, 6), always (N, ...): see :class:`UpsAssessment`."""
        rows, _ = as_rows(poses, 6, "poses")
        return ups_assessment(self._model.assess(rows), self.strokes, self.cone_limits)

    def singularity(self, pose: ArrayLike, parallel_condition: float = 1e6) -> tuple[str, float]:
        """``(kind, condition)``: ``"parallel"`` when the scaled line Jacobian's condition number
        reaches ``parallel_condition``, else ``"none"`` (a strut has no serial singularity)."""
        try:
            kind, condition = self._model.singularity(as_vector(pose, 6, "pose"), parallel_condition)
        except _core.KinematicsError as error:
            raise InvalidInputError(f"pose: {error.args[-1]}") from None
        return SINGULARITY_NAMES[kind], float(condition)

    def check_trajectory(
        self,
        poses: ArrayLike,
        times: ArrayLike | None = None,
        *,
        max_condition: float = math.inf,
        max_joint_speed: float = math.inf,
    ) -> UpsTrajectoryReport:
        """Check a whole trajectory against the strokes, the cone limits, the conditioning and
        (with ``times``, s) the strut speed (m/s), before anything moves."""
        rows, _ = as_rows(poses, 6, "poses")
        time_array = None
        if times is not None:
            time_array = np.ascontiguousarray(times, dtype=np.float64)
            if time_array.shape != (rows.shape[0],):
                raise InvalidInputError(
                    f"times: expected shape ({rows.shape[0]},) (one per pose), got {time_array.shape}"
                )
        raw = self._model.check_trajectory(rows, time_array, max_condition, max_joint_speed)
        failure = raw["first_failure"]
        if failure is not None:
            sample, leg, reason, value, limit = failure
            failure = (sample, None if leg is None else leg + 1, reason, value, limit)
        return UpsTrajectoryReport(
            samples=rows.shape[0],
            first_failure=failure,
            failing_samples=raw["failing_samples"],
            worst_stroke_margin_m=raw["worst_stroke_margin"],
            worst_base_cone_rad=raw["worst_base_cone"],
            worst_platform_cone_rad=raw["worst_platform_cone"],
            worst_condition=raw["worst_condition"],
            max_joint_speed_m_s=raw["max_joint_speed"],
        )
