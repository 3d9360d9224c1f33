"""Rigid transforms written as poses: rotation matrices, composition, inverse and pose differences.

A pose ``(x, y, z, alpha, beta, gamma)`` (m, rad; ``R = Rz(gamma) Ry(beta) Rx(alpha)``, docs/design.md §2)
is also the rigid transform ``v -> R v + p`` from the frame it describes to the frame it is given in.
The calibration uses two of them: the pose of the robot's base frame in the tracker frame
(``tracker``) and the pose of the tracked target in the platform frame (``target``); a measured
tracker pose is ``tracker ∘ platform_pose ∘ target``.

The conversions are written out in NumPy, vectorised over poses, because the solver calls them
thousands of times on every measurement (SciPy's ``Rotation`` costs ~20x more per call here); the
tests check them against ``scipy.spatial.transform.Rotation`` (extrinsic ``"xyz"`` is ``Rz Ry Rx``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["compose", "from_matrices", "invert", "pose_error", "rotation_matrices", "wrap_angle"]


def rotation_matrices(angles: ArrayLike) -> NDArray[np.float64]:
    """``Rz(gamma) Ry(beta) Rx(alpha)`` of angles (..., 3) rad, shape (..., 3, 3)."""
    a = np.asarray(angles, dtype=np.float64)
    ca, sa = np.cos(a[..., 0]), np.sin(a[..., 0])
    cb, sb = np.cos(a[..., 1]), np.sin(a[..., 1])
    cg, sg = np.cos(a[..., 2]), np.sin(a[..., 2])
    rows = [
        [cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa],
        [sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa],
        [-sb, cb * sa, cb * ca],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def from_matrices(position: ArrayLike, rotation: ArrayLike) -> NDArray[np.float64]:
    """Poses (..., 6) from positions (..., 3) and rotation matrices (..., 3, 3).

    Angles: alpha, gamma in (-pi, pi], beta in [-pi/2, pi/2] (``R[2, 0] = -sin beta``).
    """
    r = np.asarray(rotation, dtype=np.float64)
    beta = np.arcsin(np.clip(-r[..., 2, 0], -1.0, 1.0))
    alpha = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    gamma = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.concatenate([np.asarray(position, dtype=np.float64), np.stack([alpha, beta, gamma], -1)], -1)


def compose(first: ArrayLike, second: ArrayLike) -> NDArray[np.float64]:
    """The transform ``first ∘ second`` (apply ``second``, then ``first``) as a pose.

    Parameters
    ----------
    first, second : array_like, shape (6,) or (N, 6)
        Poses, m and rad; a (6,) pose broadcasts against (N, 6).

    Returns
    -------
    ndarray, shape (6,) or (N, 6)
        ``p = R1 p2 + p1``, ``R = R1 R2``.
    """
    a = np.asarray(first, dtype=np.float64)
    b = np.asarray(second, dtype=np.float64)
    r1, r2 = rotation_matrices(a[..., 3:]), rotation_matrices(b[..., 3:])
    position = np.einsum("...ij,...j->...i", r1, b[..., :3]) + a[..., :3]
    return from_matrices(position, r1 @ r2)


def invert(pose: ArrayLike) -> NDArray[np.float64]:
    """The inverse transform of ``pose`` (6,) or (N, 6): ``p' = -R^T p``, ``R' = R^T``."""
    p = np.asarray(pose, dtype=np.float64)
    inverse = np.swapaxes(rotation_matrices(p[..., 3:]), -1, -2)
    return from_matrices(-np.einsum("...ij,...j->...i", inverse, p[..., :3]), inverse)


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Angles wrapped into [-pi, pi), rad, same shape."""
    return (np.asarray(angle, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def pose_error(predicted: ArrayLike, reference: ArrayLike) -> NDArray[np.float64]:
    """Per-axis error ``predicted - reference`` of poses (N, 6): m, and rad wrapped into [-pi, pi)."""
    error = np.asarray(predicted, dtype=np.float64) - np.asarray(reference, dtype=np.float64)
    error[..., 3:] = wrap_angle(error[..., 3:])
    return error
