"""Synthetic experiments from the digital twin, with the hidden truth written beside them.

Six actuators with their own hidden parameters (the nominal model spread by ``spread``, seeded:
:func:`parapose.actuators.actuator_set_models`), the table 3.1 servo, potentiometer noise
``σ = noise_deg`` (default 0.05°, Gaussian, seeded) on the measured angle. The plant is integrated
with ``substeps`` RK4 steps per sample (default 10: close to continuous time, finer than the
models an identification fits), sampled at ``rate_hz``. Three angle-setpoint experiments, each
starting with 0.5 s at rest:

- ``pulse``: 30° for 2 s (the thesis's pulse responses, fig. 3.6–3.11), 4 s in all;
- ``sine``: 20° · sin(2π · 0.5 Hz · t) for two periods (fig. 3.13–3.18), 4.5 s in all;
- ``validation``: held out, never fitted: a chirp 15° · sin(2π (0.2 t + 0.15 t²)) (0.2 → 1.4 Hz)
  plus a 10° step at 2.5 s, 4.5 s in all.

:func:`synthetic_inputs` is the one definition of these signals: :mod:`.record` plays them on the
robot (``parapose identify record RUN.toml``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..actuators import LinearMotor, NonlinearMotor, Servo, actuator_set_models, servo_response
from ..actuators.model_file import write_actuator_models
from .experiment import Experiment, write_experiment

__all__ = ["SyntheticRecord", "record_synthetic", "synthetic_inputs"]

_REST_S = 0.5


def synthetic_inputs(rate_hz: float = 1000.0) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """The three setpoint signals ``name → (t s, setpoint rad)``."""
    deg = math.pi / 180.0

    def grid(duration_s: float) -> NDArray[np.float64]:
        return np.arange(round(duration_s * rate_hz) + 1) / rate_hz

    t = grid(4.0)
    pulse = np.where((t >= _REST_S) & (t < _REST_S + 2.0), 30.0 * deg, 0.0)
    ts = grid(4.5)
    tau = np.clip(ts - _REST_S, 0.0, None)
    sine = np.where(ts >= _REST_S, 20.0 * deg * np.sin(2 * np.pi * 0.5 * tau), 0.0)
    chirp = 15.0 * deg * np.sin(2 * np.pi * (0.2 * tau + 0.15 * tau**2)) + np.where(
        tau >= 2.0, 10.0 * deg, 0.0
    )
    validation = np.where(ts >= _REST_S, chirp, 0.0)
    return {"pulse": (t, pulse), "sine": (ts, sine), "validation": (ts, validation)}


@dataclass(frozen=True)
class SyntheticRecord:
    """What :func:`record_synthetic` made: the experiments and the hidden truth."""

    experiments: dict[str, Experiment]
    truth: tuple[LinearMotor, ...] | tuple[NonlinearMotor, ...]
    servo: Servo
    noise_deg: float
    seed: int
    out_dir: Path | None


def record_synthetic(
    out_dir: str | os.PathLike[str] | None = None,
    *,
    kind: str = "nonlinear",
    spread: float = 0.03,
    noise_deg: float = 0.05,
    seed: int = 0,
    rate_hz: float = 1000.0,
    substeps: int = 10,
) -> SyntheticRecord:
    """Record the three experiments of six hidden actuators (see the module documentation); with
    ``out_dir``, write ``pulse.csv``, ``sine.csv``, ``validation.csv`` and ``truth.toml`` there."""
    truth = actuator_set_models(kind, spread, seed)
    servo = Servo()
    labels = tuple(str(i + 1) for i in range(len(truth)))
    rng = np.random.default_rng([seed, 0x1D])  # the noise stream: separate from the spread's
    sigma = math.radians(noise_deg)
    experiments = {}
    for name, (t, setpoint) in synthetic_inputs(rate_hz).items():
        angles = np.column_stack(
            [servo_response(motor, servo, t, setpoint, substeps=substeps).angle for motor in truth]
        )
        measured = angles + sigma * rng.standard_normal(angles.shape)
        experiments[name] = Experiment(name, t, "setpoint", setpoint, labels, measured, source="synthetic")
    folder = None
    if out_dir is not None:
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        note = (
            f"synthetic: parapose identify record, {kind} twin, spread {spread:g}, seed {seed}, "
            f"potentiometer noise {noise_deg:g} deg"
        )
        for name, experiment in experiments.items():
            write_experiment(experiment, folder / f"{name}.csv", comments=(note,))
        write_actuator_models(
            folder / "truth.toml",
            labels,
            truth,
            [servo] * len(truth),
            comments=["The hidden truth of the synthetic experiments beside this file (SI units).", note],
            extra={"noise_deg": noise_deg, "seed": seed, "spread": spread, "substeps": substeps},
        )
    return SyntheticRecord(experiments, truth, servo, noise_deg, seed, folder)
