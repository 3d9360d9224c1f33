"""Wire-format codecs: the thesis ASCII tracker frame and the binary pose, actuator and setpoint
datagrams.

The byte layouts are in ``docs/wire-formats.md``; the codecs are the Rust core's
(``parapose_core::protocol``), so the runtime and these classes read and write the same bytes.
Everything here is SI (m, rad, V); the ASCII frame's mm and degrees are converted inside.

- :class:`CtrackEncoder` / :class:`CtrackDecoder` — the 77-byte ASCII frame (thesis §5.2.2). The
  decoder is a stream parser: feed it bytes as they arrive, in any chunks; it resynchronises on
  the header, refuses malformed and implausible frames and counts them (:class:`CtrackStats`).
- :class:`PoseDatagram` — the tracker's binary pose over UDP (sequence, capture time, status).
- :class:`ActuatorCommand` / :class:`ActuatorState` — the actuator exchange over UDP.
- :class:`SetpointDatagram` — a streamed platform pose setpoint over UDP (sequence, the sender's
  time, pose, optional velocity).
- :class:`PoseBounds` — the plausibility bounds a decoded pose must lie in.

Every refusal raises :class:`~parapose.errors.ProtocolError` with a stable ``code``; a bad
argument (wrong shape, NaN, negative sequence) raises :class:`~parapose.errors.InvalidInputError`.

Examples
--------
>>> from parapose.protocol import CtrackDecoder, CtrackEncoder
>>> frame = CtrackEncoder().encode([0.01, 0.0, 0.1985, 0.0, 0.0, 0.0175])
>>> frame[:22]
b'0000000000\\n   10.0000\\n'
>>> decoder = CtrackDecoder()
>>> [pose.round(4).tolist() for pose in decoder.feed(b"garbage" + frame)]
[[0.01, 0.0, 0.1985, 0.0, 0.0, 0.0175]]
>>> decoder.stats
CtrackStats(frames=1, dropped_bytes=7, rejected_frames=0, resyncs=1)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._arrays import as_vector
from .errors import InvalidInputError, ProtocolError

__all__ = [
    "ACTUATOR_COMMAND_LEN",
    "ACTUATOR_STATE_LEN",
    "COMMAND_MODES",
    "CTRACK_FRAME_LEN",
    "DATAGRAM_VERSION",
    "ERROR_CODES",
    "POSE_DATAGRAM_LEN",
    "SETPOINT_DATAGRAM_LEN",
    "TRACKER_STATUSES",
    "ActuatorCommand",
    "ActuatorState",
    "CtrackDecoder",
    "CtrackEncoder",
    "CtrackStats",
    "PoseBounds",
    "PoseDatagram",
    "SetpointDatagram",
]

_CONSTANTS = _core.protocol_constants()

CTRACK_FRAME_LEN: int = _CONSTANTS["ctrack_frame_len"]
"""Bytes of an ASCII frame (77)."""
POSE_DATAGRAM_LEN: int = _CONSTANTS["pose_datagram_len"]
"""Bytes of a pose datagram (76)."""
ACTUATOR_COMMAND_LEN: int = _CONSTANTS["actuator_command_len"]
"""Bytes of an actuator command datagram (68)."""
ACTUATOR_STATE_LEN: int = _CONSTANTS["actuator_state_len"]
"""Bytes of an actuator state datagram (68)."""
SETPOINT_DATAGRAM_LEN: int = _CONSTANTS["setpoint_datagram_len"]
"""Bytes of a setpoint datagram (124)."""
DATAGRAM_VERSION: int = _CONSTANTS["datagram_version"]
"""The datagram version this build writes and reads."""
ERROR_CODES: tuple[str, ...] = tuple(_CONSTANTS["error_codes"])
"""Every ``ProtocolError.code`` the codecs raise (plus ``invalid_unit``)."""

TRACKER_STATUSES: tuple[str, ...] = ("ok", "degraded", "lost")
"""Pose datagram statuses; the index is the wire byte."""
COMMAND_MODES: tuple[str, ...] = ("voltage", "setpoint")
"""Actuator command modes; the index is the wire byte."""

AngleUnit = Literal["rad", "deg"]
TrackerStatus = Literal["ok", "degraded", "lost"]
CommandMode = Literal["voltage", "setpoint"]

_U64_MAX = 2**64 - 1
_FLAG_FAULT: int = _CONSTANTS["flag_fault"]
_FLAG_AT_LIMIT: int = _CONSTANTS["flag_at_limit"]
_FLAG_STOPPED: int = _CONSTANTS["flag_stopped"]


_T = TypeVar("_T")


def _checked(call: Callable[..., _T], *args: Any) -> _T:
    """``call(*args)`` of the core, its ``_core.ProtocolError`` raised as :class:`ProtocolError` (same
    code, index and message)."""
    try:
        return call(*args)
    except _core.ProtocolError as error:
        code, index, message = error.args
        raise ProtocolError(message, code=code, index=index) from None


def _six(values: ArrayLike, name: str) -> list[float]:
    return as_vector(values, 6, name).tolist()


def _u64(value: int, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= value <= _U64_MAX:
        raise InvalidInputError(f"{name}: expected an integer in [0, 2**64 - 1], got {value!r}")
    return int(value)


def _bytes(data: bytes | bytearray | memoryview, name: str = "data") -> bytes:
    if not isinstance(data, bytes | bytearray | memoryview):
        raise InvalidInputError(f"{name}: expected bytes, got {type(data).__name__}")
    return bytes(data)


def _name_index(value: str, names: tuple[str, ...], what: str) -> int:
    if value not in names:
        raise InvalidInputError(f"{what} {value!r} is not one of {', '.join(names)}")
    return names.index(value)


@dataclass(frozen=True)
class PoseBounds:
    """The box a decoded pose must lie in to be believed (tracker frame, SI).

    The defaults only catch absurd values: each position component within ±5 m, each angle
    within ±(π + 1e-6) rad (π written with 7 decimals passes). A runtime that knows its robot
    narrows them to its workspace plus a margin.

    Attributes
    ----------
    position_min_m, position_max_m : tuple of 3 float
        Bounds of x, y, z, m (finite, min < max).
    max_abs_angle_rad : float
        Bound of |alpha|, |beta|, |gamma|, rad (finite, > 0).
    """

    position_min_m: tuple[float, float, float] = tuple(_CONSTANTS["default_bounds"][0])  # type: ignore[assignment]
    position_max_m: tuple[float, float, float] = tuple(_CONSTANTS["default_bounds"][1])  # type: ignore[assignment]
    max_abs_angle_rad: float = float(_CONSTANTS["default_bounds"][2])

    def _to_core(self) -> tuple[list[float], list[float], float]:
        low = [float(v) for v in self.position_min_m]
        high = [float(v) for v in self.position_max_m]
        if len(low) != 3 or len(high) != 3:
            raise InvalidInputError("PoseBounds: position_min_m and position_max_m take 3 values, x, y, z")
        return low, high, float(self.max_abs_angle_rad)


@dataclass(frozen=True)
class CtrackStats:
    """Counts of a :class:`CtrackDecoder` since it was made.

    Every byte fed is in exactly one of: an accepted frame (77 per frame), ``dropped_bytes``, or
    the decoder's buffer (:attr:`CtrackDecoder.buffered`).

    Attributes
    ----------
    frames : int
        Frames accepted.
    dropped_bytes : int
        Bytes discarded: garbage before a header and the bytes of refused frames that did not
        start another frame.
    rejected_frames : int
        Complete frames refused (malformed, non-finite or implausible field).
    resyncs : int
        Headers found after bytes had been discarded.
    """

    frames: int
    dropped_bytes: int
    rejected_frames: int
    resyncs: int


class CtrackEncoder:
    """Writes poses as the thesis's 77-byte ASCII frames.

    Parameters
    ----------
    angle_unit : {"rad", "deg"}
        Unit of the angle fields on the wire (positions are always mm). The decoder at the other
        end must use the same.
    """

    def __init__(self, angle_unit: AngleUnit = "rad") -> None:
        self._encoder = _checked(_core.CtrackEncoder, angle_unit)

    @property
    def angle_unit(self) -> str:
        """``"rad"`` or ``"deg"``."""
        return self._encoder.angle_unit

    def encode(self, pose: ArrayLike) -> bytes:
        """The frame of one pose.

        Parameters
        ----------
        pose : array_like, shape (6,)
            x, y, z (m), alpha, beta, gamma (rad).

        Returns
        -------
        bytes
            77 bytes: the header and six 10-character fields, each with its newline. Positions
            are written in mm with 4 decimals, angles in rad with 7 (or degrees with 5).

        Raises
        ------
        InvalidInputError
            Wrong shape, or a NaN or infinite component.
        ProtocolError
            ``unrepresentable``: a component does not fit 10 characters (the message gives the
            range, e.g. x in [-9.9999999, 99.9999999] m).
        """
        values = _six(pose, "pose")
        return _checked(self._encoder.encode, values)


class CtrackDecoder:
    """A streaming parser of ASCII frames.

    Parameters
    ----------
    angle_unit : {"rad", "deg"}
        Unit of the angle fields on the wire.
    bounds : PoseBounds, optional
        Plausibility bounds (default :class:`PoseBounds`); a frame outside them is refused.

    Notes
    -----
    The decoder holds at most 76 bytes between calls. A refused frame is counted and searched
    again for a header after its first byte, so no intact frame is lost and decoding resumes
    with the first intact frame after garbage. The frame has no checksum: a digit replaced by
    another digit cannot be detected (use the pose datagram, with its CRC-32, where that
    matters).
    """

    def __init__(self, angle_unit: AngleUnit = "rad", bounds: PoseBounds | None = None) -> None:
        self._bounds = bounds if bounds is not None else PoseBounds()
        self._decoder = _checked(_core.CtrackDecoder, angle_unit, self._bounds._to_core())

    @property
    def angle_unit(self) -> str:
        """``"rad"`` or ``"deg"``."""
        return self._decoder.angle_unit

    @property
    def bounds(self) -> PoseBounds:
        """The plausibility bounds."""
        return self._bounds

    def feed(self, data: bytes | bytearray | memoryview) -> list[NDArray[np.float64]]:
        """Feeds bytes; returns the poses of the frames they complete, in order.

        Parameters
        ----------
        data : bytes-like
            Any number of bytes, as they arrived (a frame may be split across calls).

        Returns
        -------
        list of ndarray, each shape (6,)
            x, y, z (m), alpha, beta, gamma (rad) of each accepted frame. Refused frames are
            counted in :attr:`stats` and the last reason kept in :attr:`last_error`.
        """
        return list(self._decoder.feed(_bytes(data)))

    @property
    def stats(self) -> CtrackStats:
        """The counts since the decoder was made."""
        return CtrackStats(*self._decoder.stats)

    @property
    def buffered(self) -> int:
        """Bytes held: a partial header or frame."""
        return self._decoder.buffered

    @property
    def last_error(self) -> ProtocolError | None:
        """Why the last refused frame was refused (``None`` until one is)."""
        last = self._decoder.last_error
        if last is None:
            return None
        code, index, message = last
        return ProtocolError(message, code=code, index=index)

    def clear(self) -> None:
        """Forgets the buffered bytes (counted as dropped), e.g. after the port was reopened."""
        self._decoder.clear()


@dataclass(frozen=True, eq=False)
class PoseDatagram:
    """One pose sample of a tracker, as sent in a 76-byte UDP datagram.

    Attributes
    ----------
    sequence : int
        Sequence number, one more per sample (u64); gaps show lost datagrams.
    capture_time_ns : int
        When the pose was captured, ns on the sender's monotonic clock (u64).
    pose : ndarray, shape (6,)
        x, y, z (m), alpha, beta, gamma (rad).
    status : {"ok", "degraded", "lost"}
        ``lost``: the tracker is alive but has no pose; the values are not checked against the
        bounds.
    """

    sequence: int
    capture_time_ns: int
    pose: NDArray[np.float64]
    status: TrackerStatus = "ok"

    def encode(self) -> bytes:
        """The datagram's bytes (little-endian, CRC-32 sealed)."""
        status = _name_index(self.status, TRACKER_STATUSES, "tracker status")
        sequence = _u64(self.sequence, "sequence")
        capture_time_ns = _u64(self.capture_time_ns, "capture_time_ns")
        values = _six(self.pose, "pose")
        return _checked(_core.encode_pose_datagram, sequence, capture_time_ns, status, values)

    @classmethod
    def decode(cls, data: bytes | bytearray | memoryview, bounds: PoseBounds | None = None) -> PoseDatagram:
        """The datagram in ``data``.

        Raises
        ------
        ProtocolError
            ``wrong_length``, ``bad_magic``, ``unsupported_version``, ``declared_length``,
            ``crc_mismatch``, ``unknown_status``, ``non_finite``, or ``implausible_field``
            (outside ``bounds``, default :class:`PoseBounds`).
        """
        core_bounds = bounds._to_core() if bounds is not None else None  # None: the core's defaults
        sequence, capture_time_ns, status, pose = _checked(
            _core.decode_pose_datagram, _bytes(data), core_bounds
        )
        status_name: Any = TRACKER_STATUSES[status]
        return cls(sequence, capture_time_ns, np.array(pose), status_name)


