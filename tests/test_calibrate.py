"""Geometric calibration (parapose.calibrate) on synthetic data of a known truth.

Nominal: the "ruler" model (preset ``thesis-ruler``: ``thesis`` with L_AT 165 mm, L_BT 40 mm). Truth:
``thesis-as-built`` (its per-leg C-Track lengths) with seeded potentiometer zero offsets of up to
0.5 deg, seen through a tracker frame and a target frame that are not the identity.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import parapose
from parapose.calibrate import (
    CalibrationPlan,
    CalibrationResult,
    Measurements,
    ParameterSpace,
    PlanLimits,
    calibrate,
    check_plan,
    plan_poses,
    read_measurements,
    synthesize,
    write_measurements_csv,
)
from parapose.calibrate.frames import compose, invert, rotation_matrices
from parapose.calibrate.model import MeasurementModel
from parapose.calibrate.plan import structural_free
from parapose.calibrate.synthesize import with_zero_offsets
from parapose.errors import CalibrationError, InvalidInputError
from parapose.robot.robot_file import load_preset

TRACKER = np.array([0.45, -0.3, 0.2, np.radians(1.0), np.radians(-2.0), np.radians(30.0)])
"""True pose of the base frame in the tracker frame (m, rad)."""
TARGET = np.array([0.002, 0.001, 0.02, 0.0, 0.0, np.radians(5.0)])
"""True pose of the tracked target in the platform frame (m, rad): 20 mm above the joint plane."""
SIGMA_MM = 0.03


@pytest.fixture(scope="module")
def ruler() -> parapose.Robot:
    return parapose.Robot.preset("thesis-ruler")


@pytest.fixture(scope="module")
def truth() -> parapose.Robot:
    robot, offsets = with_zero_offsets(parapose.Robot.preset("thesis-as-built"), 0.5, seed=3)
    assert np.all(np.abs(np.degrees(offsets)) <= 0.5) and np.any(np.abs(np.degrees(offsets)) > 0.1)
    return robot


@pytest.fixture(scope="module")
def plan(ruler: parapose.Robot) -> CalibrationPlan:
    return plan_poses(ruler, 40, seed=1, candidates=1000)


@pytest.fixture(scope="module")
def held_out(ruler: parapose.Robot) -> CalibrationPlan:
    return plan_poses(ruler, 20, seed=2, candidates=1000)


def _data(truth: parapose.Robot, angles: np.ndarray, noise_mm: float, seed: int) -> Measurements:
    return synthesize(truth, angles, noise_mm=noise_mm, tracker_pose=TRACKER, target_pose=TARGET, seed=seed)


@pytest.fixture(scope="module")
def exact(ruler: parapose.Robot, truth: parapose.Robot, plan: CalibrationPlan) -> CalibrationResult:
    data = _data(truth, plan.angles, 0.0, 0)
    return calibrate(ruler, data.angles, data.poses)


# --- building blocks --------------------------------------------------------------------------------


def test_ruler_preset_is_thesis_with_the_ruler_lengths(ruler: parapose.Robot) -> None:
    thesis = load_preset("thesis")
    legs = tuple(dataclasses.replace(leg, l_at_m=0.165, l_bt_m=0.040) for leg in thesis.legs)
    assert ruler.spec.legs == legs


def test_frames_agree_with_scipy() -> None:
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-1.5, 1.5, (50, 6)), rng.uniform(-1.5, 1.5, (50, 6))
    expected = Rotation.from_euler("xyz", a[:, 3:]).as_matrix()
    np.testing.assert_allclose(rotation_matrices(a[:, 3:]), expected, atol=1e-15)
    ab = compose(a, b)
    np.testing.assert_allclose(
        rotation_matrices(ab[:, 3:]), expected @ rotation_matrices(b[:, 3:]), atol=1e-14
    )
    np.testing.assert_allclose(ab[:, :3], np.einsum("nij,nj->ni", expected, b[:, :3]) + a[:, :3], atol=1e-14)
    np.testing.assert_allclose(compose(compose(a, b), invert(b)), a, atol=1e-13)


def test_parameter_vector_round_trips_a_robot(truth: parapose.Robot) -> None:
    space = ParameterSpace(parapose.Robot.preset("thesis"))
    values = space.values(truth.spec, TRACKER, TARGET)
    rebuilt = space.spec(values)
    for got, want in zip(rebuilt.legs, truth.spec.legs, strict=True):
        assert dataclasses.replace(got, ik_branch=0) == dataclasses.replace(want, ik_branch=0)
    np.testing.assert_array_equal(space.frames(values)[0], TRACKER)
    np.testing.assert_array_equal(space.frames(values)[1], TARGET)


def test_closure_residual_vanishes_at_the_truth(ruler: parapose.Robot, truth: parapose.Robot, plan) -> None:
    data = _data(truth, plan.angles, 0.0, 0)
    space = ParameterSpace(ruler)
    model = MeasurementModel(space, data.angles, data.poses)
    at_truth = space.values(truth.spec, TRACKER, TARGET)
    assert np.abs(model.residuals(at_truth)).max() < 1e-9  # scaled units: mm
    assert np.abs(model.residuals(space.values(None, TRACKER, TARGET))).max() > 0.5
    # the prediction (FK) reproduces the synthetic tracker poses exactly
    np.testing.assert_allclose(model.predict(at_truth), data.true_poses, atol=1e-12)


def test_structural_analysis_fixes_the_gauge(ruler: parapose.Robot, plan: CalibrationPlan) -> None:
    analysis = plan.identifiability
    fixed = set(analysis.fixed)
    assert {f"b[{leg}].z" for leg in range(1, 7)} <= fixed  # b_z ≡ l_z along a vertical crank axis
    assert len(fixed) == 16  # 6 b_z + 1 common l_z + 3 base (x, y, yaw) + 6 platform frame
    assert analysis.equivalents["b[1].z"] == [("l_z[1]", 1.0)]
    assert len(analysis.free) == 56 and analysis.all_singular_values[56] < 1e-6 * analysis.singular_values[0]
    assert np.isfinite(analysis.condition) and analysis.condition < 1e4
    free = structural_free(ParameterSpace(ruler))
    assert [name for name, keep in zip(ParameterSpace(ruler).names, free, strict=True) if keep] == list(
        analysis.free
    )


def test_plan_is_feasible_seeded_and_better_than_random(ruler: parapose.Robot, plan: CalibrationPlan) -> None:
    assessment = ruler.assess(plan.poses)
    limits = PlanLimits()
    assert assessment.ok.all() and (assessment.margins >= limits.min_margin).all()
    assert (np.abs(plan.angles) <= np.radians(90.0) - limits.limit_margin_rad + 1e-12).all()
    np.testing.assert_allclose(ruler.ik(plan.poses), plan.angles)
    again = plan_poses(ruler, 40, seed=1, candidates=1000)
    np.testing.assert_array_equal(again.poses, plan.poses)
    rng = np.random.default_rng(5)
    from parapose.calibrate.plan import sample_candidates

    candidates, _ = sample_candidates(ruler, 1000, 1)
    random_choice = candidates[rng.choice(candidates.shape[0], 40, replace=False)]
    assert check_plan(ruler, random_choice).condition > plan.identifiability.condition


# --- recovery ------------------------------------------------------------------------------------------


def test_exact_recovery_without_noise(
    exact: CalibrationResult, truth: parapose.Robot, held_out: CalibrationPlan
) -> None:
    space = exact.space
    want = space.values(truth.spec, TRACKER, TARGET)
    # The truth's held parameters equal the nominal ones (same joints; leg 6 L_z is 39.62 in both),
    # so the estimated ones must come out exactly.
    fixed = ~exact.free
    np.testing.assert_allclose(exact.values[fixed], want[fixed], rtol=0, atol=1e-15)
    error_scaled = (exact.values - want) / space.scale_si
    assert np.abs(error_scaled).max() < 1e-6, space.names[int(np.argmax(np.abs(error_scaled)))]
    assert exact.converged
    validation = exact.validate(_data(truth, held_out.angles, 0.0, 9))
    assert validation.reference == "true"
    assert validation.after.max_abs[:3].max() < 1e-9  # m
    assert validation.before.max_abs[:3].max() > 5e-4  # the ruler model is off by about a millimetre


def test_error_bounded_by_the_noise(
    ruler: parapose.Robot, truth: parapose.Robot, plan: CalibrationPlan, held_out: CalibrationPlan
) -> None:
    data = _data(truth, plan.angles, SIGMA_MM, 1)
    result = calibrate(ruler, data.angles, data.poses)
    validation = result.validate(_data(truth, held_out.angles, SIGMA_MM, 2))
    after_mm = validation.after.max_abs[:3] * 1e3
    assert (after_mm <= 0.05).all(), after_mm  # issue 6 target: <= 0.05 mm max in x, y, z
    assert (validation.after.rms[:3] * 1e3 <= SIGMA_MM).all()
    assert (validation.before.max_abs[:3] > 10 * validation.after.max_abs[:3]).all()
    # without true poses: against the measured ones, the calibrated model sits at the noise floor
    measured = result.validate(_data(truth, held_out.angles, SIGMA_MM, 2), reference="measured")
    assert measured.noise_rms is not None
    np.testing.assert_allclose(measured.noise_rms[:3] * 1e3, SIGMA_MM, rtol=0.35)
    np.testing.assert_allclose(measured.after.rms[:3] * 1e3, SIGMA_MM, rtol=0.35)
    # the one-sigma uncertainties are honest: the estimate is within 5 sigma of the truth
    want = result.space.values(truth.spec, TRACKER, TARGET)
    z = np.abs(result.values - want)[result.free] / result.std_si[result.free]
    assert np.isfinite(z).all() and z.max() < 5.0


def test_robust_loss_resists_an_outlier(
    ruler: parapose.Robot, truth: parapose.Robot, plan: CalibrationPlan, held_out: CalibrationPlan
) -> None:
    data = _data(truth, plan.angles, SIGMA_MM, 1)
    poses = data.poses.copy()
    poses[7, :3] += 0.003  # one mis-tracked frame, 3 mm off in x, y, z
    result = calibrate(ruler, data.angles, poses)
    robust = result.validate(_data(truth, held_out.angles, 0.0, 2))
    assert robust.after.max_abs[:3].max() * 1e3 <= 0.05  # plain least squares: 0.7 mm
    # the outlier is left in its residual rather than spread over the fit
    worst = np.argmax(np.linalg.norm(result.residuals_after, axis=1))
    assert worst == 7 and np.linalg.norm(result.residuals_after[7]) > 2.0  # mm


# --- bad input ------------------------------------------------------------------------------------------


def test_degenerate_plan_is_refused(ruler: parapose.Robot) -> None:
    only_z = np.tile(ruler.home, (30, 1))
    only_z[:, 2] += np.linspace(-0.015, 0.015, 30)
    with pytest.raises(CalibrationError, match="unobservable") as caught:
        check_plan(ruler, only_z)
    assert caught.value.code == "degenerate_plan"
    z_box = PlanLimits(xy_m=0.0, z_m=0.02, angle_rad=0.0)
    with pytest.raises(CalibrationError) as caught:
        plan_poses(ruler, 30, candidates=200, limits=z_box)
    assert caught.value.code == "degenerate_plan"


def test_infeasible_plan_is_refused(ruler: parapose.Robot) -> None:
    with pytest.raises(CalibrationError, match="feasible") as caught:
        plan_poses(ruler, 30, candidates=200, limits=PlanLimits(max_condition=1.0))
    assert caught.value.code == "infeasible_plan"


def test_too_few_poses(ruler: parapose.Robot, truth: parapose.Robot, plan: CalibrationPlan) -> None:
    data = _data(truth, plan.angles[:5], 0.0, 0)
    with pytest.raises(CalibrationError, match="at least 10 poses") as caught:
        calibrate(ruler, data.angles, data.poses)
    assert caught.value.code == "too_few_poses"
    with pytest.raises(CalibrationError) as caught:
        plan_poses(ruler, 4)
    assert caught.value.code == "too_few_poses"


def test_mismatched_rows_and_unknown_parameters(ruler: parapose.Robot) -> None:
    with pytest.raises(CalibrationError, match="5 angles, 6 poses") as caught:
        calibrate(ruler, np.zeros((5, 6)), np.zeros((6, 6)))
    assert caught.value.code == "mismatched_rows"
    with pytest.raises(InvalidInputError, match="NaN"):
        Measurements.from_arrays(np.full((3, 6), np.nan), np.zeros((3, 6)))
    with pytest.raises(CalibrationError, match=r"a\[7\]\.x") as caught:
        ParameterSpace(ruler).index(["l_at[1]", "a[7].x"])
    assert caught.value.code == "unknown_parameter"


def test_csv_round_trip_and_missing_columns(tmp_path: Path, truth: parapose.Robot, plan) -> None:
    data = _data(truth, plan.angles, SIGMA_MM, 1)
    path = write_measurements_csv(tmp_path / "data.csv", data)
    back = read_measurements(path)
    np.testing.assert_allclose(back.angles, data.angles, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(back.poses, data.poses, rtol=1e-14, atol=1e-15)
    assert back.true_poses is not None
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    keep_poses = [i for i, name in enumerate(header) if not name.startswith("theta")]
    keep_angles = [i for i, name in enumerate(header) if name.startswith("theta")]
    for keep, name, what in ((keep_poses, "no-angles", "theta1"), (keep_angles, "no-poses", "x_mm")):
        text = "\n".join(",".join(line.split(",")[i] for i in keep) for line in lines)
        (tmp_path / f"{name}.csv").write_text(text + "\n")
        with pytest.raises(InvalidInputError, match=what):
            read_measurements(tmp_path / f"{name}.csv")
    with pytest.raises(InvalidInputError, match=r"no reader for '\.bag'.*\.csv, \.mcap"):
        read_measurements(tmp_path / "run.bag")


def test_two_files_must_pair_by_time(tmp_path: Path) -> None:
    from parapose.files.posecsv import write_angle_csv, write_pose_csv

    angles = np.zeros((4, 6))
    poses = np.tile([0.0, 0.0, 0.1185, 0.0, 0.0, 0.0], (4, 1))
    write_angle_csv(tmp_path / "angles.csv", angles, times_s=[0.0, 0.1, 0.2, 0.3])
    write_pose_csv(tmp_path / "poses.csv", poses, times_s=[0.0, 0.1, 0.25, 0.3])
    with pytest.raises(CalibrationError, match="row 2") as caught:
        read_measurements(tmp_path / "angles.csv", tmp_path / "poses.csv")
    assert caught.value.code == "mismatched_rows"
    write_pose_csv(tmp_path / "poses.csv", poses[:3], times_s=[0.0, 0.1, 0.2])
    with pytest.raises(CalibrationError, match="4 angle rows but 3 pose rows"):
        read_measurements(tmp_path / "angles.csv", tmp_path / "poses.csv")
    write_pose_csv(tmp_path / "poses.csv", poses, times_s=[0.0, 0.1, 0.2, 0.3])
    assert read_measurements(tmp_path / "angles.csv", tmp_path / "poses.csv").samples == 4


def test_calibrated_robot_file_loads_everywhere(exact: CalibrationResult, tmp_path: Path) -> None:
    path = tmp_path / "calibrated.toml"
    path.write_text(exact.to_toml())
    robot = parapose.Robot.from_toml(path)
    np.testing.assert_allclose(robot.coupler_lengths, exact.robot.coupler_lengths, rtol=1e-12)
    np.testing.assert_allclose(robot.theta0, exact.robot.theta0, rtol=1e-12)
    assert robot.name == "thesis-ruler-calibrated"
    np.testing.assert_allclose(robot.fk(robot.ik(robot.home)), robot.home, atol=1e-12)


def test_data_the_nominal_robot_cannot_explain(ruler: parapose.Robot, truth: parapose.Robot, plan) -> None:
    data = _data(truth, plan.angles, 0.0, 0)
    with pytest.raises(CalibrationError, match="check the angle units") as caught:
        calibrate(ruler, np.degrees(data.angles), data.poses)  # degrees given where rad are expected
    assert caught.value.code == "unexplained_data"
    with pytest.raises(CalibrationError, match="unknown loss"):
        calibrate(ruler, data.angles, data.poses, loss="l2")
