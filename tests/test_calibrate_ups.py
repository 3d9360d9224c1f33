"""Geometric calibration of a 6-UPS robot: its 42 strut parameters plus the two frames, the
identification Jacobian proven against the independent NumPy model of ``test_ups_kinematics.py``
(complex step), the gauge freedoms named, and ``linuxcnc-hexapod-as-built`` identified on synthetic
data with σ = 0.03 mm tracker noise to the issue's held-out bound."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from parapose import StewartRobot
from parapose.calibrate.model import MeasurementModel, finite_difference_jacobian
from parapose.calibrate.parameters import ParameterSpace
from parapose.calibrate.plan import PlanLimits, check_plan, plan_poses, sample_candidates
from parapose.calibrate.solve import calibrate
from parapose.calibrate.synthesize import synthesize
from parapose.errors import CalibrationError
from test_cli import run
from test_ups_kinematics import Reference

HEXAPOD_LIMITS = PlanLimits(
    xy_m=0.15, z_m=0.1, angle_rad=np.radians(15.0), min_margin=0.1, max_condition=20.0
)
"""The plan box of the hexapod (platform radius 293 mm): ±150 mm, ±100 mm, ±15 deg."""
TRACKER = np.array([0.5, -0.3, 0.2, 0.01, -0.02, 0.03])
TARGET = np.array([0.01, 0.02, 0.05, 0.0, 0.01, -0.01])


@pytest.fixture(scope="module")
def nominal() -> StewartRobot:
    return StewartRobot.preset("linuxcnc-hexapod")


@pytest.fixture(scope="module")
def truth() -> StewartRobot:
    return StewartRobot.preset("linuxcnc-hexapod-as-built")


def test_the_parameters_are_seven_per_strut_plus_the_frames(
    nominal: StewartRobot, truth: StewartRobot
) -> None:
    space = ParameterSpace(nominal)
    per_leg = [p for p in space.parameters if p.leg is not None]
    assert len(space) == 54 and len(per_leg) == 42
    assert {p.group for p in per_leg} == {"strut_offset", "platform_joint", "base_joint"}
    assert [p.name for p in per_leg if p.leg == 2] == [
        "o[2]",
        "a[2].x",
        "a[2].y",
        "a[2].z",
        "b[2].x",
        "b[2].y",
        "b[2].z",
    ]
    values = space.values(truth.spec)
    rebuilt = space.robot(values)
    poses, _ = sample_candidates(nominal, 50, seed=3, limits=HEXAPOD_LIMITS)
    np.testing.assert_allclose(rebuilt.ik(poses), truth.ik(poses), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(space.values(rebuilt.spec), values)
    with pytest.raises(CalibrationError, match=r"'l_at\[1\]'.*6-UPS robot are .*o\[i\]"):
        space.index(["l_at[1]"])


def _reference(values: NDArray[np.complex128], space: ParameterSpace) -> Reference:
    """The independent model of a (complex) parameter vector, by parameter name."""
    base = np.zeros((6, 3), dtype=complex)
    platform = np.zeros((6, 3), dtype=complex)
    offsets = np.zeros(6, dtype=complex)
    for value, parameter in zip(values, space.parameters, strict=True):
        if parameter.leg is None:
            continue
        leg = parameter.leg - 1
        if parameter.group == "strut_offset":
            offsets[leg] = value
        else:
            axis = "xyz".index(parameter.name[-1])
            (platform if parameter.group == "platform_joint" else base)[leg, axis] = value
    return Reference(base, platform, offsets)  # type: ignore[arg-type]


def test_the_identification_jacobian_agrees_with_the_independent_model(nominal: StewartRobot) -> None:
    space = ParameterSpace(nominal)
    poses, _ = sample_candidates(nominal, 40, seed=5, limits=HEXAPOD_LIMITS)
    model = MeasurementModel(space, nominal.ik(poses), poses)  # exact data, identity frames
    x0 = space.values()
    legs = np.flatnonzero([p.leg is not None for p in space.parameters])
    # Unweighted: d(strut residual) / d(scaled parameter), central differences of Parapose's residual
    # against the complex step of the NumPy model.
    ours = finite_difference_jacobian(
        lambda z: model.angle_residuals(x0 + space.scale_si * z).ravel(), np.zeros(x0.size), legs
    )
    step = 1e-30
    theirs = np.empty_like(ours)
    for k, column in enumerate(legs):
        shifted = x0.astype(complex)
        shifted[column] += 1j * step * space.scale_si[column]
        reference = _reference(shifted, space)
        theirs[:, k] = np.concatenate([reference.struts(pose).imag / step for pose in poses])
    # Central differences over a 0.1 µm step of 0.75 m struts: rounding ~1e-16 * 0.75 m / 2e-7 m.
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-8 * np.abs(theirs).max())
    # Weighted: W_i = S (dq/dpose)^-1 with the NumPy model's pose Jacobian.
    scale = np.array([1.0, 1.0, 1.0, *(3 * [nominal.platform_radius])]) / 1e-3
    real = _reference(x0.astype(complex), space)
    weighted = np.vstack(
        [
            scale[:, None] * np.linalg.solve(real.pose_jacobian(pose), theirs[6 * i : 6 * i + 6])
            for i, pose in enumerate(poses)
        ]
    )
    np.testing.assert_allclose(model.jacobian(x0, legs), weighted, rtol=0, atol=1e-7 * np.abs(weighted).max())


def test_the_gauge_freedoms_are_held_and_named(nominal: StewartRobot) -> None:
    poses, _ = sample_candidates(nominal, 200, seed=7, limits=HEXAPOD_LIMITS)
    analysis = check_plan(nominal, poses[:60])
    # A rigid motion of the six base joints is the tracker frame's, of the platform joints the
    # target frame's: 6 + 6 coordinates held, every strut offset estimated.
    assert len(analysis.fixed) == 12 and len(analysis.free) == 42
    assert sum(name.startswith("a[") for name in analysis.fixed) == 6
    assert sum(name.startswith("b[") for name in analysis.fixed) == 6
    assert all(f"o[{leg}]" in analysis.free for leg in range(1, 7))
    held_base = next(name for name in analysis.fixed if name.startswith("b["))
    assert any(name.startswith("tracker.") for name, _ in analysis.equivalents[held_base])
    held_platform = next(name for name in analysis.fixed if name.startswith("a["))
    assert any(name.startswith("target.") for name, _ in analysis.equivalents[held_platform])
    assert analysis.condition < 1e4


def test_the_as_built_hexapod_is_identified_to_a_hundredth_of_a_millimetre(
    nominal: StewartRobot, truth: StewartRobot
) -> None:
    plan = plan_poses(nominal, 500, seed=1, candidates=3000, limits=HEXAPOD_LIMITS)
    data = synthesize(truth, plan.angles, noise_mm=0.03, tracker_pose=TRACKER, target_pose=TARGET, seed=3)
    result = calibrate(nominal, data.angles, data.poses)
    assert result.converged and len(result.identifiability.free) == 42
    held_poses, _ = sample_candidates(nominal, 400, seed=99, limits=HEXAPOD_LIMITS)
    held = synthesize(truth, nominal.ik(held_poses[:100]), tracker_pose=TRACKER, target_pose=TARGET)
    summary = result.validate(held).summary()
    before, after = np.max(summary["before"]["max_mm"]), np.max(summary["after"]["max_mm"])
    # 0.03 mm noise over 500 poses x 6 equations for 42 parameters: the prediction error's rms is about
    # 0.03 * sqrt(42 / 3000) = 0.0035 mm per axis, its max over 100 held-out poses ~2.5 times that
    # (measured: 0.0076 mm max, 0.0033 mm rms; 300 poses gave 0.0103 mm, past the 0.01 mm).
    assert before > 0.1 and after <= 0.01, (before, after)
    assert np.max(summary["after"]["rms_mm"]) <= 0.03 * np.sqrt(42 / 3000) * 1.5


def test_plan_synthesize_fit_of_a_stewart_through_the_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], truth: StewartRobot
) -> None:
    plan, data, held = tmp_path / "plan.csv", tmp_path / "data.csv", tmp_path / "held.csv"
    box = ["--xy-mm", "150", "--z-mm", "100", "--angle-deg", "15"]
    code, out, err = run(
        capsys, "calibrate", "plan", "--robot", "linuxcnc-hexapod", "--n", "40", "--candidates", "800",
        *box, "--out", plan, "--json",
    )  # fmt: skip
    assert code == 0, err
    doc = json.loads(out)
    assert doc["joint_unit"] == "mm" and len(doc["plan"][0]["joints_mm"]) == 6
    assert len(doc["identifiability"]["fixed"]) == 12 and plan.read_text().splitlines()[0].endswith(",q6_mm")
    assert run(capsys, "calibrate", "plan", "--robot", "linuxcnc-hexapod", "--n", "20", "--seed", "2",
               *box, "--out", tmp_path / "held-plan.csv")[0] == 0  # fmt: skip
    for source, target in ((plan, data), (tmp_path / "held-plan.csv", held)):
        code, _, err = run(
            capsys, "calibrate", "synthesize", "--plan", source, "--truth", "linuxcnc-hexapod-as-built",
            "--tracker-pose", "500", "-300", "200", "0", "0", "30", "--out", target,
        )  # fmt: skip
        assert code == 0, err
    code, out, err = run(
        capsys, "calibrate", data, "--robot", "linuxcnc-hexapod", "--out", tmp_path / "calibrated.toml",
        "--validation", held, "--json",
    )  # fmt: skip
    assert code == 0, err
    doc = json.loads(out)
    # Noise-free data: the 42 identifiable parameters are found, the held-out poses agree to numerics.
    assert doc["converged"] and len(doc["identifiability"]["free"]) == 42
    assert max(doc["validation"]["after"]["max_mm"]) < 1e-6 < 0.1 < min(doc["validation"]["before"]["max_mm"])
    calibrated = StewartRobot.from_toml(tmp_path / "calibrated.toml")
    offsets = {row["name"]: row["calibrated"] for row in doc["parameters"] if row["name"].startswith("o[")}
    np.testing.assert_allclose(
        [offsets[f"o[{leg}]"] for leg in range(1, 7)], truth.strut_offsets * 1e3, atol=1e-6
    )
    np.testing.assert_allclose(calibrated.strut_offsets, truth.strut_offsets, atol=1e-9)
    code, out, _ = run(
        capsys, "calibrate", "fit", data, "--robot", "linuxcnc-hexapod", "--out", tmp_path / "c.toml"
    )
    assert code == 0 and "offset o (mm)" in out
    code, _, err = run(capsys, "calibrate", "fit", data, "--robot", "thesis", "--out", tmp_path / "d.toml")
    assert code != 0 and "q1_mm..q6_mm joint columns but robot 'thesis' is a 6-RSS robot" in err
    code, _, err = run(
        capsys, "calibrate", "synthesize", "--plan", plan, "--truth", "linuxcnc-hexapod-as-built",
        "--zero-offset-max-deg", "0.5", "--out", tmp_path / "e.csv",
    )  # fmt: skip
    assert code == 2 and "has struts (6-UPS)" in err