@dataclass(frozen=True, eq=False)
class ActuatorCommand:
    """One command of the runtime to the six actuators, as sent in a 68-byte UDP datagram.

    Attributes
    ----------
    sequence : int
        Sequence number, one more per command (u64); the reply echoes it.
    values : ndarray, shape (6,)
        Motor voltages (V) in ``voltage`` mode, joint setpoints (rad) in ``setpoint`` mode,
        actuator 1 first.
    mode : {"voltage", "setpoint"}
        What ``values`` are.
    """

    sequence: int
    values: NDArray[np.float64]
    mode: CommandMode = "voltage"

    def encode(self) -> bytes:
        """The datagram's bytes (little-endian, CRC-32 sealed)."""
        mode = _name_index(self.mode, COMMAND_MODES, "command mode")
        values = _six(self.values, "values")
        return _checked(_core.encode_actuator_command, _u64(self.sequence, "sequence"), mode, values)

    @classmethod
    def decode(cls, data: bytes | bytearray | memoryview) -> ActuatorCommand:
        """The command in ``data``.

        Raises
        ------
        ProtocolError
            ``wrong_length``, ``bad_magic``, ``unsupported_version``, ``declared_length``,
            ``crc_mismatch``, ``unknown_mode`` or ``non_finite``.
        """
        sequence, mode, values = _checked(_core.decode_actuator_command, _bytes(data))
        mode_name: Any = COMMAND_MODES[mode]
        return cls(sequence, np.array(values), mode_name)


