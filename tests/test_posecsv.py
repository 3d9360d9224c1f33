"""Tests of the pose and joint-angle CSV files: round trips, units, comments and every error."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parapose import InvalidInputError
from parapose.files.posecsv import read_angle_csv, read_pose_csv, write_angle_csv, write_pose_csv

DATA = Path(__file__).parent / "data" / "thesis-robot-ik-vectors.csv"

POSES = np.array(
    [
        [0.0, 0.0, 0.1185, 0.0, 0.0, 0.0],
        [0.0123456789, -0.00987654321, 0.12, 0.0175, -0.02, 0.05],
        [-0.017, 0.017, 0.1265, -0.3, 0.25, -1.0],
    ]
)
TIMES = np.array([0.0, 0.001, 0.5])


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "in.csv"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("length_unit", "angle_unit"), [("mm", "deg"), ("m", "rad"), ("mm", "rad"), ("m", "deg")]
)
def test_pose_round_trip_in_every_unit(tmp_path: Path, length_unit: str, angle_unit: str) -> None:
    path = write_pose_csv(tmp_path / "p.csv", POSES, TIMES, angle_unit=angle_unit, length_unit=length_unit)
    header = path.read_text().splitlines()[0]
    lengths = ",".join(f"{axis}_{length_unit}" for axis in ("x", "y", "z"))
    angles = ",".join(f"{axis}_{angle_unit}" for axis in ("alpha", "beta", "gamma"))
    assert header == f"t_s,{lengths},{angles}"
    times, poses = read_pose_csv(path)
    assert times is not None
    np.testing.assert_array_equal(times, TIMES)
    np.testing.assert_allclose(poses, POSES, rtol=1e-14, atol=1e-17)


def test_decimal_values_are_written_without_noise(tmp_path: Path) -> None:
    path = write_pose_csv(tmp_path / "p.csv", POSES[:1])
    assert path.read_text().splitlines()[1] == "0,0,118.5,0,0,0"


def test_angle_round_trip_without_times(tmp_path: Path) -> None:
    angles = np.radians([[10.0, -20.0, 30.5, 0.0, -0.25, 89.0]])
    path = write_angle_csv(tmp_path / "a.csv", angles)
    assert path.read_text().splitlines() == [
        "theta1_deg,theta2_deg,theta3_deg,theta4_deg,theta5_deg,theta6_deg",
        "10,-20,30.5,0,-0.25,89",
    ]
    times, read = read_angle_csv(path)
    assert times is None
    np.testing.assert_allclose(read, angles, rtol=1e-15)


def test_extra_columns_are_written_and_ignored_when_read(tmp_path: Path) -> None:
    path = write_pose_csv(tmp_path / "p.csv", POSES, extra_columns={"reachable": [1, 0, 1]})
    assert path.read_text().splitlines()[0].endswith(",gamma_deg,reachable")
    assert path.read_text().splitlines()[2].endswith(",0")
    np.testing.assert_allclose(read_pose_csv(path)[1], POSES, rtol=1e-14)


def test_one_file_holds_poses_and_angles_in_any_column_order() -> None:
    # The test vectors (m, rad) have the pose columns first, then the angle columns, and a comment line.
    times, poses = read_pose_csv(DATA)
    _, angles = read_angle_csv(DATA)
    raw = np.loadtxt(DATA, delimiter=",", skiprows=2)
    assert times is None
    np.testing.assert_array_equal(poses, raw[:, :6])
    np.testing.assert_array_equal(angles, raw[:, 6:])


def test_comments_blank_lines_reordered_columns_and_spaces(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "# a comment\n\n gamma_rad , beta_rad,alpha_rad,z_m,y_m,x_m,t_s\n"
        "# between rows\n0.3, 0.2, 0.1, 0.12, -0.01, 0.02, 1.5\n\n",
    )
    times, poses = read_pose_csv(path)
    np.testing.assert_array_equal(times, [1.5])
    np.testing.assert_array_equal(poses, [[0.02, -0.01, 0.12, 0.1, 0.2, 0.3]])


def test_units_are_converted_to_si(tmp_path: Path) -> None:
    path = write(tmp_path, "x_mm,y_m,z_mm,alpha_deg,beta_rad,gamma_deg\n10,0.5,118.5,90,0.25,-180\n")
    _, poses = read_pose_csv(path)
    np.testing.assert_allclose(poses[0], [0.01, 0.5, 0.1185, math.pi / 2, 0.25, -math.pi], rtol=1e-15)


HEADER = "t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n"
ROW = "0,0,0,118.5,0,0,0\n"

BAD_FILES = [
    # (file content, line named in the message (None: no line), text of the message)
    ("t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg\n" + ROW, 1, "missing pose column(s) gamma"),
    ("x_cm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n1,2,3,4,5,6\n", 1, "unknown unit 'cm'; use x_mm or x_m"),
    ("x_mm,y_mm,z_mm,alpha_grad,beta_deg,gamma_deg\n1,2,3,4,5,6\n", 1, "use alpha_deg or alpha_rad"),
    ("t_ms,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n" + ROW, 1, "unknown unit 'ms'; use t_s"),
    (
        "x,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n1,2,3,4,5,6\n",
        1,
        "column 'x' has no unit; name it x_mm or x_m",
    ),
    ("x_mm,x_m,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n1,2,3,4,5,6,7\n", 1, "column 'x' appears twice"),
    ("0,0,118.5,0,0,0\n", 1, "missing pose column(s) x, y, z, alpha, beta, gamma"),
    ("# comment\n" + HEADER + ROW + "0.1,0,abc,118.5,0,0,0\n", 4, "column y: 'abc' is not a number"),
    (HEADER + ROW + "0.1,0,,118.5,0,0,0\n", 3, "column y: '' is not a number"),
    (HEADER + "0,nan,0,118.5,0,0,0\n", 2, "column x: 'nan' is not finite"),
    (HEADER + "0,0,0,inf,0,0,0\n", 2, "column z: 'inf' is not finite"),
    (HEADER + "0,0,0,118.5,0,0\n", 2, "6 values but the header names 7 columns"),
    (HEADER + "0,0,0,118.5,0,0,0,\n", 2, "8 values but the header names 7 columns"),
    ("", None, "the file is empty"),
    ("# only a comment\n\n", None, "the file is empty"),
    (HEADER, 1, "not followed by any data row"),
    (HEADER + ROW + "0.5,0,0,118.5,0,0,0\n0.5,0,0,118.5,0,0,0\n", 4, "t_s = 0.5 does not increase"),
    (HEADER + "1,0,0,118.5,0,0,0\n0.5,0,0,118.5,0,0,0\n", 3, "sample times must strictly increase"),
]


@pytest.mark.parametrize(("content", "line", "text"), BAD_FILES, ids=[case[2] for case in BAD_FILES])
def test_bad_pose_file_names_file_line_and_fix(
    tmp_path: Path, content: str, line: int | None, text: str
) -> None:
    path = write(tmp_path, content)
    with pytest.raises(InvalidInputError) as caught:
        read_pose_csv(path)
    message = str(caught.value)
    assert message.startswith(str(path) + ("" if line is None else f", line {line}:"))
    if line is None:
        assert ", line" not in message
    assert text in message


def test_bad_angle_file_names_the_angle_columns(tmp_path: Path) -> None:
    path = write(tmp_path, "theta1_deg,theta2_deg,theta3_deg,theta4_deg,theta5_deg,theta7_deg\n1,2,3,4,5,6\n")
    with pytest.raises(
        InvalidInputError, match=r"line 1: missing joint angles column\(s\) theta6; .*theta1_deg"
    ):
        read_angle_csv(path)
    path = write(tmp_path, "theta1_mm,theta2_deg,theta3_deg,theta4_deg,theta5_deg,theta6_deg\n1,2,3,4,5,6\n")
    with pytest.raises(InvalidInputError, match="use theta1_deg or theta1_rad"):
        read_angle_csv(path)


def test_missing_and_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match=r"no-such\.csv: file not found"):
        read_pose_csv(tmp_path / "no-such.csv")
    with pytest.raises(InvalidInputError, match="cannot read the file"):
        read_pose_csv(tmp_path)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(InvalidInputError, match="cannot read the file"):
        read_angle_csv(binary)


def test_write_rejects_bad_shapes_and_units(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match=r"expected shape \(N, 6\), got \(6,\)"):
        write_pose_csv(tmp_path / "p.csv", POSES[0])
    with pytest.raises(InvalidInputError, match="length unit 'cm' unknown; use mm or m"):
        write_pose_csv(tmp_path / "p.csv", POSES, length_unit="cm")
    with pytest.raises(InvalidInputError, match="angle unit 'grad' unknown; use deg or rad"):
        write_angle_csv(tmp_path / "a.csv", POSES, angle_unit="grad")
    with pytest.raises(InvalidInputError, match="one value per row"):
        write_pose_csv(tmp_path / "p.csv", POSES, TIMES[:2])
    assert not (tmp_path / "p.csv").exists()
