"""GA tuning (parapose.tune, parapose tune): objectives, penalties, seeds, Dask, saved results, CLI.

Runs are small (a few candidates, a few generations, runs of about a second) to keep this fast.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from parapose.cli.main import main
from parapose.errors import ScenarioError
from parapose.optimize.parallel import cluster
from parapose.sim.controller_file import load_controller
from parapose.sim.metrics import AXES
from parapose.sim.simulation import simulate, simulate_batch
from parapose.tune.result import TuningResult
from parapose.tune.space import PENALTY, TuningError, gain_space
from parapose.tune.tuning import objective_values, tune

SCENARIO = "thesis-nonlinear"
DURATION_S = 1.0
STABLE_BOUNDS = ["--kp", "5", "10", "--ki", "5", "10", "--kd", "1", "3"]
"""CLI bounds around the thesis's GA gains, where every candidate completes."""
SMALL: dict[str, Any] = {"population": 8, "generations": 3, "duration": DURATION_S, "progress": False}


def _comparable(result: TuningResult) -> dict[str, Any]:
    """The result without what depends on the wall clock or on where it ran."""
    data = result.to_dict()
    data.pop("wall_time_s")
    data["settings"].pop("evaluated_on")
    for row in data["history"]:
        row.pop("elapsed_s")
    return data


def _same_metrics(a: dict[str, dict[str, float]], b: dict[str, dict[str, float]]) -> bool:
    """Equal metrics, NaN (the lag of a batch run) equal to NaN."""
    return all(
        np.array_equal(np.array(list(a[axis].values())), np.array(list(b[axis].values())), equal_nan=True)
        and a[axis].keys() == b[axis].keys()
        for axis in AXES
    )


@pytest.fixture(scope="module")
def small_run() -> TuningResult:
    return tune(SCENARIO, seed=3, **SMALL)


# --- objectives against the recorded signals --------------------------------------------------------


def test_objectives_match_the_recorded_error() -> None:
    """l2 = sqrt((1/T) ∫ |e|² dt) and itae = Σ ∫ t|e| dt (trapezoids), angles in degrees, from the signals."""
    result = simulate(SCENARIO, "thesis-ga-pid", duration=2.0)
    error = result.error()
    error[:, :3] *= 1e3
    error[:, 3:] = np.degrees(error[:, 3:])
    time = result.time
    l2 = math.sqrt(np.trapezoid(np.sum(error**2, axis=1), time) / time[-1])
    assert objective_values(result, "l2") == pytest.approx(l2, rel=1e-9)
    itae = np.sum(np.trapezoid(time[:, None] * np.abs(error), time, axis=0))
    assert objective_values(result, "itae") == pytest.approx(itae, rel=1e-9)


def test_a_gain_dict_runs_as_the_preset_it_copies() -> None:
    """The tuned controller dict has the presets' defaults: thesis gains as a dict = thesis-ga-pid."""
    space = gain_space("pid")
    preset, copied = simulate_batch(
        SCENARIO, ["thesis-ga-pid", space.controller([7.627, 7.692, 2.561])], duration=DURATION_S
    )
    assert _same_metrics(preset.metrics, copied.metrics)


# --- the GA ----------------------------------------------------------------------------------------


def test_small_run_improves_on_its_initial_population_and_reports_the_baseline(
    small_run: TuningResult,
) -> None:
    history = small_run.history
    assert [row["generation"] for row in history] == [1, 2, 3]
    assert history[0]["evaluations"] == SMALL["population"]
    best = [row["best"] for row in history]
    assert best == sorted(best, reverse=True)  # elitist: the best never gets worse
    assert small_run.objective_value == pytest.approx(best[-1])
    assert small_run.stable and small_run.status == "completed"
    assert set(small_run.gains) == {"kp", "ki", "kd"}
    space = gain_space("pid")
    for gain, low, high in zip(space.names, space.lower, space.upper, strict=True):
        assert low <= small_run.gains[gain] <= high
    baseline = simulate_batch(SCENARIO, ["thesis-ga-pid"], duration=DURATION_S)[0]
    assert small_run.baseline_value == pytest.approx(objective_values(baseline, "l2"))
    assert small_run.beats_baseline["objective"] == (small_run.objective_value < small_run.baseline_value)


def test_the_same_seed_gives_the_same_result(small_run: TuningResult) -> None:
    again = tune(SCENARIO, seed=3, **SMALL)
    assert _comparable(again) == _comparable(small_run)
    other = tune(SCENARIO, seed=4, **SMALL)
    assert other.gains != small_run.gains


def test_dask_local_cluster_gives_the_in_process_result(small_run: TuningResult) -> None:
    with cluster(workers=2) as client:
        on_cluster = tune(SCENARIO, seed=3, client=client, **SMALL)
    assert on_cluster.settings["evaluated_on"] == "dask"
    assert _comparable(on_cluster) == _comparable(small_run)


def test_unstable_bounds_are_penalised_not_a_crash() -> None:
    """Kd 4.5-5 s with Kp 40-50 diverges at once: every candidate gets a finite penalty."""
    result = tune(SCENARIO, bounds={"kp": (40, 50), "ki": (500, 600), "kd": (4.5, 5.0)}, seed=1, **SMALL)
    assert not result.stable
    assert result.status != "completed"
    assert PENALTY <= result.objective_value <= 2 * PENALTY
    assert all(math.isfinite(row["best"]) and row["median"] is None for row in result.history)
    assert result.history[0]["penalised"] == SMALL["population"]
    assert result.beats_baseline == {"objective": False, "itae": False, "itae_every_axis": False}


