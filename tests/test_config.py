"""Tests of the robot description file: parsing, structural errors, presets, writing back."""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import sys
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w

from parapose.errors import RobotConfigError
from parapose.robot.robot_file import (
    LegSpec,
    RobotSpec,
    load_preset,
    load_robot_file,
    parse_robot_toml,
    preset_names,
    spec_to_toml,
    toml_key,
)

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib  # type: ignore[import-not-found, unused-ignore]

REPO = Path(__file__).resolve().parents[1]

# docs/design.md §3, preset `thesis`: B_i x, B_i y, a_i x, a_i y (mm), theta0_i (deg).
THESIS_TABLE = [
    (147.126094542, 29.221777918, 131.467563772, 176.941500000, 21.075658897),
    (-48.256245251, 142.025824392, 87.502052098, 202.325000000, 98.924341103),
    (-98.869849292, 112.804046475, -218.969615870, 25.383500000, 141.075658897),
    (-98.869849292, -112.804046475, -218.969615870, -25.383500000, -141.075658897),
    (-48.256245251, -142.025824392, 87.502052098, -202.325000000, -98.924341103),
    (147.126094542, -29.221777918, 131.467563772, -176.941500000, -21.075658897),
]
DELETE = object()
"""Marker for :func:`edit`: remove the key instead of setting it."""


def robot_doc() -> dict[str, Any]:
    """A valid robot file as a dict: the thesis geometry, shared lengths in [defaults]."""
    return {
        "robot": {"name": "test"},
        "home": {"position_mm": [0.0, 0.0, 118.5], "orientation_deg": [0.0, 0.0, 0.0]},
        "defaults": {"l_z_mm": 39.62, "l_bt_mm": 38.509, "l_at_mm": 163.7236},
        "legs": [
            {"base_joint_mm": [bx, by, 0.0], "platform_joint_mm": [ax, ay, 0.0], "theta0_deg": theta0}
            for bx, by, ax, ay, theta0 in THESIS_TABLE
        ],
    }


def edit(doc: dict[str, Any], path: str, value: object) -> dict[str, Any]:
    """Return a copy of ``doc`` with the value at ``path`` (e.g. ``"legs[2].l_at"``) set or deleted."""
    doc = copy.deepcopy(doc)
    parts = [int(index) if index else key for key, index in re.findall(r"(\w+)|\[(\d+)\]", path)]
    parent: Any = doc
    for part in parts[:-1]:
        parent = parent[part]
    if value is DELETE:
        del parent[parts[-1]]
    else:
        parent[parts[-1]] = value
    return doc


def parse(doc: dict[str, Any]) -> RobotSpec:
    """Parse ``doc`` written out as TOML, with source ``test.toml``."""
    return parse_robot_toml(tomli_w.dumps(doc), source="test.toml")


def parse_error(text: str) -> RobotConfigError:
    """The error that parsing ``text`` raises."""
    with pytest.raises(RobotConfigError) as info:
        parse_robot_toml(text, source="test.toml")
    return info.value


def thesis_text() -> str:
    """The text of the shipped ``thesis.toml``."""
    return (resources.files("parapose.robots") / "thesis.toml").read_text(encoding="utf-8")


def assert_specs_close(actual: RobotSpec, expected: RobotSpec, rel: float = 1e-12) -> None:
    """Assert two specs are equal except ``source``, floats to within ``rel`` relative error."""

    def flat(spec: RobotSpec) -> list[Any]:
        values: list[Any] = [spec.name, spec.description, spec.tool is None, *spec.home, *(spec.tool or ())]
        for leg in spec.legs:
            for value in dataclasses.astuple(leg):
                values.extend(value if isinstance(value, tuple) else (value,))
        return values

    actual_values, expected_values = flat(actual), flat(expected)
    assert len(actual_values) == len(expected_values)
    for got, want in zip(actual_values, expected_values, strict=True):
        if isinstance(want, float):
            assert math.isclose(got, want, rel_tol=rel, abs_tol=0.0), (got, want)
        else:
            assert got == want