@dataclass(frozen=True, eq=False)
class ActuatorState:
    """The robot's reply to a command, as sent in a 68-byte UDP datagram.

    Attributes
    ----------
    sequence : int
        The sequence number of the command this replies to (u64).
    joint_angles : ndarray, shape (6,)
        The six joint angles, rad, actuator 1 first.
    fault : bool
        The robot side has a fault (amplifier, sensor) and is not following commands.
    at_limit : bool
        At least one joint is at its limit: the command was clamped.
    stopped : bool
        The robot side is stopped (emergency stop or its own watchdog) and holds.
    """

    sequence: int
    joint_angles: NDArray[np.float64]
    fault: bool = False
    at_limit: bool = False
    stopped: bool = False

    @property
    def flags(self) -> int:
        """The wire's flags byte."""
        return (
            (_FLAG_FAULT if self.fault else 0)
            | (_FLAG_AT_LIMIT if self.at_limit else 0)
            | (_FLAG_STOPPED if self.stopped else 0)
        )

    def encode(self) -> bytes:
        """The datagram's bytes (little-endian, CRC-32 sealed)."""
        angles = _six(self.joint_angles, "joint_angles")
        return _checked(_core.encode_actuator_state, _u64(self.sequence, "sequence"), angles, self.flags)

    @classmethod
    def decode(cls, data: bytes | bytearray | memoryview) -> ActuatorState:
        """The state in ``data``.

        Raises
        ------
        ProtocolError
            ``wrong_length``, ``bad_magic``, ``unsupported_version``, ``declared_length``,
            ``crc_mismatch``, ``reserved_flags`` or ``non_finite``.
        """
        sequence, angles, flags = _checked(_core.decode_actuator_state, _bytes(data))
        return cls(
            sequence,
            np.array(angles),
            fault=bool(flags & _FLAG_FAULT),
            at_limit=bool(flags & _FLAG_AT_LIMIT),
            stopped=bool(flags & _FLAG_STOPPED),
        )


