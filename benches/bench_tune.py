"""Side-by-side benchmark of one GA generation of ``parapose tune``: the batch evaluation against a loop.

Run ``python benches/bench_tune.py [--quick] [--population N] [--json PATH]``. Scenario
``thesis-nonlinear`` (10 s at 1 kHz, six nonlinear motors spread 3 %), the PID of ``parapose tune``.
The population is what the GA evaluates: ``--population`` (default 50, the thesis's) candidates drawn
the way pymoo's initial sampling draws them (uniform in the default PID bounds, seed 0; some of them
diverge and stop early, as in a real generation), and a second population of candidates near
the thesis's GA gains (Kp, Ki, Kd × U(0.8, 1.2); most, not all, run the full 10 s).

Per population, side by side in the same process:

1. batch: the evaluation ``parapose tune`` runs per generation
   (``parapose.tune.tuning.evaluate_candidates``: one
   ``simulate_batch`` call for the whole population on all cores, the objective and penalties);
2. loop: the same candidates as a loop of single ``parapose.simulate(..., record=False)`` calls (what
   a user would write around the public API), the objective computed from each result.

Both give the same objective values (checked). Reported: median wall time per generation of each
and their ratio. Figures are medians of repeated runs after a warm-up; the machine may be shared.
This is not a test.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from benchutil import median_seconds, print_machine
from parapose.sim.scenario import load_scenario
from parapose.sim.simulation import simulate
from parapose.tune.space import gain_space
from parapose.tune.tuning import evaluate_candidates, penalised_objective

SCENARIO = "thesis-nonlinear"
THESIS_GA_GAINS = np.array([7.627, 7.692, 2.561])


def populations(size: int) -> dict[str, NDArray[np.float64]]:
    """The two populations: GA-like uniform samples in the default bounds, and ones near table 4.4."""
    space = gain_space("pid")
    rng = np.random.default_rng(0)
    uniform = rng.uniform(space.lower, space.upper, size=(size, len(space.names)))
    near = THESIS_GA_GAINS * rng.uniform(0.8, 1.2, size=(size, 3))
    return {
        "initial (uniform in the default bounds)": uniform,
        "near the thesis GA gains (× U(0.8, 1.2))": near,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--population", type=int, default=50, help="candidates per generation (default 50)")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results as JSON")
    args = parser.parse_args(argv)
    repeats = 3 if args.quick else 7

    info = print_machine("parapose tune: one generation's evaluation, batch vs loop", args.quick)
    print(f"scenario {SCENARIO}, population {args.population}, medians of {repeats} runs after a warm-up\n")

    scenario = load_scenario(SCENARIO)
    space = gain_space("pid")
    samples = round(scenario.duration_s / scenario.step_s) + 1
    rows: list[dict[str, Any]] = []
    for label, X in populations(args.population).items():

        def batch(X: NDArray[np.float64] = X) -> NDArray[np.float64]:
            return evaluate_candidates(
                X, scenario=scenario, space=space, objective="l2", duration=None, seed=None
            )

        def loop(X: NDArray[np.float64] = X) -> NDArray[np.float64]:
            results = [simulate(scenario, space.controller(x), record=False) for x in X]
            return np.array([penalised_objective(result, "l2", samples) for result in results])

        np.testing.assert_array_equal(batch(), loop())
        completed = int(np.sum(batch()[:, 1] == 0))
        batch_s, batch_min = median_seconds(batch, repeats)
        loop_s, loop_min = median_seconds(loop, repeats)
        rows.append(
            {
                "population": label,
                "candidates": len(X),
                "completed_runs": completed,
                "batch_s": batch_s,
                "batch_min_s": batch_min,
                "loop_s": loop_s,
                "loop_min_s": loop_min,
                "ratio_loop_over_batch": loop_s / batch_s,
            }
        )
        print(
            f"{label}: {completed}/{len(X)} runs complete\n"
            f"  batch (one simulate_batch call): {batch_s:.3f} s per generation (min {batch_min:.3f})\n"
            f"  loop of single simulate calls:   {loop_s:.3f} s per generation (min {loop_min:.3f})\n"
            f"  ratio loop / batch: {loop_s / batch_s:.2f}x"
        )
    if args.json:
        args.json.write_text(json.dumps({"machine": info, "rows": rows}, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
