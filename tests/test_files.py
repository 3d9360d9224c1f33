"""The file-reading layer (parapose.files): units, TOML tables with codes, did-you-mean and locations,
CSV rows with line numbers and unit headers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parapose.errors import FileError, ScenarioError
from parapose.files import tables
from parapose.files.csv import Row, check_time_step, check_width, number_cell, read_rows
from parapose.files.tables import Table
from parapose.files.units import DEG, DEG_S, MM, MS, ONE, PERCENT, UNITS_OF, US, stem


class RefusedError(Exception):
    """What the test readers raise: the code, the line and the problem."""

    def __init__(self, code: str, problem: str, line: int | None = None) -> None:
        super().__init__(f"{code}: {problem}")
        self.code, self.problem, self.line = code, problem, line


def fail(code: str, problem: str) -> RefusedError:
    return RefusedError(code, problem)


def fail_at(code: str, line: int | None, problem: str) -> RefusedError:
    return RefusedError(code, problem, line)


# --- units -----------------------------------------------------------------------------------------


def test_units_convert_exactly_as_the_readers_always_did() -> None:
    assert MM.to_si(118.5) == 0.1185  # dividing: 118.5 * 1e-3 would be 0.11850000000000001
    assert MM.from_si(0.1185) == 118.5
    for degrees in (0.0, 1.0, 35.0, -90.0, 123.456):
        assert DEG.to_si(degrees) == math.radians(degrees)
        assert DEG.from_si(math.radians(degrees)) == math.degrees(math.radians(degrees))
        assert DEG_S.to_si(degrees) == math.radians(degrees)
    assert MS.to_si(35.0) == 35.0 / 1e3 and US.to_si(200.0) == 200.0 / 1e6
    assert PERCENT.to_si(25.0) == 0.25 and ONE.to_si(3.5) == 3.5


def test_units_take_arrays_element_by_element_as_floats() -> None:
    values = np.array([0.0, 1.0, 35.0, -90.0, 123.456, 118.5])
    np.testing.assert_array_equal(DEG.to_si(values), np.radians(values))
    np.testing.assert_array_equal(DEG.from_si(values), np.degrees(values))
    np.testing.assert_array_equal(DEG.to_si(values), [DEG.to_si(float(v)) for v in values])
    np.testing.assert_array_equal(MM.to_si(values), [MM.to_si(float(v)) for v in values])


def test_unit_phrases_and_suffixes() -> None:
    assert MM.phrase == "lengths are given in mm" and DEG.phrase == "angles are given in degrees"
    assert MS.phrase == "in ms" and ONE.phrase == "this value is dimensionless"
    assert stem("l_at_mm") == "l_at" and stem("theta0_deg") == "theta0" and stem("crank_axis") == "crank_axis"
    assert (
        tables.unit_of_key("offset_mm") is MM
        and tables.unit_of_key("offset_deg") is DEG
        and tables.unit_of_key("seed") is ONE
    )
    assert set(UNITS_OF) == {"length", "angle", "time"} and UNITS_OF["length"]["mm"] is MM


# --- values and did-you-mean -----------------------------------------------------------------------


def test_describe_spells_values_as_toml_does() -> None:
    assert tables.describe(True) == "a boolean (true)"
    assert tables.describe("x") == "a string ('x')"
    assert tables.describe([1, 2]) == "an array of 2 values" and tables.describe([1]) == "an array of 1 value"
    assert tables.describe({}) == "a table"
    assert tables.describe(3) == "an integer (3)" and tables.describe(1.5) == "a number (1.5)"


def test_did_you_mean_and_the_unit_aware_key_suggestion() -> None:
    assert tables.did_you_mean("thesi", ["thesis", "other"]) == "; did you mean 'thesis'?"
    assert tables.did_you_mean("zzz", ["thesis"]) == ""
    # A key that differs only by its unit suffix: the file's key and its unit.
    assert (
        tables.suggest_key("l_at_m", ["l_at_mm", "l_bt_mm"])
        == "; did you mean 'l_at_mm'? (lengths are given in mm)"
    )
    assert tables.suggest_key("offset_mn", ["offset_mm", "time_s"]) == "; did you mean 'offset_mm'?"


def test_numbers_are_finite_non_boolean_and_counted() -> None:
    assert tables.read_number(118.5, MM, fail) == 0.1185
    assert tables.read_numbers([1.0, 2, 3.0], 3, DEG, fail) == tuple(math.radians(v) for v in (1.0, 2.0, 3.0))
    cases = [
        (
            lambda: tables.read_number(True, MM, fail),
            "wrong_type",
            "value must be a number, got a boolean (true)",
        ),
        (lambda: tables.read_number(math.nan, MM, fail), "non_finite", "value is nan, which is not finite"),
        (lambda: tables.read_number(10**400, MM, fail), "non_finite", "value is inf"),
        (lambda: tables.read_numbers("z", 3, MM, fail), "wrong_type", "write e.g. [0.0, 0.0, 0.0]"),
        (lambda: tables.read_numbers([1.0], 2, DEG, fail), "wrong_length", "has 1 value, needs exactly 2"),
        (lambda: tables.read_numbers([1.0, "a"], 2, DEG, fail), "wrong_type", "element 1 must be a number"),
    ]
    for call, code, fragment in cases:
        with pytest.raises(RefusedError) as caught:
            call()
        assert caught.value.code == code and fragment in caught.value.problem, caught.value.problem


# --- TOML text and tables --------------------------------------------------------------------------


def test_toml_syntax_names_line_and_column_and_files_their_code(tmp_path: Path) -> None:
    with pytest.raises(RefusedError) as caught:
        tables.parse_toml("a = 1\nb = = 2\n", fail)
    assert caught.value.code == "toml_syntax" and "line 2" in caught.value.problem
    assert "column" in caught.value.problem and "toml.io" in caught.value.problem
    with pytest.raises(RefusedError) as caught:
        tables.read_text(tmp_path / "absent.toml", "scenario", fail, hint=", or use a preset")
    assert caught.value.code == "file_not_found"
    assert caught.value.problem == "scenario file not found; check the path, or use a preset"
    with pytest.raises(RefusedError) as caught:
        tables.read_text(tmp_path / "absent.toml", "actuator model", fail, missing_code="unreadable")
    assert caught.value.code == "unreadable"
    with pytest.raises(RefusedError) as caught:
        tables.read_text(tmp_path, "run", fail)
    assert caught.value.code == "unreadable" and "readable UTF-8 TOML file" in caught.value.problem


def test_table_locations_units_ranges_and_codes() -> None:
    text = '[loop]\nrate_hz = 500\nlatency_ms = 35\nmode = "voltag"\n[[steps]]\ntime_s = true\n'
    root = Table.document(text, "run.toml", ScenarioError)
    loop = root.table("loop")
    assert loop.number("latency_ms", MS) == 35.0 / 1e3
    assert loop.number("absent_ms", MS, 0.5) == 0.5  # a default is SI already
    with pytest.raises(ScenarioError) as caught:
        loop.text("mode", choices=["setpoint", "voltage"])
    error = caught.value
    assert (error.code, error.field, error.source) == ("unknown_choice", "loop.mode", "run.toml")
    assert str(error).startswith("run.toml: loop.mode: 'voltag' is not one of")
    assert "did you mean 'voltage'?" in str(error)
    with pytest.raises(ScenarioError) as caught:
        loop.number("rate_hz", ONE, maximum=100.0)
    assert caught.value.code == "out_of_range" and "500 is out of range; give <= 100" in str(caught.value)
    loop.finish()  # every key was read (a refused one too)
    with pytest.raises(ScenarioError) as caught:
        root.finish()  # [[steps]] was not
    assert (caught.value.code, caught.value.field) == ("unknown_key", "steps")


def test_table_refuses_unknown_and_missing_keys_with_their_location() -> None:
    root = Table.document(
        "[metrics]\nmax_lag_ms = 1.5\n[[steps]]\ntime_s = true\n", "<string>", ScenarioError
    )
    metrics = root.table("metrics")
    metrics.number("max_lag_s", ONE, 1.5)
    with pytest.raises(ScenarioError) as caught:
        metrics.finish()
    assert (caught.value.code, caught.value.field) == ("unknown_key", "metrics.max_lag_ms")
    assert "did you mean 'max_lag_s'?" in str(caught.value)
    steps = root.tables("steps")
    with pytest.raises(ScenarioError) as caught:
        steps[0].number("time_s", ONE)
    assert (caught.value.code, caught.value.field) == ("wrong_type", "steps[0].time_s")
    with pytest.raises(ScenarioError) as caught:
        steps[0].number("offset_s", ONE, fix="give the offset, s")
    assert (caught.value.code, caught.value.field) == ("missing_key", "steps[0].offset_s")
    assert "missing; give the offset, s" in str(caught.value)
    with pytest.raises(ScenarioError) as caught:
        root.table("absent", required=True)
    assert caught.value.code == "missing_key" and "add a [absent] table" in str(caught.value)
    assert isinstance(caught.value, FileError) and isinstance(caught.value, ValueError)


def test_names_that_are_paths() -> None:
    assert (
        tables.looks_like_path("robot.toml")
        and tables.looks_like_path("dir/robot")
        and not tables.looks_like_path("thesis")
    )


# --- CSV -------------------------------------------------------------------------------------------


def test_csv_rows_keep_their_line_numbers(tmp_path: Path) -> None:
    path = tmp_path / "data.csv"
    path.write_text(
        "\ufeff# a comment\n\nt_s, x_mm\n  # indented comment\n0, 1.5\n,\n1,2\n", encoding="utf-8"
    )
    rows = read_rows(path, fail_at)
    assert rows == [Row(3, ("t_s", "x_mm")), Row(5, ("0", "1.5")), Row(7, ("1", "2"))]
    with pytest.raises(RefusedError) as caught:
        read_rows(tmp_path / "absent.csv", fail_at)
    assert (caught.value.code, caught.value.line) == ("file_not_found", None)
    with pytest.raises(RefusedError) as caught:
        read_rows(tmp_path, fail_at)
    assert caught.value.code == "unreadable"


def test_csv_cells_widths_and_times_name_the_line() -> None:
    assert number_cell("1.5", "column x: '1.5'", 4, fail_at) == 1.5
    with pytest.raises(RefusedError) as caught:
        number_cell("abc", "column y: 'abc'", 4, fail_at)
    assert (caught.value.code, caught.value.line) == ("not_a_number", 4)
    assert caught.value.problem == "column y: 'abc' is not a number"
    with pytest.raises(RefusedError) as caught:
        number_cell("inf", "column z: 'inf'", 5, fail_at)
    assert (caught.value.code, caught.value.line) == ("non_finite", 5)
    with pytest.raises(RefusedError) as caught:
        check_width(Row(6, ("1", "2")), 3, fail_at)
    assert (caught.value.code, caught.value.line) == ("wrong_length", 6)
    assert "2 values but the header names 3 columns" in caught.value.problem
    check_time_step(0.0, 0.001, 7, fail_at)
    with pytest.raises(RefusedError) as caught:
        check_time_step(0.5, 0.5, 8, fail_at)
    assert (caught.value.code, caught.value.line) == ("duplicated_time", 8)
    with pytest.raises(RefusedError) as caught:
        check_time_step(1.0, 0.5, 9, fail_at)
    assert (caught.value.code, caught.value.line) == ("non_monotonic_time", 9)
    assert "sort by time" in caught.value.problem


def test_unit_headers_of_the_pose_files_come_from_the_layer(tmp_path: Path) -> None:
    from parapose.files.posecsv import read_pose_csv

    path = tmp_path / "poses.csv"
    path.write_text("x_m,y_mm,z_mm,alpha_rad,beta_deg,gamma_deg\n0.1,118.5,0,0.5,90,1\n", encoding="utf-8")
    _, poses = read_pose_csv(path)
    np.testing.assert_array_equal(poses[0], [0.1, MM.to_si(118.5), 0.0, 0.5, DEG.to_si(90.0), DEG.to_si(1.0)])
    path.write_text("x_cm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n1,2,3,4,5,6\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"line 1: column 'x_cm': unknown unit 'cm'; use x_mm or x_m"):
        read_pose_csv(path)
