"""6-UPS robot files (``kind = "ups"``), presets and :class:`parapose.StewartRobot` (issue 14).

The presets against the Rust core's to the last digit; the file's refusals (mixing kinds, a
crank key in a strut file, struts that cannot reach home, a repeated leg, a singular home) naming
the leg and the key; the trajectory check naming the sample, the leg and the limit.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import tomli_w

import parapose
from parapose import _core  # noqa: PLC2701 - the extension itself, for the Rust preset
from parapose.errors import ForwardKinematicsError, InvalidInputError, RobotConfigError, UnreachablePoseError
from parapose.robot.file_schema import LEG_KEYS_BY_KIND
from parapose.robot.robot_file import parse_robot_toml
from parapose.robot.ups_file import UPS_LEG_KEYS, parse_ups_robot_toml, ups_preset_names

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib  # type: ignore[import-not-found, unused-ignore]

StewartRobot = parapose.StewartRobot


@pytest.fixture(scope="module")
def hexapod() -> parapose.StewartRobot:
    return StewartRobot.preset("linuxcnc-hexapod")


def test_the_schema_is_the_kind_table() -> None:
    assert tuple(UPS_LEG_KEYS) == LEG_KEYS_BY_KIND["ups"]


def test_the_presets_are_the_cores(hexapod: parapose.StewartRobot) -> None:
    assert ups_preset_names() == ["linuxcnc-hexapod", "linuxcnc-hexapod-as-built"]
    core = _core.UpsModel.builtin_linuxcnc_hexapod()
    for name in ("base_joints", "platform_joints", "strut_offsets", "strokes", "home"):
        np.testing.assert_array_equal(getattr(hexapod, name), getattr(core, name), err_msg=name)
    np.testing.assert_array_equal(hexapod.cone_limits, np.radians(np.full((6, 2), 30.0)))
    assert (hexapod.kind, hexapod.joint_unit) == ("ups", "m")


def test_the_as_built_twin_differs_by_its_seeded_errors(hexapod: parapose.StewartRobot) -> None:
    built = StewartRobot.preset("linuxcnc-hexapod-as-built")
    joint_errors_mm = (
        np.concatenate(
            [built.base_joints - hexapod.base_joints, built.platform_joints - hexapod.platform_joints]
        )
        * 1e3
    )
    assert 0.2 < joint_errors_mm.std() < 0.8 and np.abs(joint_errors_mm).max() < 2.0
    assert 0.05 < np.abs(built.strut_offsets * 1e3).max() < 1.5
    q_nominal, q_built = hexapod.ik(hexapod.home), built.ik(built.home)
    assert 0.0 < np.abs(q_built - q_nominal).max() < 3e-3


def test_a_file_round_trips(hexapod: parapose.StewartRobot) -> None:
    again = StewartRobot.from_toml_string(hexapod.to_toml())
    np.testing.assert_allclose(again.base_joints, hexapod.base_joints, rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(again.strokes, hexapod.strokes, rtol=1e-15)
    assert again.spec.legs[0].base_neutral_axis is None


def test_ik_and_fk_round_trip(hexapod: parapose.StewartRobot) -> None:
    pose = np.array([0.03, -0.02, 0.53, 0.02, -0.01, 0.03])
    q = hexapod.ik(pose)
    np.testing.assert_allclose(hexapod.fk(q), pose, rtol=0, atol=1e-12)
    times = np.arange(0, 20, 0.01)
    s = np.sin(times / 2)
    circle = np.column_stack([0.05 * s, 0.05 * np.cos(times / 2), 0.508 + 0.025 * s, *(0.035 * s,) * 3])
    np.testing.assert_allclose(hexapod.fk(hexapod.ik(circle), guess=circle[0]), circle, rtol=0, atol=1e-12)
    assert hexapod.jacobian(pose).shape == hexapod.line_jacobian(pose).shape == (6, 6)
    assert hexapod.singularity(hexapod.home)[0] == "none"
    assert 1.0 <= hexapod.condition_number(pose) < 100.0


def test_the_circle_is_feasible_within_the_designs_figures(hexapod: parapose.StewartRobot) -> None:
    times = np.arange(0, 20, 0.001)
    s = np.sin(times / 2)
    circle = np.column_stack([0.05 * s, 0.05 * np.cos(times / 2), 0.508 + 0.025 * s, *(0.035 * s,) * 3])
    report = hexapod.check_trajectory(circle, times)
    assert report.feasible, report.describe()
    assert report.worst_stroke_margin_m[0] > 0.150 - 0.058  # ±58 mm of stroke
    assert max(report.worst_base_cone_rad[0], report.worst_platform_cone_rad[0]) < np.radians(5)
    assert report.max_joint_speed_m_s[0] < 0.030  # 29 mm/s peak


def test_a_trajectory_past_a_limit_names_sample_leg_and_limit(hexapod: parapose.StewartRobot) -> None:
    poses = np.repeat(hexapod.home[None, :], 5, axis=0)
    poses[3, 5] = 0.6  # a yaw that tilts the platform joints of legs 1, 3, 5 by 31.8 deg
    report = hexapod.check_trajectory(poses)
    assert report.first_failure is not None
    sample, leg, reason, value, limit = report.first_failure
    assert np.degrees(value) == pytest.approx(31.757, abs=1e-3)
    assert (sample, leg, reason) == (3, 1, "platform_cone") and limit == pytest.approx(np.radians(30))
    with pytest.raises(
        UnreachablePoseError,
        match=r"sample 3, leg 1: platform joint tilted 31\.757 deg, past its cone limit 30\.000 deg",
    ) as raised:
        report.raise_if_infeasible()
    assert raised.value.samples == (3,)
    with pytest.raises(UnreachablePoseError, match="sample 3, leg 1: platform joint tilted"):
        hexapod.ik(poses)
    low = hexapod.home + np.array([0, 0, -0.3, 0, 0, 0])
    with pytest.raises(UnreachablePoseError, match=r"strut reading .* mm past its stroke end 605\.560 mm"):
        hexapod.ik(low)
    q, ok = hexapod.ik(poses, strict=False)
    assert ok.tolist() == [True, True, True, False, True] and np.isnan(q[3]).all()


def test_fk_refuses_readings_outside_the_stroke(hexapod: parapose.StewartRobot) -> None:
    q = hexapod.ik(hexapod.home)
    q[4] = 0.95
    with pytest.raises(
        InvalidInputError, match=r"sample 0, leg 5: 950\.000 mm is outside its stroke"
    ) as raised:
        hexapod.fk(q)
    assert raised.value.code == "outside_stroke"
    mirrored = np.array([0.0, 0.0, -0.5, 0.0, 0.0, 0.0])
    with pytest.raises(ForwardKinematicsError, match="verification_failed"):
        hexapod.fk(hexapod.ik(hexapod.home), guess=mirrored)


def _edited(change: Callable[[dict[str, Any]], object], preset: str = "linuxcnc-hexapod") -> str:
    """The preset's robot file with ``change`` applied to its TOML document."""
    robot = StewartRobot.preset(preset) if preset != "thesis" else parapose.Robot.preset("thesis")
    doc = tomllib.loads(robot.to_toml())
    change(doc)
    return tomli_w.dumps(doc)


