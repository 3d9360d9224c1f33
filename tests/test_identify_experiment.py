"""Experiment CSV files: the loader's refusals name the line and what to fix; a round trip is exact."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parapose.identify import ExperimentFileError, IdentificationError, load_experiment, write_experiment
from parapose.identify.experiment import MIN_SAMPLES, Experiment, load_experiments


def _rows(n: int = MIN_SAMPLES + 5, dt: float = 0.001) -> list[str]:
    return [f"{k * dt:.6f},{10.0 if k >= 5 else 0.0},{0.1 * k},{-0.1 * k}" for k in range(n)]


def _write(tmp_path: Path, lines: list[str], name: str = "pulse.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


HEADER = "t_s,setpoint_deg,angle_deg_1,angle_deg_2"


def test_a_valid_file_loads_in_si_units(tmp_path: Path) -> None:
    path = _write(tmp_path, ["# recorded on the bench", HEADER, *_rows()])
    experiment = load_experiment(path)
    assert experiment.name == "pulse"
    assert experiment.input_kind == "setpoint"
    assert experiment.actuators == ("1", "2")
    assert experiment.samples == MIN_SAMPLES + 5
    assert experiment.dt_s == pytest.approx(0.001)
    assert experiment.input[-1] == pytest.approx(math.radians(10.0))
    assert experiment.angles_rad[3, 1] == pytest.approx(math.radians(-0.3))
    # The initial angle is the mean over the samples before the input changes (5 of them).
    assert experiment.rest_samples() == 5
    assert experiment.initial_angle("1") == pytest.approx(math.radians(0.2))


def test_voltage_and_radian_columns(tmp_path: Path) -> None:
    lines = ["t_s,voltage_V,angle_rad_left", *(f"{k * 0.01},{1.0},{0.5}" for k in range(MIN_SAMPLES))]
    experiment = load_experiment(_write(tmp_path, lines, "v.csv"))
    assert experiment.input_kind == "voltage"
    assert experiment.actuators == ("left",)
    assert experiment.angles_rad[0, 0] == 0.5


@pytest.mark.parametrize(
    ("lines", "line", "code", "words"),
    [
        (["t_s,setpoint_deg"], 1, "missing_columns", "at least one angle_deg"),
        (["time,setpoint_deg,angle_deg_1"], 1, "missing_columns", "expected t_s"),
        (["t_ms,setpoint_deg,angle_deg_1"], 1, "missing_columns", "seconds"),
        (["t_s,setpoint_grad,angle_deg_1"], 1, "unknown_unit", "setpoint_deg"),
        (["t_s,setpoint_deg,angle_mrad_1"], 1, "unknown_unit", "'mrad'"),
        (["t_s,setpoint_deg,angle_deg_1,angle_rad_1"], 1, "duplicate_column", "two angle columns"),
        ([HEADER, "0,0,0,0", "0.001,0,0"], 3, "wrong_length", "3 values"),
        ([HEADER, "0,0,0,0", "0.001,0,abc,0"], 3, "not_a_number", "angle_deg_1 = 'abc'"),
        ([HEADER, "0,0,0,0", "0.001,0,nan,0"], 3, "non_finite", "finite"),
        ([HEADER, "0,0,0,0", "0.001,0,0,0", "0.001,0,0,0"], 4, "duplicated_time", "repeats"),
        ([HEADER, "0,0,0,0", "0.002,0,0,0", "0.001,0,0,0"], 4, "non_monotonic_time", "sort by time"),
        ([HEADER, "0,0,0,0", "0.001,0,0,0"], 1, "too_short", f"at least {MIN_SAMPLES}"),
    ],
)
def test_bad_files_name_the_line(tmp_path: Path, lines: list[str], line: int, code: str, words: str) -> None:
    with pytest.raises(ExperimentFileError) as caught:
        load_experiment(_write(tmp_path, lines))
    assert caught.value.code == code
    assert caught.value.line == line
    assert f"pulse.csv:{line}:" in str(caught.value)
    assert words in str(caught.value)


def test_unequal_spacing_names_the_line(tmp_path: Path) -> None:
    rows = _rows()
    rows[10] = rows[10].replace("0.010000", "0.010500", 1)
    with pytest.raises(ExperimentFileError, match="equally") as caught:
        load_experiment(_write(tmp_path, [HEADER, *rows]))
    assert caught.value.code == "unequal_spacing"
    assert caught.value.line in (12, 13)  # the step into or out of the moved sample


def test_empty_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(ExperimentFileError, match="empty"):
        load_experiment(_write(tmp_path, ["# only a comment"]))
    with pytest.raises(ExperimentFileError) as caught:
        load_experiment(tmp_path / "absent.csv")
    assert caught.value.code == "unreadable"
    with pytest.raises(IdentificationError, match="not a directory"):
        load_experiments(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(IdentificationError, match="no experiment"):
        load_experiments(tmp_path / "empty")


def test_write_then_load_round_trips(tmp_path: Path) -> None:
    t = np.arange(50) * 0.002
    angles = np.column_stack([np.sin(t), np.cos(t)])
    original = Experiment("sine", t, "setpoint", 0.3 * np.sin(t), ("1", "2"), angles)
    loaded = load_experiment(write_experiment(original, tmp_path / "sine.csv", comments=("test",)))
    assert loaded.actuators == original.actuators and loaded.input_kind == "setpoint"
    np.testing.assert_allclose(loaded.angles_rad, angles, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(loaded.input, original.input, rtol=1e-8, atol=1e-12)


def test_no_excitation_is_refused(tmp_path: Path) -> None:
    t = np.arange(100) * 0.001
    flat = Experiment("flat", t, "setpoint", np.zeros(100), ("1",), np.zeros((100, 1)))
    with pytest.raises(IdentificationError, match="constant") as caught:
        flat.check_excitation("1")
    assert caught.value.code == "no_excitation"
    still = Experiment("still", t, "setpoint", np.where(t > 0.05, 0.5, 0.0), ("1",), np.full((100, 1), 1e-4))
    with pytest.raises(IdentificationError, match="did not respond"):
        still.check_excitation("1")