# --- the thesis preset ------------------------------------------------------------------------------


def test_preset_names_lists_thesis_sorted() -> None:
    names = preset_names()
    assert "thesis" in names
    assert names == sorted(names)


def test_thesis_preset_has_exact_si_numbers() -> None:
    spec = load_preset("thesis")
    assert spec.name == "thesis"
    assert spec.source == "preset 'thesis'"
    assert "table 5.3" in spec.description
    assert spec.home == (0.0, 0.0, 0.1185, 0.0, 0.0, 0.0)
    assert spec.tool is None
    assert len(spec.legs) == 6
    limit = math.radians(90.0)
    for leg, (bx, by, ax, ay, theta0) in zip(spec.legs, THESIS_TABLE, strict=True):
        # The same arithmetic as crates/parapose-core/src/presets.rs: value / 1000 and to_radians().
        assert leg == LegSpec(
            base_joint_m=(bx / 1000, by / 1000, 0.0),
            crank_axis=(0.0, 0.0, 1.0),
            crank_reference=(1.0, 0.0, 0.0),
            theta0_rad=math.radians(theta0),
            l_z_m=39.62 / 1000,
            l_bt_m=38.509 / 1000,
            l_at_m=163.7236 / 1000,
            platform_joint_m=(ax / 1000, ay / 1000, 0.0),
            joint_limits_rad=(-limit, limit),
            ik_branch=0,
        )


def test_unknown_preset_lists_available_names() -> None:
    with pytest.raises(RobotConfigError) as info:
        load_preset("thesi")
    error = info.value
    assert error.code == "unknown_preset"
    assert "unknown robot preset 'thesi'" in str(error)
    assert "available presets: thesis" in str(error)
    assert "did you mean 'thesis'?" in str(error)
    assert "load_robot_file" in str(error)


# --- resolution: per-leg values, [defaults], built-in fallbacks ----------------------------------------


def test_built_in_fallbacks_apply_when_neither_leg_nor_defaults_sets_a_key() -> None:
    spec = parse(robot_doc())
    assert spec.description == ""
    assert spec.source == "test.toml"
    for leg in spec.legs:
        assert leg.crank_axis == (0.0, 0.0, 1.0)
        assert leg.crank_reference == (1.0, 0.0, 0.0)
        assert leg.joint_limits_rad == (-math.pi / 2, math.pi / 2)
        assert leg.ik_branch == 0
        assert leg.l_at_m == 163.7236 / 1000


def test_leg_values_override_defaults_which_override_fallbacks() -> None:
    doc = robot_doc()
    doc["defaults"].update(joint_limits_deg=[-60.0, 60.0], ik_branch="minus", crank_axis=[0.0, 0.0, -1.0])
    doc["legs"][1].update(l_at_mm=170, ik_branch="plus", joint_limits_deg=[-45.0, 30.0])
    doc["legs"][4]["crank_reference"] = [0.0, 1.0, 0.0]
    spec = parse(doc)
    assert spec.legs[1].l_at_m == pytest.approx(0.170, rel=1e-15)
    assert isinstance(spec.legs[1].l_at_m, float)
    assert [leg.l_at_m for i, leg in enumerate(spec.legs) if i != 1] == [163.7236 / 1000] * 5
    assert [leg.ik_branch for leg in spec.legs] == [-1, 1, -1, -1, -1, -1]
    assert spec.legs[1].joint_limits_rad == pytest.approx((math.radians(-45.0), math.radians(30.0)))
    assert spec.legs[0].joint_limits_rad == pytest.approx((math.radians(-60.0), math.radians(60.0)))
    assert all(leg.crank_axis == (0.0, 0.0, -1.0) for leg in spec.legs)
    assert spec.legs[4].crank_reference == (0.0, 1.0, 0.0)
    assert spec.legs[3].crank_reference == (1.0, 0.0, 0.0)


