"""Ctrl-C while a command starts (importing its modules, reading its files) or runs: exit code 130 and
one line on stderr, never a Python traceback. Real processes, real SIGINT.

``import parapose`` itself loads nothing heavy (its names load on first use), so it ends a few
milliseconds into the start, and the command line's own module follows in about 2 ms; the signal is
sent from 50 ms after the package import on (the whole of a command's heavy start-up). What comes
before, the interpreter's own start-up and those 2 ms, is not covered."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

_PACKAGE_IMPORTED = "parapose"
"""``-X importtime`` writes a line ending in this module name when ``import parapose`` has finished,
before the command line's own modules are imported (``parapose.cli.main`` imports them inside
``main``)."""


def _interrupted(args: list[str], delay_s: float) -> tuple[int, list[str]]:
    """Start the ``parapose`` console script (``python -X importtime``) with ``args``, send SIGINT
    ``delay_s`` after the package is imported, and return the exit code and the stderr lines that
    are not import timings."""
    script = Path(sys.executable).with_name("parapose")
    command = [str(script)] if script.is_file() else ["-m", "parapose"]
    process = subprocess.Popen(
        [sys.executable, "-X", "importtime", *command, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stderr is not None
    imported = threading.Event()
    lines: list[str] = []

    def read() -> None:
        assert process.stderr is not None
        for line in process.stderr:
            if line.startswith("import time:"):
                if line.rsplit("|", 1)[-1].strip() == _PACKAGE_IMPORTED:
                    imported.set()
            else:
                lines.append(line.rstrip("\n"))
        imported.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert imported.wait(60), "the package was never imported"
        time.sleep(delay_s)
        process.send_signal(signal.SIGINT)
        code = process.wait(60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    reader.join(10)
    return code, lines


# The short delays land in NumPy's import (an interrupted extension module reports an ImportError,
# "PyCapsule_Import could not import module", unless the Ctrl-C is held until the imports are done):
# 5 of 30 starts at 50 ms failed so before `main` held it, so they are tried several times.
@pytest.mark.parametrize("delay_s", [0.05] * 4 + [0.1] * 4 + [0.3, 0.6, 1.0, 1.5])
def test_ctrl_c_while_starting_exits_quietly(delay_s: float, tmp_path: Path) -> None:
    # The twin demo takes tens of seconds: every delay lands before its end.
    code, lines = _interrupted(["demo", "--only", "twin", "--out", str(tmp_path)], delay_s)
    assert code != 0, "the command finished before the signal"
    # 130 from `main`; or, when the interrupt landed in an extension module's initialisation,
    # CPython's own flag for an interrupt makes it end by re-raising SIGINT after `main`'s exit
    # (what a shell shows as 130 too). Either way: the one line, no traceback.
    assert code in (130, -signal.SIGINT), lines
    assert lines == ["parapose: error: interrupted"]
