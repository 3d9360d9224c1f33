"""Typed errors of Parapose.

Every error raised on purpose by Parapose is a :class:`ParaposeError`. Each carries a stable
``code`` (snake case, for scripts and logs) and a message that says what is wrong and what to
change. Errors about bad values also derive from :class:`ValueError`, so generic handlers work.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "CalibrationError",
    "ExperimentFileError",
    "FileError",
    "ForwardKinematicsError",
    "IdentificationError",
    "InvalidInputError",
    "ParaposeError",
    "ProtocolError",
    "RobotConfigError",
    "RunLogError",
    "ScenarioError",
    "SingularPoseError",
    "UnreachablePoseError",
]


class ParaposeError(Exception):
    """Base class of all Parapose errors.

    Attributes
    ----------
    code : str
        Stable machine-readable kind of the error.
    """

    code: str = "parapose_error"

    def __init__(self, message: str, *, code: str | None = None) -> None:
        super().__init__(message)
        if code is not None:
            self.code = code


class InvalidInputError(ParaposeError, ValueError):
    """An argument has the wrong shape, dtype, or a NaN/infinite value."""

    code = "invalid_input"


class FileError(ParaposeError, ValueError):
    """A TOML file (or preset, or string) is malformed: the base of the errors of the file readers.

    The message starts with ``"<source>: "`` when the source is known.

    Attributes
    ----------
    field : str or None
        The offending key as written in the file, e.g. ``"legs[2].crank_axis"``.
    source : str or None
        The file (or preset) the content came from.
    """

    code = "file"

    def __init__(
        self,
        message: str,
        *,
        field: str | None = None,
        source: str | None = None,
        code: str | None = None,
    ) -> None:
        prefix = f"{source}: " if source else ""
        super().__init__(prefix + message, code=code)
        self.field = field
        self.source = source


class RobotConfigError(FileError):
    """A robot description (TOML file or preset) is malformed or inconsistent.

    ``field`` is the key as written in the robot file, e.g. ``"legs[2].crank_axis"``.
    """

    code = "robot_config"


class ScenarioError(FileError):
    """A scenario, run or controller file (or preset, or dict) is malformed or refers to something
    unknown.

    ``field`` is the key as written in the file, e.g. ``"feedback.latency_ms"``.
    """

    code = "scenario"


class ExperimentFileError(ParaposeError, ValueError):
    """An experiment CSV file (docs/experiment-file.md) is malformed.

    Attributes
    ----------
    path : str
        The file.
    line : int or None
        1-based line number of the problem (None when it concerns the whole file).
    """

    code = "experiment_file"

    def __init__(self, path: str, line: int | None, message: str, *, code: str | None = None) -> None:
        where = f"{path}:{line}" if line is not None else path
        super().__init__(f"{where}: {message}", code=code)
        self.path = path
        self.line = line


class IdentificationError(ParaposeError, ValueError):
    """An identification cannot give a meaningful fit: data without excitation, bounds that admit no
    stable model, an experiment missing, an unknown parameter to fix."""

    code = "identification"


class UnreachablePoseError(ParaposeError, ValueError):
    """One or more poses cannot be reached (or need angles outside the joint limits).

    Attributes
    ----------
    samples : tuple of int
        0-based indices of the offending poses.
    legs : tuple of tuple of int
        For each offending sample, the 1-based legs that fail.
    """

    code = "unreachable_pose"

    def __init__(self, message: str, *, samples: Sequence[int], legs: Sequence[Sequence[int]]) -> None:
        super().__init__(message)
        self.samples = tuple(int(s) for s in samples)
        self.legs = tuple(tuple(int(leg) for leg in group) for group in legs)


class ForwardKinematicsError(ParaposeError):
    """Forward kinematics did not converge to a verified pose.

    Attributes
    ----------
    status : str
        The solver status (``not_converged``, ``singular``, ``verification_failed``, ``stalled``,
        ``non_finite_input``) of the first failing sample.
    samples : tuple of int
        0-based indices of the failing samples.
    """

    code = "forward_kinematics"

    def __init__(self, message: str, *, status: str, samples: Sequence[int]) -> None:
        super().__init__(message)
        self.status = status
        self.samples = tuple(int(s) for s in samples)


class SingularPoseError(ParaposeError, ValueError):
    """A quantity is undefined at a singular pose (e.g. a leg at a serial singularity)."""

    code = "singular_pose"


class CalibrationError(ParaposeError, ValueError):
    """Calibration data or a calibration plan cannot determine the geometry.

    The ``code`` says why: ``too_few_poses`` (fewer measurements than free parameters need),
    ``degenerate_plan`` (the identification Jacobian is rank-deficient: some parameter combination
    is unobservable from these poses), ``infeasible_plan`` (not enough feasible poses),
    ``mismatched_rows`` (angle and pose rows that do not pair up), ``no_poses``, ``no_angles``,
    ``mismatched_timestamps`` and ``no_still_samples`` (an MCAP log without tracker samples, without
    actuator angles, whose samples fall outside its ticks, or taken only while moving),
    ``unexplained_data`` (a measured pose the model cannot reach), ``unknown_parameter`` (a
    parameter name that does not exist), ``unknown_loss`` or ``no_true_poses`` (validation against
    true poses the data do not carry).
    """

    code = "calibration"


class ProtocolError(ParaposeError, ValueError):
    """A wire-format codec refused a value, a frame or a datagram (``docs/wire-formats.md``).

    ``code`` is one of the codes listed there (``malformed_field``, ``crc_mismatch``, ...).

    Attributes
    ----------
    index : int or None
        The 0-based component the error is about (x, y, z, alpha, beta, gamma of a pose; actuator
        1-6 as 0-5), when it is about one.
    """

    code = "protocol"

    def __init__(self, message: str, *, code: str, index: int | None = None) -> None:
        super().__init__(message, code=code)
        self.index = index


class RunLogError(ParaposeError):
    """The MCAP log of a run cannot be read, or not completely (``parapose.run.log``).

    ``code`` is one of ``missing_file``, ``not_mcap`` (no MCAP magic: another kind of file),
    ``truncated_log`` (the file ends before its footer: the run was cut), ``corrupt_log`` (a record
    that does not decode, a CRC mismatch), ``no_stop`` (no ``/stop`` message: the run was cut before
    the runtime could finalise the log), ``bad_message`` (a message without the fields of its
    schema), ``no_clock`` (the log carries no way to put its ticks on ``CLOCK_MONOTONIC``).

    Attributes
    ----------
    log : RunLog or None
        What was readable (``truncated_log``, ``corrupt_log``, ``no_stop``), else None.
    """

    code = "run_log"

    def __init__(self, message: str, *, code: str, log: object | None = None) -> None:
        super().__init__(message, code=code)
        self.log = log


class RunError(ParaposeError, ValueError):
    """A run refused before any motion (a driver that cannot be opened, a robot that does not answer,
    a setting the runtime refused); ``code`` is the runtime's (``tracker_unavailable``,
    ``actuators_unavailable``, ``no_initial_state``, ``infeasible_setpoint``, ...)."""

    code = "run_refused"
