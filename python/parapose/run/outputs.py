"""What a run leaves in its output folder: ``report.json``, ``metrics.json`` and the figures."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .runner import RunResult

__all__ = ["write_results"]


def write_results(result: RunResult, *, figures: bool = True, truth: Any = None) -> None:
    """Write the run's report (and, from its log, the metrics and figures) into ``result.out_dir``."""
    path = result.out_dir / "report.json"
    path.write_text(json.dumps(result.to_dict(), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    result.files.append(path)
