"""Real drives behind the Python actuator-driver interface (``docs/actuator-driver.md``).

:class:`~parapose.drives.cia402.Cia402Driver` drives six CiA 402 servo drives over CANopen in cyclic
synchronous position (``docs/canopen.md``); ``[actuators] kind = "canopen"`` builds it from a run file
(:mod:`parapose.drives.settings`).
"""

from __future__ import annotations

from .cia402 import Cia402Driver
from .eds import EMULATED_EDS
from .errors import DriveError
from .scaling import JointScaling

__all__ = ["EMULATED_EDS", "Cia402Driver", "DriveError", "JointScaling"]
