"""The logs that killed runs left: found before a run, named on the ``parapose.run`` logger, and the one
in the run's own output folder set aside rather than overwritten."""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

from .mcap_records import log_is_finalised

__all__ = ["KILLED_LOG_PATTERN", "LEGACY_STAGING_PATTERN", "LOG_NAME", "find_unfinished_logs"]

LOG_NAME = "run.mcap"
"""The log's file name in the output folder."""
KILLED_LOG_PATTERN = "run-killed-*.mcap"
"""The names a killed run's log is set aside under, in its output folder."""
LEGACY_STAGING_PATTERN = "/dev/shm/parapose-run-*.mcap"
"""Where earlier versions staged the log during a run (tmpfs): a killed run of theirs left it there."""
_LOG = logging.getLogger("parapose.run")
_IN_PROGRESS_S = 5.0
"""A log modified this recently may be another run's in progress (the logger writes every 0.25 s): not
taken for a killed run's."""


def find_unfinished_logs(out: Path) -> list[Path]:
    """Logs that killed runs left, before a run into ``out``: a log the runtime never finalised (no MCAP
    footer) as ``out/run.mcap`` (set aside here as ``out/run-killed-<time>.mcap``, so that the new run
    does not overwrite it), in the sibling output folders (``out/../*/run.mcap``), and the staging files
    of earlier versions under ``/dev/shm``. Each is named on the ``parapose.run`` logger. A log written
    to in the last 5 s is left alone (another run may be writing it)."""

    def unfinished(path: Path) -> bool:
        return (
            path.is_file()
            and time.time() - path.stat().st_mtime > _IN_PROGRESS_S
            and not log_is_finalised(path)
        )

    found: list[Path] = []
    current = out / LOG_NAME
    if not current.is_symlink() and unfinished(current):
        stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(current.stat().st_mtime))
        kept = out / KILLED_LOG_PATTERN.replace("*", stamp)
        os.replace(current, kept)
        _LOG.warning("%s: a log left by a killed run (never finalised); kept as %s", current, kept)
        found.append(kept)
    siblings = sorted(out.parent.glob(f"*/{LOG_NAME}")) if out.parent != out else []
    legacy = sorted(Path(LEGACY_STAGING_PATTERN).parent.glob(Path(LEGACY_STAGING_PATTERN).name))
    for path in [*siblings, *legacy]:
        if path.parent != out and unfinished(path):
            _LOG.warning(
                "%s: a log left by a killed run (never finalised); read it with parapose runlog", path
            )
            found.append(path)
    return found