def test_itae_objective_and_per_joint_pi(tmp_path: Path) -> None:
    result = tune(SCENARIO, "pi", objective="itae", per_joint=True, seed=2, **SMALL)
    assert result.kind == "filtered-pi" and result.stable
    assert len(result.gains["kp"]) == 6 and len(result.gains["ki"]) == 6
    assert result.objective_value == pytest.approx(result.itae)
    result.save(tmp_path, figures=False)
    config = load_controller(tmp_path / "controller.toml")
    assert config.spec["kp"] == result.gains["kp"]


# --- saving, reloading, the controller file ----------------------------------------------------------


def test_saved_result_reloads_and_its_controller_file_simulates(
    small_run: TuningResult, tmp_path: Path
) -> None:
    files = small_run.save(tmp_path)
    assert {path.name for path in files} == {"tuning.json", "controller.toml", "convergence.png"}
    reloaded = TuningResult.load(tmp_path)
    assert reloaded.to_dict() == small_run.to_dict()
    config = load_controller(tmp_path / "controller.toml")
    assert config.name == small_run.controller_name()
    assert config.spec == small_run.controller
    run = simulate(SCENARIO, tmp_path / "controller.toml", duration=DURATION_S, record=False)
    assert _same_metrics(run.metrics, small_run.metrics)


def test_cli_simulate_accepts_the_written_controller(
    small_run: TuningResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    small_run.save(tmp_path, figures=False)
    code = main(
        ["simulate", SCENARIO, "--controller", str(tmp_path / "controller.toml"), "--duration", "1", "--json"]
    )
    document = json.loads(capsys.readouterr().out)
    assert code == 0
    assert document["controller"] == small_run.controller_name()
    for axis in AXES:
        assert document["metrics"][axis]["itae"] == pytest.approx(small_run.metrics[axis]["itae"])


def test_load_refuses_a_folder_without_a_result(tmp_path: Path) -> None:
    with pytest.raises(TuningError, match="not found") as missing:
        TuningResult.load(tmp_path)
    assert missing.value.code == "bad_result_file"
    (tmp_path / "tuning.json").write_text('{"scenario": "x"}', encoding="utf-8")
    with pytest.raises(TuningError, match="not a tuning result"):
        TuningResult.load(tmp_path)


# --- bad input -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("arguments", "code", "message"),
    [
        ({"objective": "rms"}, "unknown_objective", "use one of l2, itae"),
        ({"controller": "lqr"}, "unknown_kind", "use one of pid, filtered-pi"),
        ({"bounds": {"kp": (5, 1)}}, "invalid_bounds", "must be greater than lower"),
        ({"bounds": {"kd": (-1, 1)}}, "invalid_bounds", "must be >= 0"),
        ({"bounds": {"ki": (0, math.nan)}}, "invalid_bounds", "not finite"),
        ({"bounds": {"kq": (0, 1)}}, "invalid_bounds", "unknown gain 'kq'"),
        ({"bounds": {"kp": 3}}, "invalid_bounds", "expected \\(lower, upper\\)"),
        ({"per_joint": True}, "invalid_setting", "one gain set for the six joints"),
        ({"population": 1}, "invalid_setting", "population"),
        ({"mutation": 1.5}, "invalid_setting", "mutation"),
        ({"seed": -1}, "invalid_setting", "seed"),
    ],
)
def test_bad_settings_are_clear_errors(arguments: dict[str, Any], code: str, message: str) -> None:
    with pytest.raises(TuningError, match=message) as error:
        tune(SCENARIO, **{**SMALL, **arguments})
    assert error.value.code == code


def test_unknown_scenario_and_fixed_key_are_refused() -> None:
    with pytest.raises(ScenarioError, match="unknown scenario preset") as error:
        tune("thesis-nonlinar", **SMALL)
    assert error.value.code == "unknown_preset"
    with pytest.raises(ScenarioError, match="derivative_filter_s") as refused:
        tune(SCENARIO, fixed={"derivative_filter_s": -1.0}, **SMALL)
    assert refused.value.code == "invalid_controller"


# --- the command -----------------------------------------------------------------------------------


def test_cli_tune_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "tuned"
    arguments = ["tune", SCENARIO, "--pop", "6", "--generations", "2", "--duration", "0.5", "--seed", "5"]
    arguments += STABLE_BOUNDS
    code = main([*arguments, "--no-progress", "--json", "--out", str(out)])
    document = json.loads(capsys.readouterr().out)
    assert code == 0
    assert document["settings"]["population"] == 6 and len(document["history"]) == 2
    assert set(document["gains"]) == {"kp", "ki", "kd"}
    assert Path(document["files"][1]) == out / "controller.toml"
    assert (out / "convergence.png").is_file()
    assert TuningResult.load(out).gains == document["gains"]


def test_cli_tune_table_and_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    arguments = ["tune", SCENARIO, "--pop", "4", "--generations", "1", "--duration", "0.5", "--no-progress"]
    assert main([*arguments, *STABLE_BOUNDS, "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "thesis-ga-pid" in text and "steady state" in text and "best gains: kp" in text
    assert main([*arguments, "--objective", "rms"]) == 2
    assert "unknown objective 'rms'" in capsys.readouterr().err
    assert main([*arguments, "--kd", "3", "1"]) == 1
    assert "must be greater than lower" in capsys.readouterr().err
    unstable = ["--kp", "40", "50", "--ki", "500", "600", "--kd", "4.5", "5", "--out", str(tmp_path / "u")]
    assert main([*arguments, *unstable]) == 1
    assert "no candidate within the bounds completed" in capsys.readouterr().err
    assert not (tmp_path / "u" / "controller.toml").exists()


def test_cli_tune_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tune", "--help"]) == 0
    out = capsys.readouterr().out
    assert "parapose tune" in out and "examples:" in out and "--workers" in out
    assert "mm" in out and "deg" in out and "thesis-ga-pid" in out
