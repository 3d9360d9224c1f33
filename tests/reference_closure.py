"""An independent NumPy reference of the 6-RSS kinematics, written from docs/design.md §3.

Nothing here calls parapose: the geometry of the ``thesis`` preset is typed in from the table of
docs/design.md §3, and the closure equations, the closed-form IK and the closure Jacobian are
re-derived from the equations there. The tests compare parapose against it, and
``benches/bench_kinematics.py`` times it as "what a NumPy/SciPy user would write".

Conventions (docs/design.md §2, §3), SI units:

- pose ``(x, y, z, alpha, beta, gamma)``: m and rad, ``R = Rz(gamma) Ry(beta) Rx(alpha)``;
- ``T_i(theta_i) = B_i + L_z u_i + L_BT (cos(theta_i + theta0_i) e1_i + sin(theta_i + theta0_i) e2_i)``
  with ``e2_i = u_i x e1_i``;
- ``A_i(pose) = p + R a_i``; closure ``f_i = |A_i - T_i|^2 - L_AT^2 = 0`` (m^2);
- IK: ``d = A_i - B_i - L_z u_i``, ``P = 2 L_BT d.e1``, ``Q = 2 L_BT d.e2``,
  ``K = |d|^2 + L_BT^2 - L_AT^2``, ``phi = atan2(Q, P) +- acos(K / hypot(P, Q))``,
  ``theta = wrap(phi - theta0)`` in ``(-pi, pi]``; the branch is the one giving ``theta = 0`` at home.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "THESIS_TABLE_MM_DEG",
    "Geometry",
    "closure_jacobian",
    "closure_residual",
    "crank_tips",
    "fk_scipy",
    "ik",
    "platform_points",
    "rotation",
]

# docs/design.md §3, preset `thesis`: B_i x, B_i y, a_i x, a_i y (mm), theta0_i (deg); z = 0.
THESIS_TABLE_MM_DEG = np.array(
    [
        [147.126094542, 29.221777918, 131.467563772, 176.941500000, 21.075658897],
        [-48.256245251, 142.025824392, 87.502052098, 202.325000000, 98.924341103],
        [-98.869849292, 112.804046475, -218.969615870, 25.383500000, 141.075658897],
        [-98.869849292, -112.804046475, -218.969615870, -25.383500000, -141.075658897],
        [-48.256245251, -142.025824392, 87.502052098, -202.325000000, -98.924341103],
        [147.126094542, -29.221777918, 131.467563772, -176.941500000, -21.075658897],
    ]
)
THESIS_L_AT_MM = 163.7236
THESIS_L_BT_MM = 38.509
THESIS_L_Z_MM = 39.62
THESIS_HOME_Z_MM = 118.5


def _wrap(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Wrap angles to ``(-pi, pi]``."""
    wrapped = np.mod(angle + np.pi, 2.0 * np.pi) - np.pi
    return np.where(wrapped <= -np.pi, wrapped + 2.0 * np.pi, wrapped)