@dataclass(frozen=True, eq=False)
class SetpointDatagram:
    """One platform pose setpoint of a stream, as sent in a 124-byte UDP datagram.

    Attributes
    ----------
    sequence : int
        Sequence number, one more per setpoint (u64); the receiver takes only setpoints newer
        than the last one it took.
    sender_time_ns : int
        The time the pose is for, ns on the sender's monotonic clock (u64); only its differences
        are meaningful to another machine.
    pose : ndarray, shape (6,)
        x, y, z (m), alpha, beta, gamma (rad).
    velocity : ndarray, shape (6,), or None
        The pose's rate of change, m/s and rad/s (the Euler angles' rates), or ``None`` (the
        receiver estimates it from successive setpoints).
    """

    sequence: int
    sender_time_ns: int
    pose: NDArray[np.float64]
    velocity: NDArray[np.float64] | None = None

    def encode(self) -> bytes:
        """The datagram's bytes (little-endian, CRC-32 sealed)."""
        sequence = _u64(self.sequence, "sequence")
        sender_time_ns = _u64(self.sender_time_ns, "sender_time_ns")
        velocity = None if self.velocity is None else _six(self.velocity, "velocity")
        return _checked(
            _core.encode_setpoint_datagram, sequence, sender_time_ns, _six(self.pose, "pose"), velocity
        )

    @classmethod
    def decode(
        cls, data: bytes | bytearray | memoryview, bounds: PoseBounds | None = None
    ) -> SetpointDatagram:
        """The setpoint in ``data``.

        Raises
        ------
        ProtocolError
            ``wrong_length``, ``bad_magic``, ``unsupported_version``, ``declared_length``,
            ``crc_mismatch``, ``reserved_flags``, ``non_finite`` (index 0-5 the pose, 6-11 the
            velocity) or ``implausible_field`` (outside ``bounds``, default :class:`PoseBounds`).
        """
        core_bounds = bounds._to_core() if bounds is not None else None  # None: the core's defaults
        sequence, sender_time_ns, pose, velocity = _checked(
            _core.decode_setpoint_datagram, _bytes(data), core_bounds
        )
        return cls(sequence, sender_time_ns, np.array(pose), None if velocity is None else np.array(velocity))