def test_home_and_tool_are_converted_to_metres_and_radians() -> None:
    doc = robot_doc()
    doc["home"] = {"position_mm": [1.0, -2.0, 120.0], "orientation_deg": [10.0, -20.0, 180.0]}
    doc["tool"] = {"position_mm": [0.0, 0.0, 55.5], "orientation_deg": [0.0, 90.0, 0.0]}
    spec = parse(doc)
    assert spec.home == pytest.approx((1e-3, -2e-3, 0.120, math.radians(10), math.radians(-20), math.pi))
    assert spec.tool == pytest.approx((0.0, 0.0, 0.0555, 0.0, math.pi / 2, 0.0))


def test_spec_is_immutable() -> None:
    spec = load_preset("thesis")
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.name = "other"  # type: ignore[misc, unused-ignore]
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.legs[0].l_at_m = 1.0  # type: ignore[misc, unused-ignore]


# --- structural errors ---------------------------------------------------------------------------------

ERROR_CASES = [
    # (path to edit, new value, code, field, fragments of the message)
    ("legs[2].l_at", 163.0, "unknown_key", "legs[2].l_at",
     ["legs[2] (leg 3): unknown key 'l_at'; did you mean 'l_at_mm'? (lengths are given in mm)"]),
    ("legs[0].theta0_rad", 0.3, "unknown_key", "legs[0].theta0_rad",
     ["leg 1", "did you mean 'theta0_deg'? (angles are given in degrees)"]),
    ("defaults.l_bt_m", 0.038, "unknown_key", "defaults.l_bt_m", ["did you mean 'l_bt_mm'?", "in mm"]),
    ("defaults.crank_axs", [0.0, 0.0, 1.0], "unknown_key", "defaults.crank_axs",
     ["did you mean 'crank_axis'?"]),
    ("leg", [], "unknown_key", "leg", ["unknown key 'leg'; did you mean 'legs'?"]),
    ("robot.nmae", "x", "unknown_key", "robot.nmae", ["did you mean 'name'?"]),
    ("home.frobnicate", 1, "unknown_key", "home.frobnicate",
     ["remove it, or use one of: position_mm, orientation_deg"]),
    ("defaults.l_at_mm", DELETE, "missing_key", "legs[0].l_at_mm",
     ["legs[0] (leg 1): missing key 'l_at_mm'", "in this [[legs]] table", "[defaults]", "in mm"]),
    ("legs[4].theta0_deg", DELETE, "missing_key", "legs[4].theta0_deg", ["(leg 5)", "in degrees"]),
    ("home", DELETE, "missing_key", "home", ["missing key 'home'", "add a [home] table", "position_mm"]),
    ("home.orientation_deg", DELETE, "missing_key", "home.orientation_deg",
     ["add orientation_deg = [alpha, beta, gamma] to [home]"]),
    ("robot.name", DELETE, "missing_key", "robot.name", ['add name = "..." to [robot]']),
    ("robot", DELETE, "missing_key", "robot", ["add a [robot] table"]),
    ("legs", DELETE, "missing_key", "legs", ["add 6 [[legs]] tables"]),
    ("defaults.l_at_mm", True, "wrong_type", "defaults.l_at_mm",
     ["defaults.l_at_mm: value must be a number, got a boolean (true)", "in mm"]),
    ("legs[1].base_joint_mm", [1.0, False, 0.0], "wrong_type", "legs[1].base_joint_mm",
     ["(leg 2)", "element 1 must be a number, got a boolean (false)"]),
    ("legs[3].crank_axis", "z", "wrong_type", "legs[3].crank_axis",
     ["expected an array of 3 numbers, got a string ('z')", "[0.0, 0.0, 0.0]"]),
    ("legs[3].theta0_deg", "21.0", "wrong_type", "legs[3].theta0_deg", ["got a string ('21.0')"]),
    ("robot.name", 3, "wrong_type", "robot.name", ["expected a string", "in quotes"]),
    ("robot.description", ["a"], "wrong_type", "robot.description", ["expected a string"]),
    ("defaults", 5, "wrong_type", "defaults", ["write it as a [defaults] table"]),
    ("legs", {"theta0_deg": 1.0}, "wrong_type", "legs",
     ["expected an array of tables, got a table", "[[legs]] table (double brackets)"]),
    ("legs[0]", 5, "wrong_type", "legs[0]", ["(leg 1): expected a table", "[[legs]]"]),
    ("legs[0].ik_branch", 1, "wrong_type", "legs[0].ik_branch", ['"auto", "plus", "minus"']),
    ("home.position_mm", [0.0, 118.5], "wrong_length", "home.position_mm",
     ["has 2 values, needs exactly 3", "in mm"]),
    ("legs[5].joint_limits_deg", [90.0], "wrong_length", "legs[5].joint_limits_deg",
     ["(leg 6)", "has 1 value, needs exactly 2", "in degrees"]),
    ("defaults.l_bt_mm", math.nan, "non_finite", "defaults.l_bt_mm",
     ["value is nan", "give a finite number"]),
    ("legs[2].platform_joint_mm", [0.0, math.inf, 0.0], "non_finite", "legs[2].platform_joint_mm",
     ["(leg 3)", "element 1 is inf, which is not finite"]),
    ("home.orientation_deg", [0.0, 0.0, -math.inf], "non_finite", "home.orientation_deg",
     ["element 2 is -inf"]),
    ("legs[0].ik_branch", "plsu", "bad_branch", "legs[0].ik_branch",
     ["unknown IK branch 'plsu'", 'use one of "auto", "plus", "minus"', "did you mean 'plus'?"]),
    ("defaults.ik_branch", "+1", "bad_branch", "defaults.ik_branch", ["'+1'"]),
]  # fmt: skip


