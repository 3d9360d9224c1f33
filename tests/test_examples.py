"""Every script in examples/ runs to completion (exit 0) with ``--out`` a temporary directory.

Convention for examples: accept ``--out DIR`` and write files only there.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


def test_there_are_examples() -> None:
    assert EXAMPLES, "examples/ holds no script"


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda path: path.name)
def test_example_runs(script: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, script, "--out", out],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, f"{script.name} failed:\n{result.stdout}\n{result.stderr}"
    assert "Traceback" not in result.stderr
    assert out.is_dir() and any(out.iterdir()), f"{script.name} wrote nothing into --out"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["out"], "wrote outside --out"
