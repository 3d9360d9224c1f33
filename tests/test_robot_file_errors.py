"""Robot files the core refuses: inconsistent geometry, a bad home pose, TOML syntax, repeated legs
and a singular home: a typed RobotConfigError naming the field, the leg and what to change."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import pytest

from parapose import ParaposeError, Robot, RobotConfigError
from robotfiles import edited_toml, set_leg

# ------------------------------------------------------------------------------------------------
# Inconsistent robot files


CONFIG_CASES = [
    # (edit, code, field, text in the message)
    (
        set_leg(2, "crank_axis", [0.0, 0.0, 1.1]),
        "non_unit_axis",
        "legs[2].crank_axis",
        "length is 1.100000000",
    ),
    (
        set_leg(0, "crank_axis", [0.0, 0.0, 0.0]),
        "non_unit_axis",
        "legs[0].crank_axis",
        "normalise the vector",
    ),
    (set_leg(5, "crank_reference", [1.0, 1.0, 0.0]), "non_unit_axis", "legs[5].crank_reference", "must be 1"),
    (
        set_leg(1, "crank_reference", [math.cos(0.1), 0.0, math.sin(0.1)]),
        "not_orthogonal",
        "legs[1].crank_reference",
        "perpendicular to the axis",
    ),
    (set_leg(2, "l_bt_mm", 0.0), "non_positive_length", "legs[2].l_bt_mm", "must be > 0"),
    (set_leg(4, "l_at_mm", -5.0), "non_positive_length", "legs[4].l_at_mm", "-0.005 m"),
    (
        set_leg(3, "joint_limits_deg", [10.0, -10.0]),
        "invalid_limits",
        "legs[3].joint_limits_deg",
        "min < max",
    ),
    (
        set_leg(3, "joint_limits_deg", [-200.0, 90.0]),
        "invalid_limits",
        "legs[3].joint_limits_deg",
        "-pi <= min",
    ),
    (set_leg(0, "l_z_mm", float("nan")), "non_finite", "legs[0].l_z_mm", "not finite"),
]


@pytest.mark.parametrize(
    ("edit", "code", "field", "text"), CONFIG_CASES, ids=[c[1] + ":" + c[2] for c in CONFIG_CASES]
)
def test_inconsistent_robot_file_is_refused(
    thesis: Robot, edit: Any, code: str, field: str, text: str
) -> None:
    with pytest.raises(RobotConfigError) as caught:
        Robot.from_toml_string(edited_toml(thesis, edit), source="bad.toml")
    error = caught.value
    assert (error.code, error.field, error.source) == (code, field, "bad.toml")
    leg = int(re.match(r"legs\[(\d)\]", field).group(1))  # type: ignore[union-attr]
    message = str(error)
    assert message.startswith("bad.toml: ")
    assert text in message
    assert f"leg {leg + 1}" in message  # people count legs from 1
    assert isinstance(error, ValueError) and isinstance(error, ParaposeError)


@pytest.mark.parametrize(
    ("edit", "code", "leg", "text"),
    [
        (
            lambda doc: doc["home"].__setitem__("position_mm", [0.0, 0.0, 400.0]),
            "home_unreachable",
            1,
            "home pose is unreachable",
        ),
        (set_leg(1, "l_at_mm", 100.0), "home_unreachable", 2, "home pose is unreachable"),
        (set_leg(3, "joint_limits_deg", [5.0, 90.0]), "home_outside_limits", 4, "outside the joint limits"),
        (set_leg(2, "joint_limits_deg", [-90.0, -10.0]), "home_outside_limits", 3, "check theta0"),
    ],
)
def test_home_pose_problems_are_refused(thesis: Robot, edit: Any, code: str, leg: int, text: str) -> None:
    with pytest.raises(RobotConfigError) as caught:
        Robot.from_toml_string(edited_toml(thesis, edit))
    error = caught.value
    assert error.code == code
    # The home pose is the robot-level [home] table; the message names the leg, counted from 1.
    assert error.field == "home"
    assert f"(leg {leg})" in str(error) and text in str(error)
    assert str(error).startswith("<string>: ")


def test_toml_syntax_error(thesis: Robot) -> None:
    with pytest.raises(RobotConfigError) as caught:
        Robot.from_toml_string(thesis.to_toml() + "\n[legs\n")
    assert caught.value.code == "toml_syntax"


def _thesis_with_legs(change: Callable[[list[Any]], None]) -> str:
    from dataclasses import replace

    from parapose.robot.robot_file import load_preset, spec_to_toml

    spec = load_preset("thesis")
    legs = list(spec.legs)
    change(legs)
    return spec_to_toml(replace(spec, legs=tuple(legs)))


def test_a_leg_that_repeats_another_is_refused_at_load_time() -> None:
    def repeat(legs: list[Any]) -> None:
        legs[4] = legs[1]

    with pytest.raises(RobotConfigError) as caught:
        Robot.from_toml_string(_thesis_with_legs(repeat), "dup.toml")
    assert (caught.value.code, caught.value.field) == ("duplicate_leg", "legs[4].platform_joint_mm")
    assert "leg 5 has the same base joint and platform joint as leg 2" in str(caught.value)


def test_legs_sharing_one_joint_are_not_duplicates() -> None:
    def share(legs: list[Any]) -> None:
        from dataclasses import replace

        legs[1] = replace(legs[1], platform_joint_m=legs[0].platform_joint_m)

    try:
        Robot.from_toml_string(_thesis_with_legs(share), "shared.toml")
    except RobotConfigError as error:
        assert error.code != "duplicate_leg", str(error)


def test_a_singular_home_is_refused_at_load_time() -> None:
    def collapse(legs: list[Any]) -> None:
        from dataclasses import replace

        for index, leg in enumerate(legs):
            legs[index] = replace(leg, platform_joint_m=(0.0, 0.0, 0.0), joint_limits_rad=(-math.pi, math.pi))

    with pytest.raises(RobotConfigError) as caught:
        Robot.from_toml_string(_thesis_with_legs(collapse), "singular.toml")
    assert (caught.value.code, caught.value.field) == ("singular_home", "home")
    assert "the home pose is singular" in str(caught.value)
