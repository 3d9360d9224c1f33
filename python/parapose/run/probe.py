"""What a motion-capture tracker streams, before a run uses it: ``parapose tracker probe URL``.

:func:`probe_tracker` connects to the tracker a URL names (or a run file's tracker dict), listens
for a while in the runtime's own driver (``parapose_rt`` ``TrackerConfig::probe``: the same
connection, handshake and decoder a run uses) and reports every rigid body with its rate, jitter,
latency and last pose, the protocol version spoken, and the set-up faults found — the driver's
(protocol-specific: a version mismatch, multicast vs unicast, no data on the port) and the ones
any tracker can have (nothing tracked, a body described but never streamed, or never tracked).

URLs: ``SCHEME://HOST[:PORT]`` with ``SCHEME`` one of :data:`parapose._core.MOCAP_TRACKER_KINDS`
(each driver's own form: ``docs/trackers.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, cast
from urllib.parse import SplitResult, urlsplit

from .. import _core
from ..errors import InvalidInputError, RunError
from .tracker_keys import QTM_DEFAULT_PORT

__all__ = ["BodyProbe", "TrackerProbe", "parse_tracker_url", "probe_tracker"]

TrackerUrlReader = Callable[[SplitResult], dict[str, Any]]


def _natnet_url(parts: SplitResult) -> dict[str, Any]:
    """``natnet://HOST[:PORT]``: Motive's command channel (port 1510 by default), unicast."""
    if parts.path not in ("", "/") or parts.query or parts.username is not None:
        raise ValueError("write natnet://HOST[:PORT], without a path, query or user")
    return {"kind": "natnet", "address": f"{parts.hostname}:{parts.port or 1510}"}


def _qtm_url(parts: SplitResult) -> dict[str, Any]:
    """The tracker dict of ``qtm://HOST[:PORT]`` (``parapose tracker probe``; the port defaults to
    :data:`QTM_DEFAULT_PORT`). Raises ``ValueError`` for a port that is not a number."""
    if parts.path.strip("/") or parts.query or parts.username:
        raise ValueError("write QTM as qtm://HOST[:PORT], nothing after the port")
    host = parts.hostname or ""
    host = f"[{host}]" if ":" in host else host
    return {"kind": "qtm", "address": f"{host}:{parts.port or QTM_DEFAULT_PORT}"}


URL_READERS: dict[str, TrackerUrlReader] = {"natnet": _natnet_url, "qtm": _qtm_url}
"""Scheme → the function that turns a parsed URL into the driver's tracker dict (one per
motion-capture driver)."""


@dataclass(frozen=True)
class BodyProbe:
    """One rigid body over a probe (SI).

    Attributes
    ----------
    id : int
        The protocol's id (NatNet streaming id, VRPN sensor, QTM 6DOF index).
    name : str or None
        Its name, when the tracker describes one.
    frames_seen, frames_tracked : int
        Frames that carried it, and those where it was tracked with a usable pose.
    rate_hz : float
        Tracked samples per second (NaN below two).
    interval_jitter_s : float
        Standard deviation of the interval between tracked samples, s (NaN below three).
    latency_s : float or None
        Mean capture → transmit latency the protocol reports, s (None when it has none).
    last_pose : tuple of 6 float or None
        ``(x, y, z, α, β, γ)`` of its last tracked sample, m and rad, in the tracker's frame (z up).
    """

    id: int
    name: str | None
    frames_seen: int
    frames_tracked: int
    rate_hz: float
    interval_jitter_s: float
    latency_s: float | None
    last_pose: tuple[float, ...] | None

    @property
    def label(self) -> str:
        """``'Platform' (1)``, or ``id 3`` for a body without a name."""
        return f"{self.name!r} ({self.id})" if self.name is not None else f"id {self.id}"


