"""Calibration data: pairs of (actuator angles, measured tracker pose), and where they are read from.

:class:`~parapose.calibrate.measurements.Measurements` is the one in-memory form every source
produces. Sources are looked up by file suffix in a small registry (:func:`register_source`):
``.csv`` and ``.mcap`` (the runtime's log of a run, :mod:`parapose.calibrate.logdata`: one
measurement per accepted tracker sample taken while the robot holds still) are built in.

CSV format (``docs/calibration.md``): :mod:`parapose.files.posecsv` conventions, one row per measurement,
the unit in every header cell::

    t_s,theta1_deg,...,theta6_deg,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg[,true_x_mm,...,true_gamma_deg]

``theta*`` are the measured actuator angles (deg or rad) — for a 6-UPS robot ``q1_mm`` … ``q6_mm``
instead, the strut readings (mm or m) —, ``x`` … ``gamma`` the tracker's pose of the
target in the tracker frame (mm or m, deg or rad); ``t_s`` is optional; ``true_*`` (optional, from
``parapose calibrate synthesize`` or an emulator) is the noise-free pose, used by validation.
Angles and poses may also come in two files (:func:`read_measurements` with ``poses_path``); then
their rows pair up by order and, when both have ``t_s``, must have the same times.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import CalibrationError, InvalidInputError
from ..files.posecsv import joint_columns, read_joint_csv, read_pose_csv, write_pose_csv
from ..run.log import read_run_log
from .logdata import measurements_from_log
from .measurements import Measurements

__all__ = ["read_measurements", "register_source", "sources", "write_measurements_csv"]

TIME_TOLERANCE_S = 1e-6
"""Largest difference of two ``t_s`` values that still pair an angle row with a pose row."""
_ANGLE_HEADER = "theta1_deg..theta6_deg (or a 6-UPS robot's struts q1_mm..q6_mm)"
_POSE_HEADER = "x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg"
_ALL_TRUE_MISSING = "column(s) true_x, true_y, true_z, true_alpha, true_beta, true_gamma;"


Source = Callable[[Path, "Path | None"], Measurements]
_SOURCES: dict[str, Source] = {}


def register_source(suffix: str, reader: Source) -> None:
    """Register ``reader(path, poses_path or None) -> Measurements`` for files ending in ``suffix``."""
    _SOURCES[suffix.lower()] = reader


def sources() -> tuple[str, ...]:
    """The registered file suffixes."""
    return tuple(_SOURCES)


def read_measurements(
    path: str | os.PathLike[str], poses_path: str | os.PathLike[str] | None = None
) -> Measurements:
    """Read calibration data with the source registered for the file's suffix.

    Parameters
    ----------
    path : path-like
        The data file (angles and poses), or the angle file when ``poses_path`` is given.
    poses_path : path-like, optional
        A separate pose file whose rows pair with ``path``'s.

    Raises
    ------
    InvalidInputError
        An unsupported suffix, a malformed file, a file without angle or pose columns.
    CalibrationError
        ``mismatched_rows``; for an MCAP log ``no_poses``, ``no_angles``, ``mismatched_timestamps``,
        ``no_still_samples`` (:func:`parapose.calibrate.logdata.measurements_from_log`).
    RunLogError
        An MCAP file that is missing or not MCAP (:func:`parapose.run.log.read_run_log`).
    """
    file = Path(path)
    reader = _SOURCES.get(file.suffix.lower())
    if reader is None:
        raise InvalidInputError(
            f"{file}: no reader for '{file.suffix or '(no suffix)'}' calibration data; "
            f"give one of: {', '.join(sources())}"
        )
    return reader(file, None if poses_path is None else Path(poses_path))


def _with_context(error: InvalidInputError, what: str) -> InvalidInputError:
    return InvalidInputError(f"{error} (calibration data need {what})")


def _read_csv(path: Path, poses_path: Path | None) -> Measurements:
    """The CSV source: one file with both, or an angle file and a pose file."""
    try:
        angle_times, angles, joint_unit = read_joint_csv(path)
    except InvalidInputError as error:
        raise _with_context(error, f"the measured actuator angles {_ANGLE_HEADER}") from None
    pose_file = path if poses_path is None else poses_path
    try:
        pose_times, poses = read_pose_csv(pose_file)
    except InvalidInputError as error:
        raise _with_context(error, f"the measured tracker poses {_POSE_HEADER}") from None
    try:
        truth: NDArray[np.float64] | None = read_pose_csv(pose_file, prefix="true_")[1]
    except InvalidInputError as error:
        if _ALL_TRUE_MISSING not in str(error):
            raise  # some true_* columns but not all six
        truth = None
    source = str(path) if poses_path is None else f"{path} + {poses_path}"
    if poses_path is not None and angle_times is not None and pose_times is not None:
        if angle_times.shape != pose_times.shape:
            raise CalibrationError(
                f"{source}: {angle_times.size} angle rows but {pose_times.size} pose rows; give one pose "
                "per angle sample",
                code="mismatched_rows",
            )
        off = np.flatnonzero(np.abs(angle_times - pose_times) > TIME_TOLERANCE_S)
        if off.size:
            row = int(off[0])
            raise CalibrationError(
                f"{source}: row {row}: angle time {angle_times[row]:.6f} s but pose time "
                f"{pose_times[row]:.6f} s ({off.size} rows differ by more than {TIME_TOLERANCE_S:g} s); "
                "pair each pose with the angles measured at the same time",
                code="mismatched_rows",
            )
    return Measurements.from_arrays(angles, poses, angle_times, truth, source, joint_unit)


register_source(".csv", _read_csv)


def _read_mcap(path: Path, poses_path: Path | None) -> Measurements:
    """The MCAP source: a run's log carries both the angles and the tracker poses."""
    if poses_path is not None:
        raise InvalidInputError(
            f"{path}: an MCAP log carries both the angles and the poses; give no separate pose file"
        )
    # A log cut short still pairs its samples correctly: read what is readable.
    return measurements_from_log(read_run_log(path, strict=False))


register_source(".mcap", _read_mcap)


def write_measurements_csv(path: str | os.PathLike[str], data: Measurements) -> Path:
    """Write measurements in the CSV format above (mm, deg), with ``true_*`` columns when known."""
    extra: dict[str, ArrayLike] = dict(joint_columns(data.angles, data.joint_unit))
    if data.true_poses is not None:
        units = ("mm", "mm", "mm", "deg", "deg", "deg")
        for index, (axis, unit) in enumerate(
            zip(("x", "y", "z", "alpha", "beta", "gamma"), units, strict=True)
        ):
            column = data.true_poses[:, index]
            extra[f"true_{axis}_{unit}"] = column * 1e3 if unit == "mm" else np.degrees(column)
    return write_pose_csv(path, data.poses, data.times_s, extra_columns=extra)