@dataclass(frozen=True)
class Geometry:
    """A 6-RSS robot: per-leg arrays in SI units.

    Attributes
    ----------
    base_joints, crank_axes, crank_references, platform_joints : ndarray, shape (6, 3)
        ``B_i`` (m), ``u_i``, ``e1_i``, ``a_i`` (m, platform frame).
    theta0, l_z, l_bt, l_at : ndarray, shape (6,)
        rad, m, m, m.
    home : ndarray, shape (6,)
        Home pose, m and rad.
    branch : ndarray, shape (6,)
        IK branch sign per leg (+1 or -1), resolved at home when not given.
    """

    base_joints: NDArray[np.float64]
    crank_axes: NDArray[np.float64]
    crank_references: NDArray[np.float64]
    theta0: NDArray[np.float64]
    l_z: NDArray[np.float64]
    l_bt: NDArray[np.float64]
    l_at: NDArray[np.float64]
    platform_joints: NDArray[np.float64]
    home: NDArray[np.float64]
    branch: NDArray[np.float64]

    @cached_property
    def crank_second(self) -> NDArray[np.float64]:
        """``e2_i = u_i x e1_i``, shape (6, 3)."""
        return np.cross(self.crank_axes, self.crank_references)

    @cached_property
    def crank_centres(self) -> NDArray[np.float64]:
        """``B_i + L_z u_i``, shape (6, 3), m."""
        return self.base_joints + self.l_z[:, None] * self.crank_axes

    @classmethod
    def build(
        cls,
        base_joints: ArrayLike,
        crank_axes: ArrayLike,
        crank_references: ArrayLike,
        theta0: ArrayLike,
        l_z: ArrayLike,
        l_bt: ArrayLike,
        l_at: ArrayLike,
        platform_joints: ArrayLike,
        home: ArrayLike,
        branch: ArrayLike | None = None,
    ) -> Geometry:
        """Build a geometry; with ``branch=None`` pick per leg the branch closest to 0 at home."""
        as6 = lambda v, shape: np.broadcast_to(np.asarray(v, dtype=np.float64), shape).copy()  # noqa: E731
        geometry = cls(
            as6(base_joints, (6, 3)),
            as6(crank_axes, (6, 3)),
            as6(crank_references, (6, 3)),
            as6(theta0, (6,)),
            as6(l_z, (6,)),
            as6(l_bt, (6,)),
            as6(l_at, (6,)),
            as6(platform_joints, (6, 3)),
            as6(home, (6,)),
            np.ones(6) if branch is None else as6(branch, (6,)),
        )
        if branch is not None:
            return geometry
        plus = _ik_with_branch(geometry, geometry.home[None, :], np.ones(6))[0][0]
        minus = _ik_with_branch(geometry, geometry.home[None, :], -np.ones(6))[0][0]
        chosen = np.where(np.abs(plus) <= np.abs(minus), 1.0, -1.0)
        return dataclasses.replace(geometry, branch=chosen)

    @classmethod
    def thesis(cls) -> Geometry:
        """The ``thesis`` preset, typed in from docs/design.md §3 (mm and deg converted to SI here)."""
        table = THESIS_TABLE_MM_DEG
        zeros = np.zeros((6, 1))
        return cls.build(
            base_joints=np.hstack([table[:, 0:2], zeros]) / 1000.0,
            crank_axes=[0.0, 0.0, 1.0],
            crank_references=[1.0, 0.0, 0.0],
            theta0=table[:, 4] * (math.pi / 180.0),
            l_z=THESIS_L_Z_MM / 1000.0,
            l_bt=THESIS_L_BT_MM / 1000.0,
            l_at=THESIS_L_AT_MM / 1000.0,
            platform_joints=np.hstack([table[:, 2:4], zeros]) / 1000.0,
            home=[0.0, 0.0, THESIS_HOME_Z_MM / 1000.0, 0.0, 0.0, 0.0],
        )


def rotation(angles: ArrayLike) -> NDArray[np.float64]:
    """``R = Rz(gamma) Ry(beta) Rx(alpha)`` for angles (..., 3) rad; shape (..., 3, 3)."""
    a = np.asarray(angles, dtype=np.float64)
    ca, sa = np.cos(a[..., 0]), np.sin(a[..., 0])
    cb, sb = np.cos(a[..., 1]), np.sin(a[..., 1])
    cg, sg = np.cos(a[..., 2]), np.sin(a[..., 2])
    r = np.empty((*a.shape[:-1], 3, 3))
    r[..., 0, 0] = cg * cb
    r[..., 0, 1] = cg * sb * sa - sg * ca
    r[..., 0, 2] = cg * sb * ca + sg * sa
    r[..., 1, 0] = sg * cb
    r[..., 1, 1] = sg * sb * sa + cg * ca
    r[..., 1, 2] = sg * sb * ca - cg * sa
    r[..., 2, 0] = -sb
    r[..., 2, 1] = cb * sa
    r[..., 2, 2] = cb * ca
    return r


