"""Typed errors of actuator identification (subclasses of :class:`parapose.ParaposeError`)."""

from __future__ import annotations

from ..errors import ParaposeError

__all__ = ["ExperimentFileError", "IdentificationError"]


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
