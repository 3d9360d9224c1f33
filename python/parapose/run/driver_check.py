"""What ``parapose run --check`` checks of a run file's drivers beyond the file, without opening a
driver or moving anything: addresses resolve, serial devices exist, a Python driver imports."""

from __future__ import annotations

import importlib
import importlib.util
import os
import socket
import stat
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

from ..errors import ScenarioError
from .driver_keys import split_address

if TYPE_CHECKING:
    from .file import RunFile

__all__ = ["DRIVER_METHODS", "check_drivers", "import_driver_module"]

DRIVER_METHODS = ("read_state", "exchange")
"""The methods a Python actuator driver must have (``docs/actuator-driver.md``)."""


def _refusal(run: RunFile, field: str, code: str, problem: str) -> ScenarioError:
    return ScenarioError(f"{field}: {problem}", field=field, source=run.source, code=code)


def _check_address(run: RunFile, field: str, text: str) -> None:
    """The address's host resolves (numeric addresses and names from the hosts file or DNS)."""
    parsed = split_address(text)
    if parsed is None:  # the reader refused it already; a RunFile built in code may still have one
        raise _refusal(run, field, "bad_address", f"{text!r} is not HOST:PORT")
    host, port = parsed
    try:
        socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as error:
        raise _refusal(
            run, field, "bad_address", f"host {host!r} of {text!r} does not resolve ({error})"
        ) from None


def _check_device(run: RunFile, device: str, field: str, code: str) -> None:
    """The serial device exists and is a character device (a tty, a pty's slave)."""
    try:
        mode = os.stat(device).st_mode
    except OSError as error:
        raise _refusal(run, field, code, f"{device}: {error.strerror}; check the port's name") from None
    if not stat.S_ISCHR(mode):
        raise _refusal(run, field, code, f"{device} is not a character device (a serial port)")


def import_driver_module(where: str) -> ModuleType:
    """The module of a Python actuator driver: ``where`` is a file (``path/to/file.py``) or a module
    (``package.module``) name. Whatever the user's module raises while it imports propagates."""
    if not where.endswith(".py"):
        return importlib.import_module(where)
    spec = importlib.util.spec_from_file_location(Path(where).stem, where)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {where}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _check_driver(run: RunFile, driver: str) -> None:
    """The Python driver's file exists, its module imports and its class has the driver's methods."""
    where, _, name = driver.rpartition(":")
    field = "actuators.driver"
    if where.endswith(".py") and not Path(where).is_file():
        raise _refusal(run, field, "driver_unavailable", f"{where}: no such file")
    try:
        module = import_driver_module(where)
    except Exception as error:  # the user's module: any failure while importing it is a refusal
        raise _refusal(
            run, field, "driver_unavailable", f"{where} does not import ({type(error).__name__}: {error})"
        ) from None
    driver_class = getattr(module, name, None)
    if not isinstance(driver_class, type):
        raise _refusal(run, field, "driver_unavailable", f"{where} has no class {name}")
    missing = [method for method in DRIVER_METHODS if not callable(getattr(driver_class, method, None))]
    if missing:
        raise _refusal(
            run,
            field,
            "driver_unavailable",
            f"class {name} has no method {', '.join(missing)}(); a driver needs read_state(timeout_s) and "
            "exchange(sequence, mode, values, timeout_s) (docs/actuator-driver.md)",
        )


def check_drivers(run: RunFile) -> None:
    """What ``parapose run --check`` checks of the drivers without opening them or moving anything:
    the addresses resolve, the serial device exists and is a character device, a Python driver's file
    exists, imports, and its class has ``read_state`` and ``exchange``.

    Raises
    ------
    ScenarioError
        ``bad_address`` (``tracker.bind``, ``actuators.robot``, ``actuators.bind``, ``setpoint.bind``),
        ``tracker_unavailable`` (``tracker.device``), ``actuators_unavailable`` (``actuators.device``),
        ``driver_unavailable`` (``actuators.driver``).
    """
    if run.tracker.kind == "serial":
        _check_device(run, run.tracker.settings["device"], "tracker.device", "tracker_unavailable")
    elif run.tracker.kind in ("udp", "natnet", "vrpn", "qtm"):
        key = "bind" if run.tracker.kind == "udp" else "address"
        _check_address(run, f"tracker.{key}", run.tracker.settings[key])
    if run.actuators.kind == "udp":
        _check_address(run, "actuators.robot", run.actuators.settings["robot"])
        _check_address(run, "actuators.bind", run.actuators.settings["bind"])
    elif run.actuators.kind == "dynamixel":
        _check_device(run, run.actuators.settings["device"], "actuators.device", "actuators_unavailable")
    else:
        _check_driver(run, run.actuators.settings["driver"])
    if run.setpoint is not None:
        _check_address(run, "setpoint.bind", run.setpoint.bind)