def _rotation_and_derivatives(angles: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``R`` (3, 3) and ``dR/dalpha, dR/dbeta, dR/dgamma`` (3, 3, 3) at one angle triple (scalar math)."""
    alpha, beta, gamma = (float(v) for v in angles)
    ca, sa = math.cos(alpha), math.sin(alpha)
    cb, sb = math.cos(beta), math.sin(beta)
    cg, sg = math.cos(gamma), math.sin(gamma)
    r = np.array(
        [
            [cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa],
            [sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa],
            [-sb, cb * sa, cb * ca],
        ]
    )
    d = np.array(
        [
            # d/dalpha: R = Rz Ry Rx, only Rx depends on alpha
            [
                [0.0, cg * sb * ca + sg * sa, -cg * sb * sa + sg * ca],
                [0.0, sg * sb * ca - cg * sa, -sg * sb * sa - cg * ca],
                [0.0, cb * ca, -cb * sa],
            ],
            # d/dbeta
            [
                [-cg * sb, cg * cb * sa, cg * cb * ca],
                [-sg * sb, sg * cb * sa, sg * cb * ca],
                [-cb, -sb * sa, -sb * ca],
            ],
            # d/dgamma
            [
                [-sg * cb, -sg * sb * sa - cg * ca, -sg * sb * ca + cg * sa],
                [cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa],
                [0.0, 0.0, 0.0],
            ],
        ]
    )
    return r, d


def platform_points(geometry: Geometry, poses: ArrayLike) -> NDArray[np.float64]:
    """``A_i = p + R a_i`` for poses (N, 6); shape (N, 6, 3), m."""
    poses = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    r = rotation(poses[:, 3:])
    return poses[:, None, :3] + np.einsum("nij,lj->nli", r, geometry.platform_joints)


def crank_tips(geometry: Geometry, theta: ArrayLike) -> NDArray[np.float64]:
    """``T_i(theta_i)`` for angles (N, 6) rad; shape (N, 6, 3), m."""
    theta = np.atleast_2d(np.asarray(theta, dtype=np.float64))
    phi = theta + geometry.theta0
    direction = (
        np.cos(phi)[..., None] * geometry.crank_references + np.sin(phi)[..., None] * geometry.crank_second
    )
    return geometry.crank_centres + geometry.l_bt[:, None] * direction


def _ik_with_branch(
    geometry: Geometry, poses: NDArray[np.float64], branch: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    d = platform_points(geometry, poses) - geometry.crank_centres
    p = 2.0 * geometry.l_bt * np.einsum("nlk,lk->nl", d, geometry.crank_references)
    q = 2.0 * geometry.l_bt * np.einsum("nlk,lk->nl", d, geometry.crank_second)
    k = np.einsum("nlk,nlk->nl", d, d) + geometry.l_bt**2 - geometry.l_at**2
    rho = np.hypot(p, q)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = k / rho
        phi = np.arctan2(q, p) + branch * np.arccos(ratio)
        margin = 1.0 - np.abs(ratio)
    theta = _wrap(phi - geometry.theta0)
    theta = np.where(np.abs(ratio) <= 1.0, theta, np.nan)
    return theta, margin


def ik(geometry: Geometry, poses: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Vectorised closed-form IK of poses (N, 6): ``(theta (N, 6) rad, margin (N, 6))``.

    ``theta`` is NaN for legs that cannot reach the pose (``|K| > rho``); joint limits are not
    applied. ``margin = 1 - |K|/rho``.
    """
    return _ik_with_branch(geometry, np.atleast_2d(np.asarray(poses, dtype=np.float64)), geometry.branch)


def closure_residual(geometry: Geometry, pose: ArrayLike, tips: NDArray[np.float64]) -> NDArray[np.float64]:
    """``f_i = |A_i - T_i|^2 - L_AT^2`` (m^2) at one pose (6,) for crank tips (6, 3); shape (6,)."""
    pose = np.asarray(pose, dtype=np.float64)
    r, _ = _rotation_and_derivatives(pose[3:])
    w = pose[:3] + geometry.platform_joints @ r.T - tips
    return (w * w).sum(axis=1) - geometry.l_at**2


def closure_jacobian(geometry: Geometry, pose: ArrayLike, tips: NDArray[np.float64]) -> NDArray[np.float64]:
    """``df/dpose`` (6, 6) at one pose: row i is ``2 w_i`` (x, y, z) and ``2 w_i . (dR/dangle) a_i``."""
    pose = np.asarray(pose, dtype=np.float64)
    r, derivatives = _rotation_and_derivatives(pose[3:])
    a = geometry.platform_joints
    w = pose[:3] + a @ r.T - tips
    jacobian = np.empty((6, 6))
    jacobian[:, :3] = 2.0 * w
    for k in range(3):
        jacobian[:, 3 + k] = 2.0 * ((a @ derivatives[k].T) * w).sum(axis=1)
    return jacobian


def fk_scipy(
    geometry: Geometry,
    theta: ArrayLike,
    guess: ArrayLike,
    *,
    analytic_jacobian: bool = True,
    xtol: float = 1e-13,
) -> tuple[NDArray[np.float64], bool, int]:
    """FK by ``scipy.optimize.root(method="hybr")`` on the closure equations.

    Parameters
    ----------
    theta : array_like, shape (6,)
        Actuator angles, rad.
    guess : array_like, shape (6,)
        Starting pose, m and rad.
    analytic_jacobian : bool
        Give hybr the analytic closure Jacobian (else it differences).
    xtol : float
        hybr's relative step tolerance.

    Returns
    -------
    pose : ndarray, shape (6,)
    success : bool
    nfev : int
    """
    tips = crank_tips(geometry, theta)[0]
    jacobian = (lambda pose: closure_jacobian(geometry, pose, tips)) if analytic_jacobian else None
    solution = scipy.optimize.root(
        lambda pose: closure_residual(geometry, pose, tips),
        np.asarray(guess, dtype=np.float64),
        jac=jacobian,
        method="hybr",
        options={"xtol": xtol},
    )
    return solution.x, bool(solution.success), int(solution.nfev)
