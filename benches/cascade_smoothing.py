"""What the cascade's offset smoothing does to the joint commands: ``parapose-cascade`` on
``thesis-experiment`` (the as-built plant, the 29 Hz C-Track 35 ms late, 20 s) at the loop rates of
the robot (1 kHz) and of the fault tests (100 Hz), with the estimator's ``smoothing_s`` at 10, 20
and 50 ms (the default).

Run ``python benches/cascade_smoothing.py [--json PATH]``. Per case: the largest joint-setpoint
rate tick to tick (rad/s) over the run and after the first second, the ticks where some servo
voltage sat at its 10 V limit, the RMS servo voltage, and the steady-state error against the true
pose (x, y, z mm; α, β, γ mrad). The feedforward of ``parapose-cascade`` differentiates its joint
targets ``IK(s − b̂)`` three times, so every step of the tracker offset ``b̂`` that the smoothing lets
through becomes a spike of the setpoints; the trajectory itself needs about 0.4 rad/s.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

import parapose
from benchutil import print_machine

SMOOTHINGS_S = (0.01, 0.02, 0.05)
STEPS_MS = (1.0, 10.0)
VOLTAGE_LIMIT_V = 10.0


def case(step_ms: float, smoothing_s: float, folder: Path) -> dict[str, Any]:
    """One simulation of the cascade at ``step_ms`` with ``smoothing_s``, and its figures."""
    preset = resources.files("parapose.scenarios").joinpath("thesis-experiment.toml").read_text("utf-8")
    text = preset.replace("step_ms = 1.0", f"step_ms = {step_ms}")
    scenario = folder / f"scenario-{step_ms}.toml"
    scenario.write_text(text, encoding="utf-8")
    controller = folder / f"controller-{smoothing_s}.toml"
    controller.write_text(f'[controller]\nkind = "feedforward"\n[estimator]\nsmoothing_s = {smoothing_s}\n')
    result = parapose.simulate(scenario, controller)
    rate = np.abs(np.diff(result.joint_setpoints, axis=0)).max(axis=1) / (step_ms * 1e-3)
    after_1s = result.time[1:] > 1.0
    voltages = np.abs(result.voltages)
    metrics = result.metrics
    return {
        "step_ms": step_ms,
        "smoothing_s": smoothing_s,
        "max_setpoint_rate_rad_s": float(rate.max()),
        "max_setpoint_rate_after_1s_rad_s": float(rate[after_1s].max()),
        "saturated_ticks": int((voltages.max(axis=1) >= VOLTAGE_LIMIT_V - 1e-9).sum()),
        "ticks": len(voltages),
        "rms_voltage_v": float(np.sqrt((voltages**2).mean())),
        "steady_state_mm": [metrics[a]["steady_state"] for a in ("x", "y", "z")],
        "steady_state_mrad": [metrics[a]["steady_state"] * 1e3 for a in ("alpha", "beta", "gamma")],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    print_machine("parapose-cascade: offset smoothing and joint commands (thesis-experiment, 20 s)", False)
    with tempfile.TemporaryDirectory() as folder:
        rows = [case(step, smoothing, Path(folder)) for step in STEPS_MS for smoothing in SMOOTHINGS_S]
    print(
        f"{'loop':>7} {'smoothing':>9} {'max rate':>9} {'after 1 s':>9} {'at 10 V':>8} {'rms V':>6}"
        "  steady state x, y, z mm | alpha, beta, gamma mrad"
    )
    for row in rows:
        mm = ", ".join(f"{v:.4f}" for v in row["steady_state_mm"])
        mrad = ", ".join(f"{v:.3f}" for v in row["steady_state_mrad"])
        print(
            f"{1e3 / row['step_ms']:>5.0f}Hz {row['smoothing_s'] * 1e3:>7.0f}ms "
            f"{row['max_setpoint_rate_rad_s']:>7.2f}/s {row['max_setpoint_rate_after_1s_rad_s']:>7.2f}/s "
            f"{row['saturated_ticks']:>8} {row['rms_voltage_v']:>6.3f}  {mm} | {mrad}"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2), encoding="utf-8")


if __name__ == "__main__":
    main()
