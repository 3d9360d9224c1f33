"""The simulator's per-scenario caches: a preset parsed once per text, a trajectory checked once per
scenario object and duration, both invalidated by what could change the answer."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import parapose
from parapose.robot.robot import Robot
from parapose.sim import scenario as scenario_module
from parapose.sim.scenario import Scenario, load_scenario


def _count_ik(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    calls: list[int] = []
    original = Robot.ik

    def counting(self: Robot, poses: Any, *args: Any, **kwargs: Any) -> Any:
        calls.append(len(np.atleast_2d(poses)))
        return original(self, poses, *args, **kwargs)

    monkeypatch.setattr(Robot, "ik", counting)
    return calls


def test_a_preset_is_parsed_once_and_its_trajectory_checked_once(monkeypatch: pytest.MonkeyPatch) -> None:
    assert load_scenario("thesis-linear") is load_scenario("thesis-linear")
    calls = _count_ik(monkeypatch)
    first = parapose.simulate("thesis-linear", "open-loop", duration=0.2, record=False)
    again = parapose.simulate("thesis-linear", "thesis-ga-pid", duration=0.2, record=False)
    assert calls == [201], calls  # one check of 201 poses for both runs
    parapose.simulate("thesis-linear", "open-loop", duration=0.3, record=False)
    assert calls == [201, 301]  # another duration: its own check
    # The cached run is the uncached one: the same numbers as a fresh scenario object.
    fresh = Scenario.from_toml_string(
        (Path(scenario_module.__file__).parent.parent / "scenarios" / "thesis-linear.toml").read_text(),
        name="thesis-linear",
    )
    assert fresh is not load_scenario("thesis-linear")
    recomputed = parapose.simulate(fresh, "open-loop", duration=0.2, record=False)
    assert calls == [201, 301, 201]
    assert repr(recomputed.metrics) == repr(first.metrics)  # NaN (no lag without signals) included
    assert again.status == "completed"


def test_an_edited_preset_is_parsed_again(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    source = Path(scenario_module.__file__).parent.parent / "scenarios" / "thesis-linear.toml"
    copy = tmp_path / "thesis-linear.toml"
    copy.write_text(source.read_text())
    monkeypatch.setattr(scenario_module, "_presets", lambda: {"thesis-linear": copy})
    before = Scenario.preset("thesis-linear")
    assert Scenario.preset("thesis-linear") is before
    copy.write_text(source.read_text().replace("seed = 0", "seed = 12345", 1))
    after = Scenario.preset("thesis-linear")
    assert after is not before and after.seed == 12345