@pytest.mark.parametrize(("path", "value", "code", "field", "fragments"), ERROR_CASES)
def test_structural_error(path: str, value: object, code: str, field: str, fragments: list[str]) -> None:
    error = parse_error(tomli_w.dumps(edit(robot_doc(), path, value)))
    assert error.code == code
    assert error.field == field
    assert error.source == "test.toml"
    assert str(error).startswith("test.toml: ")
    for fragment in fragments:
        assert fragment in str(error)
    assert isinstance(error, ValueError)


@pytest.mark.parametrize("count", [0, 5, 7])
def test_wrong_number_of_legs(count: int) -> None:
    doc = robot_doc()
    doc["legs"] = (doc["legs"] * 2)[:count]
    error = parse_error(tomli_w.dumps(doc))
    assert error.code == "leg_count"
    assert error.field == "legs"
    assert f"found {count} [[legs]] tables, need exactly 6" in str(error)
    assert ("add 1" if count == 5 else "remove 1" if count == 7 else "add 6") in str(error)


def test_nan_literal_in_toml_is_refused() -> None:
    text = thesis_text().replace("l_at_mm = 163.7236", "l_at_mm = nan")
    assert "nan" in text
    error = parse_error(text)
    assert (error.code, error.field) == ("non_finite", "defaults.l_at_mm")


def test_syntax_error_reports_line_and_column() -> None:
    error = parse_error('[robot]\nname = "x"\nl_at_mm = 1.0 2.0\n')
    assert error.code == "toml_syntax"
    assert error.field is None
    assert "invalid TOML" in str(error)
    assert "line 3" in str(error)
    assert "column" in str(error)


def test_integer_values_are_accepted_as_numbers() -> None:
    spec = parse(edit(robot_doc(), "legs[0].base_joint_mm", [147, 29, 0]))
    assert spec.legs[0].base_joint_m == (147 / 1000, 29 / 1000, 0.0)
    assert all(isinstance(x, float) for x in spec.legs[0].base_joint_m)


# --- files ---------------------------------------------------------------------------------------------


