"""The calibration parameter vector and its mapping to a robot description and two frames.

The vector holds, in this order (which is also the priority order of the identifiability analysis:
when a combination of parameters is unobservable, the *later* ones are fixed, see
:mod:`parapose.calibrate.identifiability`):

======================  ========  ===============================================================
names                   unit      meaning
======================  ========  ===============================================================
``tracker.x`` … ``.gamma``  mm, deg   pose of the robot's base frame in the tracker frame
``target.x`` … ``.gamma``   mm, deg   pose of the tracked target in the platform frame
``l_at[i]``             mm        coupler length of leg ``i`` (1..6)
``l_bt[i]``             mm        crank length
``theta0[i]``           deg       crank direction at zero actuator angle (the potentiometer zero)
``l_z[i]``              mm        crank-plane offset along the crank axis
``a[i].x|y|z``          mm        platform joint in the platform frame
``b[i].x|y``            mm        base joint in the base frame
``b[i].z``              mm        base joint height (exactly redundant with ``l_z[i]`` for a crank
                                  axis along z: always fixed then)
======================  ========  ===============================================================

A 6-UPS robot (:class:`~parapose.robot.stewart.StewartRobot`) has, after the same two frames, the
parameters of its struts, 7 per leg (42):

======================  ========  ===============================================================
``o[i]``                mm        strut offset: the strut reads ``|A_i - B_i| + o_i``
``a[i].x|y|z``          mm        platform (spherical) joint in the platform frame
``b[i].x|y|z``          mm        base (universal) joint in the base frame
======================  ========  ===============================================================

Its gauge freedoms are the frames': a rigid motion of all six base joints is a change of
``tracker`` (6 combinations), one of all six platform joints a change of ``target`` (6); so 12
joint coordinates are always held, the last ones in this order (the analysis names them).

Values are SI inside (m, rad). For the solver and the identifiability analysis every parameter is
*scaled* to a millimetre equivalent: lengths in mm, angles in units of ``1 mm / r`` rad with ``r``
the platform radius (a rotation of one unit moves a platform joint by about 1 mm), so that the
identification Jacobian is dimensionless and its singular values compare parameters fairly.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import CalibrationError
from ..robot.robot import Robot
from ..robot.robot_file import RobotSpec
from ..robot.stewart import StewartRobot
from ..robot.ups_file import UpsRobotSpec

__all__ = ["FRAME_AXES", "AnyRobot", "AnySpec", "Parameter", "ParameterSpace", "robot_of_spec"]

AnyRobot = Robot | StewartRobot
"""A robot of either kind: the 6-RSS ``Robot`` (joint values in rad) or the 6-UPS ``StewartRobot`` (m)."""
AnySpec = RobotSpec | UpsRobotSpec
"""The description of either kind."""


def robot_of_spec(spec: AnySpec) -> AnyRobot:
    """The validated robot of a description of either kind (``RobotConfigError`` for bad geometry)."""
    return StewartRobot(spec) if isinstance(spec, UpsRobotSpec) else Robot(spec)


FRAME_AXES = ("x", "y", "z", "alpha", "beta", "gamma")
"""The six components of a frame transform, as in a pose."""

_MM_M = 1e-3
_ANCHOR_LAST = (2, 4, 6, 1, 3, 5)
"""Order of the platform joints in the vector: legs 1, 3, 5 (about 120 deg apart) come last, so
that the joints held to fix the platform frame span a wide triangle rather than one 50 mm pair."""


@dataclass(frozen=True)
class Parameter:
    """One calibration parameter.

    Attributes
    ----------
    name : str
        ``"l_at[3]"``, ``"tracker.z"``, ``"a[2].x"`` (legs counted from 1).
    group : str
        ``tracker``, ``target``, ``l_at``, ``l_bt``, ``theta0``, ``l_z``, ``platform_joint``,
        ``base_joint`` (6-RSS); ``strut_offset``, ``platform_joint``, ``base_joint`` (6-UPS).
    leg : int or None
        1-based leg, None for the frames.
    angular : bool
        True for angles (reported in deg), False for lengths (reported in mm).
    """

    name: str
    group: str
    leg: int | None
    angular: bool

    @property
    def unit(self) -> str:
        """The reporting unit: ``"deg"`` or ``"mm"``."""
        return "deg" if self.angular else "mm"

    def to_unit(self, value_si: float) -> float:
        """An SI value (m or rad) in the reporting unit (mm or deg)."""
        return float(np.degrees(value_si)) if self.angular else float(value_si / _MM_M)


def _frame_parameters(group: str) -> list[Parameter]:
    return [Parameter(f"{group}.{axis}", group, None, index >= 3) for index, axis in enumerate(FRAME_AXES)]


def _strut_parameters(legs: int) -> list[Parameter]:
    params = [Parameter(f"o[{leg}]", "strut_offset", leg, False) for leg in range(1, legs + 1)]
    for leg in _ANCHOR_LAST:
        params += [Parameter(f"a[{leg}].{axis}", "platform_joint", leg, False) for axis in "xyz"]
    for leg in _ANCHOR_LAST:
        params += [Parameter(f"b[{leg}].{axis}", "base_joint", leg, False) for axis in "xyz"]
    return params


def _leg_parameters(legs: int) -> list[Parameter]:
    params: list[Parameter] = []
    for group, angular in (("l_at", False), ("l_bt", False), ("theta0", True), ("l_z", False)):
        params += [Parameter(f"{group}[{leg}]", group, leg, angular) for leg in range(1, legs + 1)]
    for leg in _ANCHOR_LAST:
        params += [Parameter(f"a[{leg}].{axis}", "platform_joint", leg, False) for axis in "xyz"]
    for leg in range(1, legs + 1):
        params += [Parameter(f"b[{leg}].{axis}", "base_joint", leg, False) for axis in "xy"]
    params += [Parameter(f"b[{leg}].z", "base_joint", leg, False) for leg in range(1, legs + 1)]
    return params


class ParameterSpace:
    """The calibration parameters of one nominal robot: names, scales, vector ↔ robot and frames.

    Parameters
    ----------
    nominal : Robot or StewartRobot
        The robot whose geometry is the starting point (e.g. the "ruler" model). Its crank axes,
        crank references, joint limits, home pose, tool frame and resolved IK branches (a 6-UPS
        robot: its strokes, cone limits and neutral axes) are kept in every robot built from a
        parameter vector.
    """

    def __init__(self, nominal: AnyRobot) -> None:
        self.nominal = nominal
        legs = len(nominal.spec.legs)
        self.struts = isinstance(nominal, StewartRobot)
        """True for a 6-UPS robot (joint values are strut readings, m)."""
        per_leg = _strut_parameters(legs) if self.struts else _leg_parameters(legs)
        self.parameters: tuple[Parameter, ...] = tuple(
            _frame_parameters("tracker") + _frame_parameters("target") + per_leg
        )
        self.names: tuple[str, ...] = tuple(p.name for p in self.parameters)
        self._index = {name: i for i, name in enumerate(self.names)}
        angle_scale = _MM_M / nominal.platform_radius
        #: SI value of one scaled unit per parameter, shape (P,): 1e-3 m, or 1e-3 / r rad.
        self.scale_si: NDArray[np.float64] = np.array(
            [angle_scale if p.angular else _MM_M for p in self.parameters]
        )
        self._branches = (
            [0] * legs if isinstance(nominal, StewartRobot) else [int(b) for b in nominal.ik_branch]
        )
        self._slices = {
            group: np.array([i for i, p in enumerate(self.parameters) if p.group == group])
            for group in dict.fromkeys(p.group for p in self.parameters)
        }

    def __len__(self) -> int:
        return len(self.parameters)

    def index(self, names: Sequence[str]) -> NDArray[np.intp]:
        """Positions of parameters by name.

        Raises
        ------
        CalibrationError
            ``unknown_parameter``: a name that is not a parameter (the message lists the forms).
        """
        unknown = [name for name in names if name not in self._index]
        if unknown:
            legs = "o[i], " if self.struts else "l_at[i], l_bt[i], theta0[i], l_z[i], "
            raise CalibrationError(
                f"unknown calibration parameter(s) {', '.join(map(repr, unknown))}; names of this "
                f"{'6-UPS' if self.struts else '6-RSS'} robot are tracker.x|y|z|alpha|beta|gamma, "
                f"target.<same>, {legs}a[i].x|y|z, b[i].x|y|z with legs i = 1..6",
                code="unknown_parameter",
            )
        return np.array([self._index[name] for name in names], dtype=np.intp)

    # --- vector ↔ robot ---------------------------------------------------------------------------

    def values(
        self, spec: AnySpec | None = None, tracker: ArrayLike | None = None, target: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """The SI parameter vector (P,) of a robot description and two frames (default identity).

        ``spec`` defaults to the nominal robot's; ``tracker`` and ``target`` are poses (6,), m and rad.
        """
        spec = self.nominal.spec if spec is None else spec
        frames = [np.zeros(6) if f is None else np.asarray(f, dtype=np.float64) for f in (tracker, target)]
        if isinstance(spec, UpsRobotSpec):
            struts = [
                [leg.strut_offset_m for leg in spec.legs],
                [c for leg in _ANCHOR_LAST for c in spec.legs[leg - 1].platform_joint_m],
                [c for leg in _ANCHOR_LAST for c in spec.legs[leg - 1].base_joint_m],
            ]
            return np.concatenate([*frames, *(np.asarray(v, dtype=np.float64) for v in struts)])
        legs = spec.legs
        per_leg = [
            [leg.l_at_m for leg in legs],
            [leg.l_bt_m for leg in legs],
            [leg.theta0_rad for leg in legs],
            [leg.l_z_m for leg in legs],
            [c for leg in _ANCHOR_LAST for c in legs[leg - 1].platform_joint_m],
            [c for leg in legs for c in leg.base_joint_m[:2]],
            [leg.base_joint_m[2] for leg in legs],
        ]
        return np.concatenate([*frames, *(np.asarray(v, dtype=np.float64) for v in per_leg)])

    def spec(self, values: ArrayLike, name: str | None = None, description: str | None = None) -> AnySpec:
        """The robot description of a parameter vector (P,), SI; frames are not part of it."""
        x = np.asarray(values, dtype=np.float64)
        get = {group: x[index] for group, index in self._slices.items()}
        platform = np.empty((len(self._branches), 3))
        platform[np.array(_ANCHOR_LAST) - 1] = get["platform_joint"].reshape(-1, 3)
        nominal = self.nominal.spec
        name = nominal.name if name is None else name
        description = nominal.description if description is None else description
        if isinstance(nominal, UpsRobotSpec):
            base = np.empty((len(self._branches), 3))
            base[np.array(_ANCHOR_LAST) - 1] = get["base_joint"].reshape(-1, 3)
            struts = tuple(
                dataclasses.replace(
                    leg,
                    strut_offset_m=float(get["strut_offset"][i]),
                    platform_joint_m=(float(platform[i, 0]), float(platform[i, 1]), float(platform[i, 2])),
                    base_joint_m=(float(base[i, 0]), float(base[i, 1]), float(base[i, 2])),
                )
                for i, leg in enumerate(nominal.legs)
            )
            return dataclasses.replace(
                nominal, legs=struts, name=name, description=description, source="<calibration>"
            )
        base_xy = get["base_joint"][: 2 * len(self._branches)].reshape(-1, 2)
        base_z = get["base_joint"][2 * len(self._branches) :]
        legs = tuple(
            dataclasses.replace(
                leg,
                l_at_m=float(get["l_at"][i]),
                l_bt_m=float(get["l_bt"][i]),
                theta0_rad=float(get["theta0"][i]),
                l_z_m=float(get["l_z"][i]),
                platform_joint_m=(float(platform[i, 0]), float(platform[i, 1]), float(platform[i, 2])),
                base_joint_m=(float(base_xy[i, 0]), float(base_xy[i, 1]), float(base_z[i])),
                ik_branch=self._branches[i],
            )
            for i, leg in enumerate(nominal.legs)
        )
        return dataclasses.replace(
            nominal, legs=legs, name=name, description=description, source="<calibration>"
        )

    def frames(self, values: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The two frames of a parameter vector: ``(tracker, target)`` poses (6,), m and rad."""
        x = np.asarray(values, dtype=np.float64)
        return x[self._slices["tracker"]].copy(), x[self._slices["target"]].copy()

    def with_frames(self, values: ArrayLike, tracker: ArrayLike, target: ArrayLike) -> NDArray[np.float64]:
        """A copy of ``values`` with the two frames replaced."""
        x = np.array(values, dtype=np.float64)
        x[self._slices["tracker"]] = tracker
        x[self._slices["target"]] = target
        return x

    def robot(self, values: ArrayLike, name: str | None = None, description: str | None = None) -> AnyRobot:
        """The validated robot (the nominal's kind) of a parameter vector.

        Raises
        ------
        CalibrationError
            ``unexplained_data``: the geometry is not a valid robot (e.g. home unreachable).
        """
        try:
            return robot_of_spec(self.spec(values, name, description))
        except ValueError as error:
            raise CalibrationError(
                f"the parameters left the valid robots ({error}); the data may not belong to this "
                "robot or its frames: check units and the nominal robot",
                code="unexplained_data",
            ) from None
