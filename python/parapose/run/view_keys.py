"""The ``[view]`` table of a run file: the live 3D view in Foxglove (``docs/live-view.md``).

::

    [view]
    enabled = true               # serve the Foxglove WebSocket protocol during the run
    address = "127.0.0.1:8765"   # where; port 0 = any free port (printed at start)
    scene_rate_hz = 30           # the scene's (and /plot/*'s) highest rate, (0, 60] Hz
    client_backlog = 1024        # messages queued per client before the oldest are dropped for it

The table is read by :func:`read_view`; the run's server starts before motion, and a port in use is
refused there with the key ``view.address`` named.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import _core
from ..errors import RunError
from ..files.tables import Table
from ..files.units import HZ
from ..ranges import Range

if TYPE_CHECKING:
    from .._core import ViewSettingsDict
    from ..robot.robot import Robot
    from ..sim.result import SimulationResult
    from .log import RunLog

#: Foxglove's default WebSocket address, on this machine only.
DEFAULT_ADDRESS = "127.0.0.1:8765"
#: The scene's highest rate, Hz (the brief's 60 Hz cap).
SCENE_RATE_HZ = Range(0.0, 60.0, open_minimum=True)
#: Messages queued per client.
CLIENT_BACKLOG = Range(1, 1_000_000)


@dataclass(frozen=True)
class ViewSettings:
    """The live view's settings, SI.

    Attributes
    ----------
    host : str
        Address to listen on (``127.0.0.1``: this machine only).
    port : int
        TCP port (0: any free port).
    scene_rate_hz : float
        The scene's highest rate, Hz.
    client_backlog : int
        Messages queued per client before the oldest are dropped for that client.
    """

    host: str
    port: int
    scene_rate_hz: float = 30.0
    client_backlog: int = 1024

    def core_dict(self) -> ViewSettingsDict:
        """The settings as ``parapose._core.ViewServer`` takes them."""
        return {
            "host": self.host,
            "port": self.port,
            "scene_rate_hz": self.scene_rate_hz,
            "client_backlog": self.client_backlog,
        }


def parse_address(text: str) -> tuple[str, int] | None:
    """``"host:port"`` (``"[v6]:port"``) as ``(host, port)`` with port 0-65535; None otherwise."""
    host, colon, port = text.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not colon or not host.strip() or not port.isdigit() or int(port) > 65535:
        return None
    return host, int(port)


def read_view(table: Table) -> ViewSettings | None:
    """The ``[view]`` table (empty or ``enabled = false``: no view); every key checked."""
    enabled = table.boolean("enabled", False)
    text = table.text("address", DEFAULT_ADDRESS)
    address = parse_address(text)
    if address is None:
        raise table.error(
            "address",
            "bad_address",
            f'{text!r} is not HOST:PORT with a port 0-65535; write e.g. "{DEFAULT_ADDRESS}"',
        )
    rate_hz = table.number("scene_rate_hz", HZ, 30.0, within=SCENE_RATE_HZ)
    backlog = table.integer("client_backlog", 1024, within=CLIENT_BACKLOG)
    table.finish()
    if not enabled:
        return None
    return ViewSettings(host=address[0], port=address[1], scene_rate_hz=rate_hz, client_backlog=backlog)


def start_view(model: Robot, settings: ViewSettings) -> _core.ViewServer:
    """The live view's server, listening (before any motion); a :class:`RunError`
    ``view_port_in_use`` naming ``view.address`` when the port is taken."""
    try:
        return _core.ViewServer(model._model, **settings.core_dict())
    except _core.RunError as error:
        code, message = error.args
        raise RunError(f"view.address: {message}", code=code) from None


@contextmanager
def live_view(model: Robot, settings: ViewSettings | None) -> Iterator[_core.ViewServer | None]:
    """The live view for the ``with`` body (None without ``[view]``), its address on stderr; closed
    after the body, once the run's last items are shown."""
    if settings is None:
        yield None
        return
    server = start_view(model, settings)
    print(f"live view: ws://{settings.host}:{server.port} (Foxglove: Open connection)", file=sys.stderr)
    try:
        yield server
    finally:
        server.close()


def replay_log(server: _core.ViewServer, log: RunLog, speed: float = 1.0) -> None:
    """Show a run's log (:func:`parapose.run.log.read_run_log`) on ``server`` at ``speed`` × real
    time: the estimate, the setpoints, the angles and the accepted tracker samples, at their log
    times. Returns after the last tick."""
    tracker = log.tracker.select(log.tracker.accepted)
    server.replay(
        log.time_s.tolist(),
        log.log_time_ns.tolist(),
        log.pose_setpoint,
        log.pose_estimate,
        log.joint_setpoints_rad,
        log.joint_angles_rad,
        tracker.log_time_ns.tolist(),
        tracker.pose,
        speed=speed,
    )


def replay_simulation(server: _core.ViewServer, result: SimulationResult, speed: float = 1.0) -> None:
    """Show a simulation (its recorded signals) on ``server`` at ``speed`` × real time: the plant's
    true pose as the platform, the tracker's measured pose as the ghost, log times from now."""
    time_s = result.signal("time")
    start_ns = time.time_ns()
    log_time_ns = (start_ns + np.round(time_s * 1e9)).astype(np.int64).tolist()
    server.replay(
        time_s.tolist(),
        log_time_ns,
        result.signal("pose_setpoint"),
        result.signal("pose_true"),
        result.signal("joint_setpoints"),
        result.signal("joint_angles"),
        log_time_ns,
        result.signal("pose_measured"),
        speed=speed,
    )