def test_mixing_kinds_is_refused_naming_the_key() -> None:
    with pytest.raises(RobotConfigError) as raised:
        StewartRobot.from_toml_string(_edited(lambda doc: doc["legs"][2].update(l_at_mm=160.0)))
    assert (raised.value.code, raised.value.field) == ("other_kind_key", "legs[2].l_at_mm")
    assert 'kind = "rss"' in str(raised.value)
    with pytest.raises(RobotConfigError) as raised:
        parse_robot_toml(_edited(lambda doc: None))
    assert (raised.value.code, raised.value.field) == ("wrong_kind", "robot.kind")
    with pytest.raises(RobotConfigError) as raised:
        parse_ups_robot_toml(_edited(lambda doc: doc["robot"].pop("kind")))
    assert raised.value.code == "wrong_kind"
    with pytest.raises(RobotConfigError) as raised:
        parapose.Robot.from_toml_string(
            _edited(lambda doc: doc["legs"][4].update(stroke_mm=[600, 900]), "thesis")
        )
    assert (raised.value.code, raised.value.field) == ("other_kind_key", "legs[4].stroke_mm")
    with pytest.raises(RobotConfigError) as raised:
        parse_ups_robot_toml(_edited(lambda doc: doc["robot"].update(kind="upss")))
    assert raised.value.code == "bad_kind"


def test_geometric_refusals_name_the_leg_and_key() -> None:
    with pytest.raises(RobotConfigError) as raised:
        StewartRobot.from_toml_string(_edited(lambda doc: doc["legs"][3].update(stroke_mm=[605.56, 705.56])))
    assert (raised.value.code, raised.value.field) == ("home_outside_stroke", "legs[3].stroke_mm")
    assert "legs[3].stroke_mm (leg 4): the home pose needs a joint value of 755.5" in str(raised.value)
    with pytest.raises(RobotConfigError) as raised:
        StewartRobot.from_toml_string(_edited(lambda doc: doc["legs"].__setitem__(4, doc["legs"][1])))
    assert (raised.value.code, raised.value.field) == ("duplicate_leg", "legs[4].platform_joint_mm")
    assert "leg 5 has the same base joint and platform joint as leg 2" in str(raised.value)

    def one_point(doc: dict[str, Any]) -> None:
        # Six lines through one platform point: the platform turns about it freely (distinct bases).
        for index, leg in enumerate(doc["legs"]):
            leg["platform_joint_mm"] = [0.0, 0.0, 0.0]
            leg["base_joint_mm"][2] = float(index)

    with pytest.raises(RobotConfigError) as raised:
        StewartRobot.from_toml_string(_edited(one_point))
    assert (raised.value.code, raised.value.field) == ("singular_home", "home")
    tilted = _edited(
        lambda doc: doc["legs"][1].update(base_neutral_axis=[0.0, 0.0, 1.0], base_cone_limit_deg=10.0)
    )
    with pytest.raises(RobotConfigError) as raised:
        StewartRobot.from_toml_string(tilted)
    assert (raised.value.code, raised.value.field) == ("home_outside_cone", "legs[1].base_cone_limit_deg")
    with pytest.raises(RobotConfigError) as raised:
        StewartRobot.from_toml_string(_edited(lambda doc: doc["legs"][0].pop("stroke_mm")))
    assert (raised.value.code, raised.value.field) == ("missing_key", "legs[0].stroke_mm")
