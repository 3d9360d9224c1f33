"""Recovery from the thesis's 2 mm pose steps under chapter 4's measurement noise, over noise seeds.

Runs ``thesis-linear-noise-disturbance`` (steps of +2 mm on x, y, z at 6 s and 8 s; white noise of
variance 0.5 mm² on every pose sample at 1 kHz) with each controller for ``--seeds`` noise seeds and
reports, per step, the recovery time: the last instant within 2 s of the step at which the true
position error on any of x, y, z is outside 0.05 mm. Beside it, the information bound: no
estimator of a step from ``n`` samples of white noise ``σ`` does better than ``σ/√n`` (Cramér–Rao),
so 0.5 s after a step the offset (and with it the true pose) is uncertain by at least
``0.71 mm / √500 = 0.032 mm`` per axis, and the chance that all three axes are within 0.05 mm at that
instant is at most ``P(|N(0, 1)| < 0.05/0.032)³``.

    python examples/disturbance_recovery.py --out out/recovery [--seeds 8]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from parapose import simulate
from parapose.sim.scenario import load_scenario

SCENARIO = "thesis-linear-noise-disturbance"
BAND_MM = 0.05
WINDOW_S = 2.0


def recovery_times(time_s: np.ndarray, error_mm: np.ndarray, steps_s: list[float]) -> list[float]:
    """Per step: the last time (s after the step) at which ``max |error|`` over x, y, z exceeds the band."""
    worst = np.abs(error_mm).max(axis=1)
    times = []
    for step_s in steps_s:
        window = (time_s >= step_s) & (time_s < step_s + WINDOW_S - 1e-9)
        outside = time_s[window][worst[window] > BAND_MM]
        times.append(float(outside.max() - step_s) if outside.size else 0.0)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="directory for the JSON and the figure")
    parser.add_argument("--seeds", type=int, default=8, help="noise seeds per controller (default 8)")
    parser.add_argument(
        "--controllers", nargs="+", default=["parapose-cascade", "parapose-ff"], help="controller presets"
    )
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    scenario = load_scenario(SCENARIO)
    steps_s = sorted({step.time_s for step in scenario.disturbances})
    sigma_mm = math.sqrt(scenario.position_noise_variance_m2) * 1e3
    samples = 0.5 / scenario.step_s
    bound_mm = sigma_mm / math.sqrt(samples)
    p_axis = math.erf(BAND_MM / bound_mm / math.sqrt(2.0))
    report: dict[str, object] = {
        "scenario": SCENARIO,
        "band_mm": BAND_MM,
        "noise_sigma_mm": sigma_mm,
        "cramer_rao_sigma_at_0.5s_mm": bound_mm,
        "best_possible_probability_within_band_at_0.5s": p_axis**3,
        "controllers": {},
    }
    figure, axes = plt.subplots(len(args.controllers), 1, figsize=(9, 3 * len(args.controllers)), sharex=True)
    axes = np.atleast_1d(axes)
    print(f"{SCENARIO}: steps at {steps_s} s, noise σ = {sigma_mm:.3f} mm at {1 / scenario.step_s:.0f} Hz")
    print(
        f"bound 0.5 s after a step: σ/√n = {bound_mm:.4f} mm per axis; "
        f"P(all of x, y, z within {BAND_MM} mm) ≤ {p_axis**3:.2f}"
    )
    for controller, axis in zip(args.controllers, axes, strict=True):
        times: list[float] = []
        at_half_mm: list[float] = []
        for seed in range(args.seeds):
            result = simulate(scenario, controller=controller, seed=seed)
            error_mm = (result.pose_setpoint - result.pose_true)[:, :3] * 1e3
            times += recovery_times(result.time, error_mm, steps_s)
            for step_s in steps_s:
                late = (result.time >= step_s + 0.5) & (result.time < step_s + WINDOW_S - 1e-9)
                at_half_mm.append(float(np.abs(error_mm[late]).max()))
            if seed == 0:
                axis.plot(result.time, error_mm, linewidth=0.7, label=["x", "y", "z"])
        within = sum(t <= 0.5 for t in times)
        summary = {
            "recovery_s": times,
            "recovery_median_s": float(np.median(times)),
            "recovery_max_s": float(np.max(times)),
            "steps_recovered_within_0.5s": within,
            "steps": len(times),
            "max_error_after_0.5s_mm_median": float(np.median(at_half_mm)),
            "max_error_after_0.5s_mm_max": float(np.max(at_half_mm)),
        }
        report["controllers"][controller] = summary  # type: ignore[index]
        print(
            f"  {controller:<18} recovery to {BAND_MM} mm: median {summary['recovery_median_s']:.3f} s, "
            f"max {summary['recovery_max_s']:.3f} s, within 0.5 s {within}/{len(times)}; "
            f"largest error from 0.5 s on: median {summary['max_error_after_0.5s_mm_median']:.3f} mm, "
            f"max {summary['max_error_after_0.5s_mm_max']:.3f} mm"
        )
        axis.set_xlim(steps_s[0] - 0.5, steps_s[-1] + WINDOW_S)
        axis.set_ylim(-0.3, 0.3)
        axis.axhspan(-BAND_MM, BAND_MM, color="0.9")
        axis.set_title(f"{controller}: true position error, seed 0")
        axis.set_ylabel("mm")
        axis.legend(loc="upper right")
    axes[-1].set_xlabel("t (s)")
    figure.tight_layout()
    figure.savefig(args.out / "disturbance_recovery.png", dpi=110)
    (args.out / "disturbance_recovery.json").write_text(json.dumps(report, indent=2))
    print(f"wrote {args.out / 'disturbance_recovery.json'} and disturbance_recovery.png")


if __name__ == "__main__":
    main()
