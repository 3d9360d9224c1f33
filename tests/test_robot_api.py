"""The public `Robot` API: shapes, dtypes, result objects, geometry properties, round trips of the file."""

from __future__ import annotations

import json

import numpy as np
import pytest

import parapose
import reference_closure as ref
from parapose import Robot, _core  # noqa: PLC2701 - the extension itself

GOOD_POSES = np.array(
    [
        [0.0, 0.0, 0.1185, 0.0, 0.0, 0.0],
        [0.01, -0.008, 0.125, 0.02, -0.015, 0.04],
        [-0.012, 0.015, 0.112, -0.03, 0.025, -0.05],
        [0.02, 0.01, 0.121, 0.01, 0.03, 0.02],
    ]
)


# ------------------------------------------------------------------------------------------------
# Shapes and return types


def test_ik_single_and_batch_shapes(thesis: Robot) -> None:
    single = thesis.ik(GOOD_POSES[1])
    batch = thesis.ik(GOOD_POSES)
    assert single.shape == (6,) and single.dtype == np.float64
    assert batch.shape == (4, 6) and batch.dtype == np.float64
    np.testing.assert_array_equal(batch[1], single)

    angles, ok = thesis.ik(GOOD_POSES[1], strict=False)
    assert angles.shape == (6,) and np.ndim(ok) == 0 and bool(ok)
    angles, ok = thesis.ik(GOOD_POSES, strict=False)
    assert angles.shape == (4, 6) and ok.shape == (4,) and ok.dtype == np.bool_ and ok.all()


def test_fk_single_and_batch_shapes(thesis: Robot) -> None:
    theta = thesis.ik(GOOD_POSES)
    single = thesis.fk(theta[2])
    batch = thesis.fk(theta)
    assert single.shape == (6,) and batch.shape == (4, 6)
    np.testing.assert_allclose(batch, GOOD_POSES, rtol=0, atol=1e-12)
    poses, ok = thesis.fk(theta, strict=False)
    assert poses.shape == (4, 6) and ok.shape == (4,) and ok.all()
    pose, ok = thesis.fk(theta[0], strict=False)
    assert pose.shape == (6,) and np.ndim(ok) == 0 and bool(ok)


def test_ik_details_is_always_two_dimensional(thesis: Robot) -> None:
    details = thesis.ik_details(GOOD_POSES[0])
    assert details.angles.shape == details.margins.shape == details.status.shape == (1, 6)
    assert details.status.dtype == np.uint8
    assert details.ok.shape == (1,) and details.ok[0]
    assert ((details.margins > 0) & (details.margins <= 1)).all()
    # All legs are equivalent at home by the preset's symmetry (to the table's ~1e-11 digits).
    np.testing.assert_allclose(details.margins, details.margins[0, 0], rtol=1e-10)


def test_fk_details_fields_and_modes(thesis: Robot) -> None:
    theta = thesis.ik(GOOD_POSES)
    cold = thesis.fk_details(theta, chained=False)
    chained = thesis.fk_details(theta)
    for result in (cold, chained):
        assert result.poses.shape == (4, 6)
        assert result.iterations.shape == (4,) and result.iterations.dtype == np.uint32
        assert result.status.shape == (4,) and result.status.dtype == np.uint8
        assert result.ok.all()
        np.testing.assert_allclose(result.poses, GOOD_POSES, rtol=0, atol=1e-12)
    # From home the home sample needs at most one step; everything converges in a few.
    assert cold.iterations[0] <= 1 and cold.iterations.max() <= 8
    # A guess equal to the answer needs no step at all, whatever the mode.
    at_answer = thesis.fk_details(theta[1], guess=GOOD_POSES[1])
    assert at_answer.iterations[0] <= 1
    # A looser tolerance never needs more iterations (1e-10 m: see the xfail below for looser).
    loose = thesis.fk_details(theta, chained=False, tolerance_m=1e-10)
    assert loose.ok.all()
    assert (loose.iterations <= cold.iterations).all()
    np.testing.assert_allclose(loose.poses, GOOD_POSES, rtol=0, atol=1e-10)


