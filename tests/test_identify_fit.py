"""Identification on synthetic data: the batch objective against single responses, recovery of the
truth on noiseless data, seeds, the Pareto points, Dask == in process, saved results reload."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from parapose import _core  # noqa: PLC2701 - the extension itself
from parapose.actuators import LinearMotor, NonlinearMotor, Servo, servo_response
from parapose.actuators.model_file import load_actuator_models
from parapose.identify import (
    IdentificationError,
    identifiable_combinations,
    identify_linear,
    identify_nonlinear,
    load_identification,
    nonlinear_space,
    record_synthetic,
    trade_off_index,
)
from parapose.identify.objective import PENALTY, fit_data, objective_norms
from parapose.optimize.parallel import cluster


@pytest.fixture(scope="module")
def noisy() -> dict:
    return record_synthetic(seed=3).experiments


def test_batch_norms_are_the_single_responses(noisy: dict) -> None:
    space = nonlinear_space()
    data = fit_data(space, [noisy["pulse"]], "2")
    X = np.random.default_rng(1).uniform(space.lower, space.upper, size=(5, space.n_var))
    norms = objective_norms(data, X)[:, 0]
    experiment = noisy["pulse"]
    for row, values in zip(norms, space.full(X), strict=True):
        motor = NonlinearMotor.from_array(values)
        angle = servo_response(
            motor, Servo(), experiment.time_s, experiment.input, initial_angle=experiment.initial_angle("2")
        ).angle
        assert row == pytest.approx(np.linalg.norm(angle - experiment.measured("2")), rel=1e-12)
    # A row does not depend on the others sharing its call.
    np.testing.assert_array_equal(objective_norms(data, X[2:4]), objective_norms(data, X)[2:4])


def test_refused_candidates_get_the_finite_penalty(noisy: dict) -> None:
    experiment = noisy["pulse"]
    params = np.array([[*NonlinearMotor().to_array()], [*NonlinearMotor().to_array()]])
    params[0, 4] = -1.0  # K5 < 0: refused by the model
    norms = _core.motor_error_norms(
        "nonlinear", params, 1e-3, np.array([[8.46, 0.86, 10.0, 0.01]]), "setpoint", 0.0, 0.001, 1,
        experiment.input, experiment.measured("1"), PENALTY,
    )  # fmt: skip
    assert norms[0] == PENALTY and np.isfinite(norms).all() and norms[1] < PENALTY


def test_linear_recovers_the_identifiable_combinations_on_noiseless_data() -> None:
    record = record_synthetic(kind="linear", noise_deg=0.0, seed=5)
    result = identify_linear(
        record.experiments, actuators=["1"], population=40, generations=15, seed=2, polish_best=True
    )
    fit = result.actuators[0]
    truth = dict(zip(LinearMotor.names, record.truth[0].to_array(), strict=True))
    truth.update(kp=record.servo.kp, kd=record.servo.kd)
    expected = identifiable_combinations("linear", truth)
    # Every combination, b0 too (the servo's saturation at the pulse edges separates it from kp, kd),
    # closely (the polish stops after 60 evaluations; the fit integrates 1 RK4 step per sample, the
    # plant 10).
    for name, value in expected.items():
        assert fit.combinations[name] == pytest.approx(value, rel=2e-3), name
    assert fit.errors["pulse"]["rms_deg"] < 2e-3
    assert fit.errors["validation"]["rms_deg"] < 5e-3
    assert result.fixed == {"L": LinearMotor().L, "R": LinearMotor().R}
    assert "Fixed" in result.notes[0]


def test_nonlinear_fits_noiseless_data_and_reports_points(tmp_path: Path) -> None:
    record = record_synthetic(noise_deg=0.0, seed=7)
    result = identify_nonlinear(record.experiments, actuators=["4"], population=40, generations=12, seed=1)
    fit = result.actuators[0]
    assert set(fit.points) == {"A", "B", "C", "B_polished"}
    front = np.asarray(fit.front_rad)
    assert fit.points["A"]["objectives_rad"][1] == pytest.approx(front[:, 1].min())
    assert fit.points["C"]["objectives_rad"][0] == pytest.approx(front[:, 0].min())
    # The polished point is the identified model, and it fits the held-out input closely.
    assert fit.parameters == fit.points["B_polished"]["parameters"]
    assert fit.errors["validation"]["rms_deg"] < 0.05
    assert fit.parameters["K6"] == NonlinearMotor().K6  # fixed: the current scale
    truth = record.truth[3]
    assert fit.combinations["K5 K6"] == pytest.approx(truth.K5 * truth.K6, rel=0.05)
    # Saved and reloaded; the parameters file is an actuator model file.
    result.save(tmp_path, figures=True)
    again = load_identification(tmp_path)
    assert again.actuators[0].parameters == fit.parameters and again.notes == result.notes
    models = load_actuator_models(tmp_path / "parameters.toml")
    assert models.kind == "nonlinear" and models.labels == ("4",)
    np.testing.assert_allclose(models.motors[0].to_array(), [fit.parameters[n] for n in NonlinearMotor.names])
    assert (tmp_path / "pareto.png").stat().st_size > 0
    assert (tmp_path / "response_validation.png").stat().st_size > 0


def test_trade_off_rule_on_a_known_front() -> None:
    front = np.array([[0.0, 10.0], [1.0, 4.0], [3.0, 3.0], [6.0, 1.0], [10.0, 0.0]])
    # Normalised max: 1, 0.4, 0.3, 0.6, 1 → the third point.
    assert trade_off_index(front) == 2


def test_seeds_reproduce_and_differ(noisy: dict) -> None:
    def run(seed: int) -> dict:
        return (
            identify_nonlinear(
                noisy, actuators=["1"], population=16, generations=3, seed=seed, polish_b=False
            )
            .actuators[0]
            .parameters
        )

    assert run(4) == run(4)
    assert run(4) != run(5)


def test_dask_local_cluster_gives_the_in_process_result(noisy: dict) -> None:
    settings = {"actuators": ["2"], "population": 16, "generations": 3, "seed": 9, "polish_b": False}
    here = identify_nonlinear(noisy, **settings).actuators[0]
    with cluster(workers=2) as client:
        there = identify_nonlinear(noisy, client=client, **settings).actuators[0]
    assert there.parameters == here.parameters
    assert there.front_rad == here.front_rad


def test_bounds_without_a_stable_model_are_refused(noisy: dict) -> None:
    # K8 (the electrical rate) forced to 1e6 /s: RK4 at 1 ms diverges for every candidate.
    with pytest.raises(IdentificationError, match="no stable model") as caught:
        identify_nonlinear(
            noisy, actuators=["1"], population=8, generations=1, fixed={"K6": None, "K8": 1e6}, polish_b=False
        )
    assert caught.value.code == "no_stable_model"


def test_unknown_names_are_refused(noisy: dict) -> None:
    with pytest.raises(IdentificationError, match="cannot fix 'K9'"):
        identify_nonlinear(noisy, fixed={"K9": 1.0})
    with pytest.raises(IdentificationError, match="no experiment 'chirp'"):
        identify_nonlinear(noisy, sine="chirp")
    with pytest.raises(IdentificationError, match="actuator '7'"):
        identify_nonlinear(noisy, actuators=["7"])
    with pytest.raises(IdentificationError, match="chosen more than once"):
        identify_nonlinear(noisy, actuators=["1", "1"])
    with pytest.raises(IdentificationError, match="same experiment"):
        identify_nonlinear(noisy, pulse="sine", sine="sine")