@dataclass(frozen=True)
class TrackerProbe:
    """What :func:`probe_tracker` found.

    Attributes
    ----------
    protocol : str
        The driver's kind (``natnet``, ``vrpn``, ``qtm``).
    version : str
        The protocol version spoken, as the tracker reported it.
    duration_s : float
        How long it listened, s.
    frames, refused, frame_gaps : int
        Frames decoded, packets refused by the decoder, frame numbers skipped on the way.
    bodies : tuple of BodyProbe
        Every body seen or described.
    diagnoses : tuple of str
        The set-up faults found, each saying what to change; empty when the tracker is usable.
    """

    protocol: str
    version: str
    duration_s: float
    frames: int
    refused: int
    frame_gaps: int
    bodies: tuple[BodyProbe, ...]
    diagnoses: tuple[str, ...] = field(default=())

    @property
    def usable(self) -> bool:
        """Whether some body was tracked and no fault was found."""
        return not self.diagnoses and any(b.frames_tracked > 0 for b in self.bodies)

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of ``--json`` (SI, the unit in every key)."""
        return {
            "protocol": self.protocol,
            "version": self.version,
            "duration_s": self.duration_s,
            "frames": self.frames,
            "refused": self.refused,
            "frame_gaps": self.frame_gaps,
            "usable": self.usable,
            "bodies": [
                {
                    "id": b.id,
                    "name": b.name,
                    "frames_seen": b.frames_seen,
                    "frames_tracked": b.frames_tracked,
                    "rate_hz": b.rate_hz,
                    "interval_jitter_s": b.interval_jitter_s,
                    "latency_s": b.latency_s,
                    "last_pose": None if b.last_pose is None else list(b.last_pose),
                }
                for b in self.bodies
            ],
            "diagnoses": list(self.diagnoses),
        }


def parse_tracker_url(url: str) -> dict[str, Any]:
    """The tracker dict of ``url`` (``natnet://HOST[:PORT]``, ``vrpn://NAME@HOST[:PORT]``,
    ``qtm://HOST[:PORT]``: each driver's form, ``docs/trackers.md``).

    Raises
    ------
    InvalidInputError
        ``bad_url``: not ``SCHEME://HOST...``, an unknown scheme, or a part the driver refuses.
    """
    parts = urlsplit(url)
    schemes = ", ".join(f"{s}://" for s in _core.MOCAP_TRACKER_KINDS) or "none yet"
    if not parts.scheme or not parts.netloc:
        raise InvalidInputError(
            f"{url!r}: write the tracker as SCHEME://HOST[:PORT] ({schemes})", code="bad_url"
        )
    reader = URL_READERS.get(parts.scheme)
    if reader is None:
        raise InvalidInputError(
            f"{url!r}: {parts.scheme!r} is not a motion-capture protocol Parapose speaks; use {schemes}",
            code="bad_url",
        )
    try:
        return reader(parts)
    except ValueError as error:  # a port that is not a number (SplitResult.port)
        raise InvalidInputError(f"{url!r}: {error}", code="bad_url") from error


def _vrpn_url(parts: SplitResult) -> dict[str, Any]:
    """``vrpn://[DEVICE@]HOST[:PORT]`` (port 3883): the device names the sensors ``body_id`` selects."""
    if not parts.hostname:
        raise ValueError("no host; write vrpn://Tracker0@HOST[:PORT]")
    settings: dict[str, Any] = {"kind": "vrpn", "address": f"{parts.hostname}:{parts.port or 3883}"}
    if parts.username:
        settings["tracker"] = parts.username
    return settings


URL_READERS["vrpn"] = _vrpn_url


def _general_diagnoses(report: TrackerProbe) -> list[str]:
    """The faults any motion-capture tracker can have, from the statistics."""
    found: list[str] = []
    if report.frames == 0:
        found.append(
            f"no frame arrived in {report.duration_s:g} s: is the tracker streaming (live, not paused), "
            "and to this machine?"
        )
        return found
    if report.refused > 0:
        found.append(
            f"{report.refused} packets could not be decoded: check the protocol version the tracker sends"
        )
    for body in report.bodies:
        if body.frames_seen == 0:
            found.append(f"{body.label} is described but not streamed: enable it in the tracker's assets")
        elif body.frames_tracked == 0:
            found.append(
                f"{body.label} is streamed but never tracked: are its markers visible to the cameras?"
            )
    if not report.bodies:
        found.append(
            "the tracker streams no rigid body: define one (a platform body) in the tracker's software"
        )
    return found


def probe_tracker(tracker: str | dict[str, Any], duration_s: float = 3.0) -> TrackerProbe:
    """Listen to the tracker ``tracker`` (a URL or a run file's tracker dict) for ``duration_s``
    seconds and report what it streams.

    Raises
    ------
    InvalidInputError
        A bad URL (``bad_url``) or dict, a duration outside 0.1 … 600 s.
    parapose.errors.RunError
        ``tracker_unavailable``: the tracker cannot be reached or refused the connection.
    """
    settings = parse_tracker_url(tracker) if isinstance(tracker, str) else tracker
    if not (math.isfinite(duration_s) and 0.1 <= duration_s <= 600.0):
        raise InvalidInputError(f"probe duration {duration_s} s: give 0.1 to 600 s", code="out_of_range")
    try:
        raw = _core.probe_tracker(cast("_core.TrackerConfig", settings), duration_s)
    except _core.RunError as error:
        code, message = str(error.args[0]), str(error.args[-1])
        raise RunError(message, code=code) from None
    bodies = tuple(
        BodyProbe(
            id=b["id"],
            name=b["name"],
            frames_seen=b["frames_seen"],
            frames_tracked=b["frames_tracked"],
            rate_hz=b["rate_hz"],
            interval_jitter_s=b["interval_jitter_s"],
            latency_s=b["latency_s"],
            last_pose=None if b["last_pose"] is None else tuple(b["last_pose"]),
        )
        for b in raw["bodies"]
    )
    report = TrackerProbe(
        protocol=raw["protocol"],
        version=raw["version"],
        duration_s=duration_s,
        frames=raw["frames"],
        refused=raw["refused"],
        frame_gaps=raw["frame_gaps"],
        bodies=bodies,
    )
    diagnoses = (*raw["diagnoses"], *_general_diagnoses(report))
    return TrackerProbe(**{**report.__dict__, "diagnoses": diagnoses})