def test_fk_max_iterations_bounds_the_work(thesis: Robot) -> None:
    theta = thesis.ik(GOOD_POSES[2])
    result = thesis.fk_details(theta, max_iterations=1)
    assert result.iterations[0] <= 1
    assert parapose.robot.results.FK_STATUS_NAMES[int(result.status[0])] == "not_converged"
    assert np.isnan(result.poses[0]).all()  # a failed solve returns no pose


def test_condition_number_and_assess_agree(thesis: Robot) -> None:
    one = thesis.condition_number(GOOD_POSES[1])
    assert isinstance(one, float) and one >= 1.0
    many = thesis.condition_number(GOOD_POSES)
    assert many.shape == (4,)
    assessment = thesis.assess(GOOD_POSES)
    np.testing.assert_array_equal(assessment.condition, many)
    assert many[1] == one
    assert assessment.parallel_condition.shape == (4,) and (assessment.parallel_condition >= 1.0).all()
    details = thesis.ik_details(GOOD_POSES)
    np.testing.assert_array_equal(assessment.angles, details.angles)
    np.testing.assert_array_equal(assessment.margins, details.margins)
    np.testing.assert_array_equal(assessment.status, details.status)


def test_condition_number_is_inf_where_unreachable(thesis: Robot) -> None:
    unreachable = np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    assert thesis.condition_number(unreachable) == np.inf
    assert not thesis.assess(unreachable).ok[0]


def test_singularity_at_home_is_none(thesis: Robot) -> None:
    report = thesis.singularity(thesis.home)
    assert report.kind == "none" and report.serial_legs == ()
    assert report.min_margin == pytest.approx(thesis.ik_details(thesis.home).margins.min(), rel=1e-15)
    assert report.parallel_condition == pytest.approx(
        thesis.assess(thesis.home).parallel_condition[0], rel=1e-12
    )
    # A threshold above every margin makes every leg "serial"; one below the condition "parallel".
    assert thesis.singularity(thesis.home, serial_margin=0.9).serial_legs == (1, 2, 3, 4, 5, 6)
    assert thesis.singularity(thesis.home, parallel_condition=1.0).kind == "parallel"
    assert thesis.singularity(thesis.home, serial_margin=0.9, parallel_condition=1.0).kind == "both"


def test_inputs_are_coerced(thesis: Robot) -> None:
    expected = thesis.ik(GOOD_POSES)
    np.testing.assert_array_equal(thesis.ik(GOOD_POSES.tolist()), expected)
    np.testing.assert_array_equal(thesis.ik(tuple(map(tuple, GOOD_POSES))), expected)
    np.testing.assert_array_equal(thesis.ik(np.asfortranarray(GOOD_POSES)), expected)
    strided = np.zeros((4, 12))
    strided[:, ::2] = GOOD_POSES
    np.testing.assert_array_equal(thesis.ik(strided[:, ::2]), expected)
    np.testing.assert_array_equal(thesis.ik(GOOD_POSES[::-1])[::-1], expected)
    np.testing.assert_allclose(thesis.ik(GOOD_POSES.astype(np.float32)), expected, rtol=0, atol=1e-5)
    # Integer input is read as float (no pose in whole metres is reachable: compare the details).
    np.testing.assert_array_equal(
        thesis.ik_details(np.zeros(6, dtype=np.int64)).status, thesis.ik_details(np.zeros(6)).status
    )
    theta = thesis.ik(GOOD_POSES)
    np.testing.assert_array_equal(thesis.fk(np.asfortranarray(theta)), thesis.fk(theta))


def test_results_do_not_alias_the_model(thesis: Robot) -> None:
    home = thesis.home
    home[2] = 1.0
    assert thesis.home[2] == pytest.approx(0.1185, rel=1e-15)
    lengths = thesis.coupler_lengths
    lengths[:] = 0.0
    assert (thesis.coupler_lengths > 0).all()
    poses = GOOD_POSES.copy()
    thesis.ik(poses)
    thesis.fk(thesis.ik(poses), guess=poses[0])
    np.testing.assert_array_equal(poses, GOOD_POSES)  # inputs are not written to