def test_load_robot_file_reads_a_file(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text(thesis_text(), encoding="utf-8")
    for given in (path, str(path)):
        spec = load_robot_file(given)
        assert spec.source == str(path)
        assert dataclasses.replace(spec, source="x") == dataclasses.replace(load_preset("thesis"), source="x")


def test_load_robot_file_errors_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text(tomli_w.dumps(edit(robot_doc(), "legs[2].l_at", 1.0)), encoding="utf-8")
    with pytest.raises(RobotConfigError) as info:
        load_robot_file(path)
    assert (info.value.code, info.value.source) == ("unknown_key", str(path))
    assert str(info.value).startswith(f"{path}: legs[2] (leg 3): unknown key 'l_at'")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(RobotConfigError) as info:
        load_robot_file(tmp_path / "nope.toml")
    assert info.value.code == "file_not_found"
    assert "nope.toml" in str(info.value)
    assert "check the path" in str(info.value)
    assert "thesis" in str(info.value)


@pytest.mark.parametrize("kind", ["directory", "not_utf8"])
def test_unreadable_file(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "robot.toml"
    if kind == "directory":
        path.mkdir()
    else:
        path.write_bytes(b'[robot]\nname = "\xff\xfe"\n')
    with pytest.raises(RobotConfigError) as info:
        load_robot_file(path)
    assert info.value.code == "unreadable"
    assert "give a readable UTF-8 TOML file" in str(info.value)


# --- writing back ----------------------------------------------------------------------------------------


def test_thesis_round_trips_through_toml() -> None:
    spec = load_preset("thesis")
    text = spec_to_toml(spec)
    assert "[defaults]" not in text
    assert text.count("[[legs]]") == 6
    assert "[tool]" not in text
    written = tomllib.loads(text)
    assert all(len(leg) == 10 for leg in written["legs"])
    assert written["legs"][0]["ik_branch"] == "auto"
    assert written["legs"][0]["l_at_mm"] == pytest.approx(163.7236, rel=1e-15)
    back = parse_robot_toml(text)
    assert back.source == "<string>"
    assert_specs_close(back, spec)


def random_spec(rng: np.random.Generator) -> RobotSpec:
    """A structurally valid spec with random values over many magnitudes (geometry not meaningful)."""

    def numbers(count: int) -> tuple[Any, ...]:
        return tuple(float(x) for x in rng.choice([-1.0, 1.0], count) * 10.0 ** rng.uniform(-6, 3, count))

    legs = tuple(
        LegSpec(
            base_joint_m=numbers(3),
            crank_axis=numbers(3),
            crank_reference=numbers(3),
            theta0_rad=numbers(1)[0],
            l_z_m=numbers(1)[0],
            l_bt_m=numbers(1)[0],
            l_at_m=numbers(1)[0],
            platform_joint_m=numbers(3),
            joint_limits_rad=numbers(2),
            ik_branch=int(rng.choice([-1, 0, 1])),
        )
        for _ in range(6)
    )
    tool = numbers(6) if rng.random() < 0.5 else None
    return RobotSpec("random", 'with "quotes"\nand a newline', legs, numbers(6), tool, "random")


def test_random_specs_round_trip_to_1e_12() -> None:
    rng = np.random.default_rng(20240611)
    specs = [random_spec(rng) for _ in range(50)]
    assert any(spec.tool is None for spec in specs)
    assert any(spec.tool is not None for spec in specs)
    for spec in specs:
        assert_specs_close(parse_robot_toml(spec_to_toml(spec)), spec)


# --- core field names ---------------------------------------------------------------------------------


def test_toml_key_maps_core_fields_to_file_keys() -> None:
    expected = {
        "base_joint": "base_joint_mm",
        "crank_axis": "crank_axis",
        "crank_reference": "crank_reference",
        "theta0": "theta0_deg",
        "l_z": "l_z_mm",
        "l_bt": "l_bt_mm",
        "l_at": "l_at_mm",
        "platform_joint": "platform_joint_mm",
        "joint_limits": "joint_limits_deg",
        "home": "home",
        "tool": "tool",
    }
    assert {field: toml_key(field) for field in expected} == expected
    with pytest.raises(ValueError, match="unknown core field 'l_at_mm'"):
        toml_key("l_at_mm")
