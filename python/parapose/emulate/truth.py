"""The robot emulator's true pose, recorded by the tracker emulator: a CSV to score a run against.

The tracker emulator receives one true pose per robot-emulator tick (a pose datagram whose
``capture_time_ns`` is the emulator's ``CLOCK_MONOTONIC``). With ``record_truth`` it keeps every one
in memory and appends them to a CSV in chunks and when it closes (also after SIGTERM/SIGINT, which
end ``parapose emulate tracker`` through its normal exit). File format (:mod:`parapose.files.posecsv`
conventions, ``#`` comment lines, the unit in every header cell)::

    # true platform pose of the robot emulator; capture_ns = CLOCK_MONOTONIC of the emulator, ns
    capture_ns,x_m,y_m,z_m,alpha_rad,beta_rad,gamma_rad
    123456789012,0.0,0.01,0.1185,0.0,0.0,0.0

:func:`read_truth` reads it back; :func:`truth_at` interpolates it at other instants of the same
clock (the ticks of a run on the same machine: :attr:`parapose.run.log.RunLog.monotonic_ns`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import IO, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError
from ..files.posecsv import read_pose_csv

__all__ = ["MAX_EXTRAPOLATION_NS", "TruthRecorder", "TruthRecording", "read_truth", "truth_at"]

HEADER = "capture_ns,x_m,y_m,z_m,alpha_rad,beta_rad,gamma_rad"
_COMMENT = "# true platform pose of the robot emulator; capture_ns = CLOCK_MONOTONIC of the emulator, ns"
MAX_EXTRAPOLATION_NS = 2_000_000
"""How far (ns) before the first or after the last recorded pose :func:`truth_at` still answers
(with the end pose): two ticks of the robot emulator at 1 kHz."""


class TruthRecorder:
    """Appends true poses to a CSV: :meth:`add` only buffers (cheap on the receive path); the rows go
    to the file every ``chunk_rows`` rows and on :meth:`close`.

    Raises
    ------
    InvalidInputError
        The file cannot be created (at once, before anything is received).
    """

    def __init__(self, path: str | os.PathLike[str], chunk_rows: int = 10_000) -> None:
        self.path = Path(path)
        self.rows = 0
        """Poses recorded so far."""
        self._chunk_rows = max(1, int(chunk_rows))
        self._buffer: list[tuple[int, NDArray[np.float64]]] = []
        try:
            self._file: IO[str] | None = self.path.open("w", encoding="utf-8", newline="\n")
        except OSError as error:
            raise InvalidInputError(
                f"cannot write the truth recording {self.path} ({error.strerror}); give a writable path"
            ) from None
        self._file.write(f"{_COMMENT}\n{HEADER}\n")
        self._file.flush()

    def add(self, capture_ns: int, pose: NDArray[np.float64]) -> None:
        """Record one true pose (``pose`` (6,) m, rad, kept by reference: pass a fresh array)."""
        self._buffer.append((capture_ns, pose))
        self.rows += 1
        if len(self._buffer) >= self._chunk_rows:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows (``repr`` floats: they read back bit for bit)."""
        if self._file is None or not self._buffer:
            return
        self._file.write(
            "".join(f"{ns},{','.join(repr(float(v)) for v in pose)}\n" for ns, pose in self._buffer)
        )
        self._file.flush()
        self._buffer.clear()

    def close(self) -> None:
        """Write what is buffered and close the file (idempotent)."""
        if self._file is not None:
            self.flush()
            self._file.close()
            self._file = None


class TruthRecording(NamedTuple):
    """A recorded true pose: K samples sorted by capture time."""

    capture_ns: NDArray[np.int64]
    """(K,) capture instants, ``CLOCK_MONOTONIC`` ns of the robot emulator."""
    poses: NDArray[np.float64]
    """(K, 6) x, y, z (m), alpha, beta, gamma (rad)."""

    def at(self, times_ns: ArrayLike) -> NDArray[np.float64]:
        """:func:`truth_at` of this recording."""
        return truth_at(self, times_ns)


def read_truth(path: str | os.PathLike[str]) -> TruthRecording:
    """Read a truth CSV written by :class:`TruthRecorder` (the ``--record-truth`` of ``parapose emulate
    tracker``): ``(capture_ns (K,), poses (K, 6))``, sorted by capture time.

    Raises
    ------
    InvalidInputError
        A missing or malformed file, no ``capture_ns`` column, no rows, capture times that repeat.
    """
    file = Path(path)
    _, poses = read_pose_csv(file)
    try:
        with file.open(encoding="utf-8") as stream:
            lines = [line for line in stream if line.strip() and not line.startswith("#")]
    except OSError as error:
        raise InvalidInputError(f"{file}: cannot read the truth recording ({error.strerror})") from None
    header = [cell.strip() for cell in lines[0].split(",")]
    if "capture_ns" not in header:
        raise InvalidInputError(
            f"{file}: no capture_ns column (header {lines[0].strip()!r}); expected {HEADER}"
        )
    column = header.index("capture_ns")
    try:
        capture_ns = np.array([int(line.split(",")[column]) for line in lines[1:]], dtype=np.int64)
    except (ValueError, IndexError):
        raise InvalidInputError(f"{file}: a capture_ns value is not an integer number of ns") from None
    if capture_ns.size == 0:
        raise InvalidInputError(f"{file}: the truth recording has no rows (did the robot emulator send any?)")
    order = np.argsort(capture_ns, kind="stable")
    capture_ns, poses = capture_ns[order], poses[order]
    if np.any(np.diff(capture_ns) == 0):
        raise InvalidInputError(
            f"{file}: two true poses share a capture time; was the file written by two emulators?"
        )
    return TruthRecording(capture_ns, poses)


def truth_at(
    truth: TruthRecording, times_ns: ArrayLike, max_extrapolation_ns: int = MAX_EXTRAPOLATION_NS
) -> NDArray[np.float64]:
    """The true pose at ``times_ns`` (M,) (same clock), linearly interpolated per axis: (M, 6).

    Raises
    ------
    InvalidInputError
        A time more than ``max_extrapolation_ns`` before the first or after the last recorded pose.
    """
    times = np.asarray(times_ns, dtype=np.int64).reshape(-1)
    first, last = int(truth.capture_ns[0]), int(truth.capture_ns[-1])
    outside = np.flatnonzero((times < first - max_extrapolation_ns) | (times > last + max_extrapolation_ns))
    if outside.size:
        t = int(times[outside[0]])
        gap_ms, side = ((first - t) * 1e-6, "before") if t < first else ((t - last) * 1e-6, "after")
        raise InvalidInputError(
            f"{outside.size} instant(s) outside the truth recording (e.g. {t} ns, which is "
            f"{gap_ms:.3f} ms {side} it; "
            f"it spans {first}..{last} ns): record the truth for the whole run (start the emulators first, "
            "stop them last), on the machine that ran it"
        )
    # Relative to the first sample: float64 keeps ns exact over days.
    x = (times - first).astype(np.float64)
    xp = (truth.capture_ns - first).astype(np.float64)
    return np.column_stack([np.interp(x, xp, truth.poses[:, axis]) for axis in range(6)])