# ------------------------------------------------------------------------------------------------
# Geometry at a configuration


def test_platform_points_and_crank_tips_close_the_legs(thesis: Robot) -> None:
    geometry = ref.Geometry.thesis()
    for pose in GOOD_POSES:
        points = thesis.platform_points(pose)
        tips = thesis.crank_tips(thesis.ik(pose))
        assert points.shape == tips.shape == (6, 3)
        np.testing.assert_allclose(points, ref.platform_points(geometry, pose)[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(tips, ref.crank_tips(geometry, thesis.ik(pose))[0], rtol=0, atol=1e-15)
        # |A_i - T_i| = L_AT
        np.testing.assert_allclose(
            np.linalg.norm(points - tips, axis=1), thesis.coupler_lengths, rtol=0, atol=1e-14
        )
    # At home A_i = home position + a_i; at theta = -theta0 the crank points along e1 (+x).
    np.testing.assert_allclose(
        thesis.platform_points(thesis.home), thesis.platform_joints + thesis.home[:3], atol=1e-16
    )
    along_x = thesis.crank_tips(-thesis.theta0)
    centre = thesis.base_joints + thesis.crank_offsets[:, None] * thesis.crank_axes
    np.testing.assert_allclose(along_x - centre, np.outer(thesis.crank_lengths, [1.0, 0.0, 0.0]), atol=1e-16)


# ------------------------------------------------------------------------------------------------
# Geometry properties


GEOMETRY_SHAPES = {
    "base_joints": (6, 3),
    "platform_joints": (6, 3),
    "crank_axes": (6, 3),
    "crank_references": (6, 3),
    "crank_lengths": (6,),
    "coupler_lengths": (6,),
    "crank_offsets": (6,),
    "theta0": (6,),
    "joint_limits": (6, 2),
    "ik_branch": (6,),
    "home": (6,),
}
"""A robot's geometry properties and their shapes (one row per leg; ``home`` is a pose)."""


def test_geometry_properties(thesis: Robot) -> None:
    for name, shape in GEOMETRY_SHAPES.items():
        assert np.shape(getattr(thesis, name)) == shape, name
    np.testing.assert_allclose(np.linalg.norm(thesis.crank_axes, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(
        np.einsum("ij,ij->i", thesis.crank_axes, thesis.crank_references), 0.0, atol=1e-15
    )
    assert set(thesis.ik_branch.tolist()) <= {-1, 1}
    assert thesis.ik_branch.dtype == np.int8
    np.testing.assert_allclose(thesis.coupler_lengths, 0.1637236, rtol=1e-15)
    np.testing.assert_allclose(thesis.crank_lengths, 0.038509, rtol=1e-15)
    np.testing.assert_allclose(thesis.crank_offsets, 0.03962, rtol=1e-15)
    assert thesis.tool is None
    assert thesis.platform_radius == pytest.approx(
        np.linalg.norm(thesis.platform_joints, axis=1).mean(), rel=1e-15
    )
    assert thesis.name == "thesis" and "6-RSS" in thesis.description
    assert repr(thesis) == "Robot('thesis', source=\"preset 'thesis'\")"
    assert "thesis" in parapose.preset_names()


@pytest.mark.parametrize("name", GEOMETRY_SHAPES)
def test_toml_preset_equals_builtin_core_preset(thesis: Robot, name: str) -> None:
    builtin = _core.RobotModel.builtin_thesis()
    mine, theirs = np.asarray(getattr(thesis, name)), np.asarray(getattr(builtin, name))
    assert mine.shape == theirs.shape and mine.dtype == theirs.dtype
    np.testing.assert_allclose(mine, theirs, rtol=1e-15, atol=0.0)


def test_to_toml_round_trips(thesis: Robot, tmp_path) -> None:
    text = thesis.to_toml()
    again = Robot.from_toml_string(text, source="copy")
    path = tmp_path / "robot.toml"
    path.write_text(text, encoding="utf-8")
    from_file = Robot.from_toml(path)
    for robot in (again, from_file):
        for name in [name for name in GEOMETRY_SHAPES if name != "ik_branch"]:
            np.testing.assert_allclose(getattr(robot, name), getattr(thesis, name), rtol=1e-15, atol=1e-18)
        np.testing.assert_array_equal(robot.ik_branch, thesis.ik_branch)
        np.testing.assert_allclose(robot.ik(GOOD_POSES), thesis.ik(GOOD_POSES), rtol=0, atol=1e-14)
    assert from_file.spec.source == str(path)
    assert again.spec.source == "copy"


# ------------------------------------------------------------------------------------------------
# Trajectory feasibility reports


def test_check_trajectory_report(thesis: Robot) -> None:
    trajectory = parapose.thesis_trajectory("thesis-linear", duration=1.0, rate_hz=200.0)
    assert trajectory.poses.shape == (201, 6) and trajectory.duration == pytest.approx(1.0)
    report = thesis.check_trajectory(trajectory.poses, trajectory.times)
    assert report.feasible and report.samples == 201 and report.first_failure is None
    theta = thesis.ik(trajectory.poses)
    speed = np.abs(np.diff(theta, axis=0)) / np.diff(trajectory.times)[:, None]
    # The reported speed is a finite-difference speed of the same angles.
    assert report.max_joint_speed == pytest.approx(speed.max(), rel=1e-9)
    assert report.worst_margin == pytest.approx(thesis.ik_details(trajectory.poses).margins.min(), rel=1e-12)
    json.dumps(report.to_dict())  # JSON-ready
    assert "feasible: 201 samples" in str(report)
    report.raise_if_infeasible()  # no-op when feasible

    # Each limit turns it infeasible with its own reason.
    cases = {
        "ill_conditioned": {"max_condition": 1.5},
        "near_serial_singularity": {"min_margin": 0.99},
        "joint_speed": {"max_joint_speed": 1e-3},
    }
    for reason, limits in cases.items():
        bad = thesis.check_trajectory(trajectory.poses, trajectory.times, **limits)
        assert not bad.feasible and bad.first_failure is not None
        assert bad.first_failure.reason == reason
        assert bad.first_failure.time == pytest.approx(trajectory.times[bad.first_failure.sample])
        with pytest.raises(parapose.UnreachablePoseError, match="not feasible"):
            bad.raise_if_infeasible()

    backwards = thesis.check_trajectory(trajectory.poses[:3], [0.0, 0.2, 0.1])
    assert backwards.first_failure is not None
    assert (backwards.first_failure.reason, backwards.first_failure.sample) == ("time_not_increasing", 2)
    unreachable = trajectory.poses.copy()
    unreachable[50, 2] = 0.3
    failing = thesis.check_trajectory(unreachable)
    assert failing.failing_samples == 1 and failing.first_failure is not None
    assert (failing.first_failure.sample, failing.first_failure.reason) == (50, "unreachable")
    assert failing.first_failure.leg in range(1, 7) and failing.first_failure.time is None


# ------------------------------------------------------------------------------------------------
# Regression tests of bugs found in review (each fixed; keep them).


def test_core_refuses_or_reads_fortran_arrays_correctly() -> None:
    model = _core.RobotModel.builtin_thesis()
    expected = model.ik(np.ascontiguousarray(GOOD_POSES))[0]
    try:
        actual = model.ik(np.asfortranarray(GOOD_POSES))[0]
    except ValueError:
        return
    np.testing.assert_array_equal(actual, expected)


def test_fk_with_a_loose_tolerance_still_converges(thesis: Robot) -> None:
    theta = thesis.ik(GOOD_POSES)
    loose = thesis.fk_details(theta, chained=False, tolerance_m=1e-6)
    statuses = [parapose.robot.results.FK_STATUS_NAMES[int(code)] for code in loose.status]
    assert statuses == ["converged"] * 4
    np.testing.assert_allclose(loose.poses, GOOD_POSES, rtol=0, atol=1e-5)
