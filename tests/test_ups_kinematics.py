"""The 6-UPS kinematics of the core (``_core.UpsModel``) against an independent NumPy/SciPy one.

The reference here is written from docs/design.md §3b alone, not from the Rust: the strut reading
``q_i = |p + R a_i - B_i| + o_i`` with ``R = Rz(gamma) Ry(beta) Rx(alpha)`` built from elementary
rotations, the forward kinematics by SciPy's Levenberg-Marquardt (``least_squares``), and every
derivative by the complex step (exact to rounding, no formula shared with the core). Agreement is
required to 1e-9 mm (1e-12 m) and 1e-12 rad. LinuxCNC's figures for its default genhexkins
geometry: home struts 755.558-755.567 mm (joint HOME = 29.7466 in).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.optimize import least_squares

from parapose import _core  # noqa: PLC2701 - the extension itself

INCH_M = 0.0254
# LinuxCNC's defaults in inches (DEFAULT_BASE_i_X/Y, DEFAULT_PLATFORM_i_X/Y of
# src/emc/kinematics/genhexkins.h), z = 0; docs/design.md §3b gives them x 25.4 in mm.
BASE_IN = np.array(
    [[-22.95, 13.25], [22.95, 13.25], [22.95, 13.25], [0.0, -26.5], [0.0, -26.5], [-22.95, 13.25]]
)
PLATFORM_IN = np.array(
    [[-1.0, 11.5], [1.0, 11.5], [10.459, -4.884], [9.459, -6.616], [-9.459, -6.616], [-10.459, -4.884]]
)
HOME = np.array([0.0, 0.0, 0.508, 0.0, 0.0, 0.0])
POSITION_TOLERANCE_M = 1e-12  # 1e-9 mm
ANGLE_TOLERANCE_RAD = 1e-12

F64 = NDArray[np.float64]


def _joints(rows_in: F64) -> F64:
    return np.column_stack([rows_in * INCH_M, np.zeros(len(rows_in))])


def _rotation(alpha: complex, beta: complex, gamma: complex) -> NDArray[np.complex128]:
    """``Rz(gamma) @ Ry(beta) @ Rx(alpha)`` of elementary rotations (complex for the complex step)."""
    ca, sa, cb, sb, cg, sg = (
        np.cos(alpha),
        np.sin(alpha),
        np.cos(beta),
        np.sin(beta),
        np.cos(gamma),
        np.sin(gamma),
    )
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]], dtype=complex)
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]], dtype=complex)
    rz = np.array([[cg, -sg, 0], [sg, cg, 0], [0, 0, 1]], dtype=complex)
    return rz @ ry @ rx


class Reference:
    """The independent 6-UPS model: base joints ``B`` (6, 3), platform joints ``a`` (6, 3), offsets."""

    def __init__(self, base: F64, platform: F64, offsets: F64) -> None:
        self.base, self.platform, self.offsets = base, platform, offsets

    def struts(
        self, pose: NDArray[np.complex128] | F64, rotation: NDArray[np.complex128] | None = None
    ) -> F64:
        """Strut readings (6,) m; ``sqrt(sum(d**2))`` rather than a norm so the complex step works."""
        rotation = _rotation(*pose[3:]) if rotation is None else rotation
        strut = pose[:3] + self.platform @ rotation.T - self.base
        return np.sqrt(np.sum(strut * strut, axis=1)) + self.offsets

    def lengths(self, pose: F64) -> F64:
        """Strut readings (6,) m of a real pose, as a contiguous float64 array."""
        return np.ascontiguousarray(self.struts(pose).real)

    def pose_jacobian(self, pose: F64) -> F64:
        """``dq/dpose`` (6, 6) by the complex step."""
        step = 1e-30
        columns = []
        for k in range(6):
            shifted = pose.astype(complex)
            shifted[k] += 1j * step
            columns.append(self.struts(shifted).imag / step)
        return np.column_stack(columns)

    def line_jacobian(self, pose: F64) -> F64:
        """``dq/d(v, omega)`` (6, 6): ``omega`` turns the platform about the base axes (Rodrigues)."""
        step = 1e-30
        rotation = _rotation(*pose[3:])
        columns = []
        for k in range(6):
            twist = np.zeros(6, dtype=complex)
            twist[k] = 1j * step
            omega = twist[3:]
            angle = np.sqrt(np.sum(omega * omega)) + 1e-300
            axis = omega / angle
            cross = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            turn = np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross
            moved = pose.astype(complex)
            moved[:3] += twist[:3]
            columns.append(self.struts(moved, turn @ rotation).imag / step)
        return np.column_stack(columns)

    def fk(self, joints: F64, guess: F64) -> F64:
        """The pose whose struts read ``joints``, by Levenberg-Marquardt from ``guess``."""
        found = least_squares(
            lambda pose: self.lengths(pose) - joints,
            guess,
            jac=lambda pose: self.pose_jacobian(pose),
            method="lm",
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
        )
        return np.asarray(found.x)


@pytest.fixture(scope="module")
def model() -> _core.UpsModel:
    return _core.UpsModel.builtin_linuxcnc_hexapod()


@pytest.fixture(scope="module")
def reference() -> Reference:
    return Reference(_joints(BASE_IN), _joints(PLATFORM_IN), np.zeros(6))


def _workspace(count: int, seed: int) -> F64:
    rng = np.random.default_rng(seed)
    half_box = np.array([0.1, 0.1, 0.06, 0.1, 0.1, 0.1])  # m and rad about home
    return rng.uniform(HOME - half_box, HOME + half_box, size=(count, 6))


def _circle(times_s: F64) -> F64:
    s, c = np.sin(times_s / 2), np.cos(times_s / 2)
    return np.column_stack([0.05 * s, 0.05 * c, 0.508 + 0.025 * s, 0.035 * s, 0.035 * s, 0.035 * s])


def test_the_preset_is_linuxcncs_geometry(model: _core.UpsModel, reference: Reference) -> None:
    # design.md's table in mm is LinuxCNC's inches x 25.4, to the last digit given.
    np.testing.assert_allclose(model.base_joints, reference.base, rtol=0, atol=1e-15)
    np.testing.assert_allclose(model.platform_joints, reference.platform, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(model.home, HOME)


def test_home_struts_are_linuxcncs(model: _core.UpsModel, reference: Reference) -> None:
    joints, base_cone, platform_cone, status = model.ik(HOME[None, :])
    assert set(status[0]) == {0}
    np.testing.assert_allclose(joints[0], reference.lengths(HOME), rtol=0, atol=POSITION_TOLERANCE_M)
    assert joints.min() * 1e3 >= 755.5575 and joints.max() * 1e3 < 755.5675
    assert abs(joints.mean() - 29.7466 * INCH_M) < 0.005e-3  # LinuxCNC's joint HOME, 4 decimals of an inch
    assert base_cone.max() < 1e-7 and platform_cone.max() < 1e-7


def test_ik_agrees_over_the_workspace(model: _core.UpsModel, reference: Reference) -> None:
    poses = _workspace(500, seed=14)
    joints, _, _, _ = model.ik(poses)
    expected = np.array([reference.lengths(pose) for pose in poses])
    assert np.abs(joints - expected).max() <= POSITION_TOLERANCE_M


def test_fk_agrees_with_scipy_cold_from_home(model: _core.UpsModel, reference: Reference) -> None:
    poses = _workspace(200, seed=41)
    inside = model.ik(poses)[3].max(axis=1) == 0
    poses = poses[inside]
    assert len(poses) > 50
    joints = np.array([reference.lengths(pose) for pose in poses])
    solved, iterations, status = model.fk(joints, HOME, chained=False)
    assert set(status) == {0}
    expected = np.array([reference.fk(q, HOME) for q in joints])
    np.testing.assert_allclose(solved[:, :3], expected[:, :3], rtol=0, atol=POSITION_TOLERANCE_M)
    np.testing.assert_allclose(solved[:, 3:], expected[:, 3:], rtol=0, atol=ANGLE_TOLERANCE_RAD)
    np.testing.assert_allclose(solved[:, :3], poses[:, :3], rtol=0, atol=POSITION_TOLERANCE_M)
    np.testing.assert_allclose(solved[:, 3:], poses[:, 3:], rtol=0, atol=ANGLE_TOLERANCE_RAD)
    assert iterations.max() <= 10


def test_fk_warm_along_the_circle_takes_at_most_three_iterations(
    model: _core.UpsModel, reference: Reference
) -> None:
    poses = _circle(np.arange(1, 20001) * 1e-3)
    joints = np.array([reference.lengths(pose) for pose in poses[::50]])
    solved, iterations, status = model.fk(model.ik(poses)[0], _circle(np.zeros(1))[0])
    assert set(status) == {0} and iterations.max() <= 3
    np.testing.assert_allclose(solved[:, :3], poses[:, :3], rtol=0, atol=POSITION_TOLERANCE_M)
    np.testing.assert_allclose(solved[:, 3:], poses[:, 3:], rtol=0, atol=ANGLE_TOLERANCE_RAD)
    np.testing.assert_allclose(
        model.ik(np.ascontiguousarray(poses[::50]))[0], joints, rtol=0, atol=POSITION_TOLERANCE_M
    )


@pytest.mark.parametrize("seed", [3, 4])
def test_jacobians_agree_with_the_complex_step(
    model: _core.UpsModel, reference: Reference, seed: int
) -> None:
    pose = _workspace(1, seed)[0]
    joint_rates, line = model.jacobians(pose)
    np.testing.assert_allclose(joint_rates, reference.pose_jacobian(pose), rtol=0, atol=1e-12)
    np.testing.assert_allclose(line, reference.line_jacobian(pose), rtol=0, atol=1e-12)


def test_the_mirrored_assembly_is_refused(model: _core.UpsModel, reference: Reference) -> None:
    mirrored = HOME * np.array([1, 1, -1, 1, 1, 1])
    joints = reference.lengths(HOME)
    np.testing.assert_allclose(reference.lengths(mirrored), joints, rtol=0, atol=1e-15)
    _, _, status = model.fk(joints[None, :], mirrored + np.array([1e-3, 0, 0, 0, 0, 0]))
    assert _core.FK_STATUS_NAMES[status[0]] == "verification_failed"


def test_strut_offsets_add_to_the_reading(reference: Reference) -> None:
    offsets = np.array([0.3, -0.2, 0.1, 0.0, 0.25, -0.15]) * 1e-3
    nan = np.full((6, 3), np.nan)
    stroke = np.tile([0.60556, 0.90556], (6, 1))
    cone = np.full(6, np.radians(30))
    offset = _core.UpsModel(reference.base, reference.platform, offsets, stroke, cone, cone, nan, nan, HOME)
    pose = _circle(np.array([3.0]))[0]
    other = Reference(reference.base, reference.platform, offsets)
    np.testing.assert_allclose(offset.ik(pose[None, :])[0][0], other.lengths(pose), rtol=0, atol=1e-15)
    solved, _, status = offset.fk(other.lengths(pose)[None, :], HOME)
    assert status[0] == 0
    np.testing.assert_allclose(solved[0], pose, rtol=0, atol=POSITION_TOLERANCE_M)


def test_limits_and_refusals_name_leg_and_key(model: _core.UpsModel, reference: Reference) -> None:
    yawed = np.array([[0.0, 0.0, 0.508, 0.0, 0.0, 0.6], [0.0, 0.0, 0.2, 0.0, 0.0, 0.0]])
    _, _, platform_cone, status = model.ik(yawed)
    names = [[_core.UPS_LEG_STATUS_NAMES[code] for code in row] for row in status]
    assert names[0] == ["platform_cone", "ok"] * 3 and set(names[1]) == {"outside_stroke"}
    assert np.degrees(platform_cone[0, 0]) == pytest.approx(31.757, abs=1e-3)
    check = model.check_trajectory(yawed)
    assert check["first_failure"] == (
        0,
        0,
        "platform_cone",
        pytest.approx(platform_cone[0, 0]),
        np.radians(30),
    )
    nan = np.full((6, 3), np.nan)
    stroke = np.tile([0.8, 0.9], (6, 1))
    cone = np.full(6, np.radians(30))
    with pytest.raises(_core.ModelError) as refused:
        _core.UpsModel(reference.base, reference.platform, np.zeros(6), stroke, cone, cone, nan, nan, HOME)
    code, leg, field, message = refused.value.args
    assert (code, leg, field) == ("home_outside_stroke", 0, "stroke") and "legs[0].stroke" in message
