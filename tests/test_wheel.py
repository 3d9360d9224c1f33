"""What a user who types ``pip install parapose`` gets: ``make wheel`` builds the abi3 wheel and the
sdist, a fresh virtual environment away from the source tree installs the wheel (its dependencies
from the package index), and ``parapose demo --only twin`` runs there on the packaged robots and
scenarios.

The test builds with the project's own ``make wheel`` (into a temporary ``dist``), so the Makefile
target is what is checked. It takes a few minutes (a release build of the extension, whose
dependencies the editable install has already compiled, and the new environment's installs).
"""

from __future__ import annotations

import json
import os
import subprocess
import tarfile
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``make wheel``'s output folder (a temporary one: the checkout's ``dist/`` is left alone)."""
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        ["make", "--no-print-directory", "wheel", f"DIST={out}"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    return out


def test_one_abi3_wheel_and_an_sdist_with_the_sources(dist: Path) -> None:
    wheels = sorted(dist.glob("parapose-*.whl"))
    assert len(wheels) == 1, wheels
    # abi3: one wheel serves every supported CPython (pyproject's requires-python >= 3.10).
    assert "-cp310-abi3-" in wheels[0].name, wheels[0].name
    (sdist,) = dist.glob("parapose-*.tar.gz")
    with tarfile.open(sdist) as archive:
        names = {name.split("/", 1)[1] for name in archive.getnames() if "/" in name}
    for needed in (
        "pyproject.toml",
        "Cargo.toml",
        "Cargo.lock",
        "crates/parapose-core/src/lib.rs",
        "crates/parapose-rt/src/lib.rs",
        "crates/parapose-py/src/lib.rs",
        "python/parapose/__init__.py",
        "python/parapose/robots/thesis.toml",
        "python/parapose/robots/ups/linuxcnc-hexapod.toml",
        "python/parapose/scenarios/thesis-experiment.toml",
    ):
        assert needed in names, f"{needed} missing from {sdist.name}"


def test_the_wheel_installed_away_from_the_source_runs_the_twin_demo(dist: Path, tmp_path: Path) -> None:
    (wheel,) = dist.glob("parapose-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    # No PYTHONPATH or editable install may leak the checkout into the new environment.
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    subprocess.run(
        [python, "-m", "pip", "install", "--quiet", str(wheel)],
        check=True,
        capture_output=True,
        text=True,
        env=environ,
    )
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = subprocess.run(
        [python, "-c", "import parapose, json; print(json.dumps(parapose.__file__))"],
        cwd=work,
        check=True,
        capture_output=True,
        text=True,
        env=environ,
    )
    installed = Path(json.loads(where.stdout))
    assert env_dir in installed.parents, f"parapose imported from {installed}, not the new environment"
    assert ROOT not in installed.parents

    demo = subprocess.run(
        [env_dir / "bin" / "parapose", "demo", "--only", "twin", "--out", str(work / "demo")],
        cwd=work,
        capture_output=True,
        text=True,
        env=environ,
        timeout=600,
    )
    assert demo.returncode == 0, demo.stderr[-4000:]
    summary = json.loads((work / "demo" / "summary.json").read_text())
    assert summary["passed"] is True
    assert set(summary["trajectories"]) >= {"thesis-fk", "thesis-experiment"}
    # The figures are drawn by the installed matplotlib from the packaged robot file.
    assert (work / "demo" / "robot.png").stat().st_size > 10_000
