"""Side-by-side identification benchmark: NSGA-II over parapose's batched Rust responses against the
same pymoo run whose evaluation is the same model written in NumPy (vectorised over the population).

Run ``python benches/bench_identify.py [--quick] [--numpy-generations N] [--json PATH]``.

Data: ``parapose identify record --synthetic`` (seed 0), actuator 1: J1 over the pulse (4001 samples)
and J2 over the sine (4501 samples) at 1 kHz, through the table 3.1 servo.

1. parapose: ``identify_nonlinear`` with the thesis's settings, population 250, 100 generations
   (``--quick``: 20), crossover 0.8, mutation 0.1, no polish: wall time of the whole run (target
   <= 60 s) and per generation (one population = one call into Rust per objective, rayon over the
   candidates).
2. NumPy: the same pymoo NSGA-II (same problem, bounds, seed, operators) whose ``_evaluate`` runs
   the model in NumPy, each sample a handful of array operations over the whole population: the
   PD servo (derivative filter 10 ms, +-10 V, bumpless first update) and one RK4 step of eq.
   3.21-3.22 with ``sgn(w) ~ tanh(w / 1e-3)``, the voltage held over the sample, from rest at the
   same initial angle. It runs ``--numpy-generations`` generations (default 3; it is slow); the
   two are compared per generation (target: parapose >= 20x faster). Its objectives on one
   population are checked against parapose's (they are the same model: agreement to round-off).
3. Where the time of a parapose generation goes: one population's objectives through the core
   (``objective_norms``: 250 candidates in lock-step, 32 a chunk, SIMD across candidates) and the
   same NSGA-II generation with a free evaluation (pymoo's own selection, crossover, mutation,
   non-dominated sorting and duplicate elimination: the floor of any evaluation's generation, so
   NumPy's generation over it bounds the ratio whatever the evaluation costs).
4. The physical limit of the evaluation: the vector operations of one candidate-sample of the
   lock-step kernel, counted from its source (``OPS_PER_CANDIDATE_SAMPLE``), over the machine's
   rate (8 doubles per AVX-512 operation, ``VECTOR_OPS_PER_CYCLE`` a cycle, the clock of
   ``/proc/cpuinfo``, every usable core): how far the population's evaluation is from it.

Figures are medians of wall time where repeated; the machine may be shared (its load is printed),
so the ratio is also printed in CPU time (parapose's summed over its threads: the work, which an idle
machine divides by its cores).
This is not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.optimize import minimize

sys.path.insert(0, str(Path(__file__).resolve().parent))

from benchutil import clock_hz, machine, median_seconds
from parapose.identify import identify_nonlinear, nonlinear_space, record_synthetic
from parapose.identify.objective import FitData, fit_data, objective_norms

POPULATION = 250
GENERATIONS = 100

#: Vector-lane operations of one candidate and one sample in the lock-step kernel, counted from
#: ``crates/parapose-core/src/actuator/lockstep.rs`` and ``lane_exp.rs`` (a fused multiply-add is one):
#: four derivatives, each the exp (clamp 2, reduction 5, Estrin tail 14, expm1 2, 2^n 2, scale 1, masks
#: 4), its argument 2, sgn 5 and eq. 3.21-3.22 11; the three stage states (9), the RK4 combination
#: (15), the servo (20), the finiteness check (9) and the norm's sum (3). That is the work of a sample
#: out of the smoothing band of sgn; one in it adds tanh to each derivative (``TANH_OPS``), so this
#: count makes the limit a lower bound of the time.
OPS_PER_CANDIDATE_SAMPLE = 4 * (30 + 2 + 5 + 11) + 9 + 15 + 20 + 9 + 3
#: The lane operations of one tanh (quotient, cap, reduction, tail, 2^n, expm1, quotient, sign).
TANH_OPS = 36
#: Double lanes per AVX-512 operation, and vector operations issued per cycle (two FP ports).
LANES_PER_OPERATION = 8
VECTOR_OPS_PER_CYCLE = 2


class FreeProblem(Problem):  # type: ignore[misc]
    """The same problem's shape with a free evaluation: what pymoo itself costs per generation."""

    def __init__(self, data: FitData) -> None:
        super().__init__(n_var=data.space.n_var, n_obj=2, xl=data.space.lower, xu=data.space.upper)

    def _evaluate(self, X: NDArray[np.float64], out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        out["F"] = np.column_stack([X.sum(axis=1), -X.sum(axis=1)])


def numpy_norms(data: FitData, X: NDArray[np.float64]) -> NDArray[np.float64]:
    """The objectives of ``objective_norms`` computed in NumPy, vectorised over the rows of ``X``."""
    values = data.space.full(X)
    k1, k2, k3, k4, k5, k6, k7, k8 = (values[:, j] for j in range(8))
    eps = data.sign_epsilon
    servo = data.servo
    columns = []
    for track in data.tracks:
        dt = track.dt_s
        a = np.exp(-dt / servo.derivative_filter_tau)
        theta = np.full(X.shape[0], track.initial_angle_rad)
        omega = np.zeros(X.shape[0])
        current = np.zeros(X.shape[0])
        previous = np.zeros(X.shape[0])
        rate = np.zeros(X.shape[0])
        sum_sq = np.zeros(X.shape[0])

        def derivative(w: NDArray[np.float64], i: NDArray[np.float64], v: NDArray[np.float64]) -> Any:
            sign = np.tanh(w / eps)
            dw = -k1 * w - (k2 + k3 * np.exp(-k4 * np.abs(w))) * sign + k5 * i
            return w, dw, k6 * v - k7 * w - k8 * i

        for index, (setpoint, measured) in enumerate(zip(track.input, track.measured_rad, strict=True)):
            sum_sq += (theta - measured) ** 2
            error = setpoint - theta
            rate = a * rate + (1 - a) * (error - previous) / dt if index else np.zeros_like(theta)
            previous = error
            volts = np.clip(servo.kp * error + servo.kd * rate, -servo.voltage_limit, servo.voltage_limit)
            h = dt
            a1, b1, c1 = derivative(omega, current, volts)
            a2, b2, c2 = derivative(omega + 0.5 * h * b1, current + 0.5 * h * c1, volts)
            a3, b3, c3 = derivative(omega + 0.5 * h * b2, current + 0.5 * h * c2, volts)
            a4, b4, c4 = derivative(omega + h * b3, current + h * c3, volts)
            theta = theta + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            omega = omega + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
            current = current + h / 6 * (c1 + 2 * c2 + 2 * c3 + c4)
        norms = np.sqrt(sum_sq)
        columns.append(np.where(np.isfinite(norms), np.minimum(norms, 1e3), 1e3))
    return np.column_stack(columns)


class NumpyProblem(Problem):  # type: ignore[misc]
    def __init__(self, data: FitData) -> None:
        self.fit_data = data
        super().__init__(n_var=data.space.n_var, n_obj=2, xl=data.space.lower, xu=data.space.upper)

    def _evaluate(self, X: NDArray[np.float64], out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        with np.errstate(all="ignore"):
            out["F"] = numpy_norms(self.fit_data, X)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="20 parapose generations instead of 100")
    parser.add_argument("--numpy-generations", type=int, default=3, help="generations of the NumPy run")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    generations = 20 if args.quick else GENERATIONS
    experiments = record_synthetic(seed=0).experiments
    data = fit_data(nonlinear_space(), [experiments["pulse"], experiments["sine"]], "1")

    # Same model: the NumPy objectives agree with parapose's on one random population.
    X = np.random.default_rng(0).uniform(data.space.lower, data.space.upper, size=(20, data.space.n_var))
    with np.errstate(all="ignore"):
        difference = float(np.max(np.abs(numpy_norms(data, X) - objective_norms(data, X))))

    start, start_cpu = time.perf_counter(), time.process_time()
    result = identify_nonlinear(
        experiments, actuators=["1"], population=POPULATION, generations=generations, seed=0, polish_b=False
    )
    parapose_s = time.perf_counter() - start
    parapose_cpu_s = time.process_time() - start_cpu
    fit = result.actuators[0]

    algorithm = NSGA2(
        pop_size=POPULATION,
        crossover=SBX(prob=0.8, eta=15),
        mutation=PM(prob=1.0, prob_var=0.1, eta=20),
        eliminate_duplicates=True,
    )
    start, start_cpu = time.perf_counter(), time.process_time()
    minimize(NumpyProblem(data), algorithm, ("n_gen", args.numpy_generations), seed=0, verbose=False)
    numpy_s = time.perf_counter() - start
    numpy_cpu_s = time.process_time() - start_cpu

    start, start_cpu = time.perf_counter(), time.process_time()
    minimize(FreeProblem(data), algorithm, ("n_gen", generations), seed=0, verbose=False)
    pymoo_per_gen_s = (time.perf_counter() - start) / generations
    pymoo_cpu_per_gen_s = (time.process_time() - start_cpu) / generations
    population = np.random.default_rng(1).uniform(
        data.space.lower, data.space.upper, size=(POPULATION, data.space.n_var)
    )
    evaluation_s, _ = median_seconds(lambda: objective_norms(data, population), 5)

    per_gen_parapose = parapose_s / generations
    per_gen_numpy = numpy_s / args.numpy_generations
    samples = int(sum(track.input.size for track in data.tracks))
    candidate_samples = POPULATION * samples
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    rate = clock_hz() * VECTOR_OPS_PER_CYCLE * LANES_PER_OPERATION * cores
    limit_s = candidate_samples * OPS_PER_CANDIDATE_SAMPLE / rate
    limit_in_band_s = candidate_samples * (OPS_PER_CANDIDATE_SAMPLE + 4 * TANH_OPS) / rate
    figures = {
        "population": POPULATION,
        "generations": generations,
        "samples_per_candidate": samples,
        "parapose_run_s": parapose_s,
        "parapose_run_s_projected_100_generations": per_gen_parapose * GENERATIONS,
        "parapose_per_generation_s": per_gen_parapose,
        "numpy_generations": args.numpy_generations,
        "numpy_per_generation_s": per_gen_numpy,
        "speedup_per_generation": per_gen_numpy / per_gen_parapose,
        "cpu_s_per_generation": {
            "parapose_all_threads": parapose_cpu_s / generations,
            "numpy": numpy_cpu_s / args.numpy_generations,
            "pymoo_free_evaluation": pymoo_cpu_per_gen_s,
        },
        "evaluation_s": evaluation_s,
        "evaluation_ns_per_candidate_sample": evaluation_s / candidate_samples * 1e9,
        "pymoo_free_evaluation_per_generation_s": pymoo_per_gen_s,
        "limit": {
            "ops_per_candidate_sample": OPS_PER_CANDIDATE_SAMPLE,
            "clock_hz": clock_hz(),
            "cores": cores,
            "evaluation_s": limit_s,
            "evaluation_every_sample_in_band_s": limit_in_band_s,
            "speedup_per_generation": per_gen_numpy / (limit_s + pymoo_per_gen_s),
        },
        "numpy_vs_parapose_max_objective_difference_rad": difference,
        "validation_rms_deg": fit.errors["validation"]["rms_deg"],
        "targets": {"run_s": 60.0, "speedup": 20.0},
        "machine": machine(),
    }
    print(f"NSGA-II {POPULATION} x {generations} generations, actuator 1, {samples} samples per candidate")
    print(f"  parapose: {parapose_s:.1f} s ({per_gen_parapose * 1e3:.0f} ms per generation; 100 generations: "
          f"{per_gen_parapose * GENERATIONS:.1f} s, target <= 60 s)")  # fmt: skip
    print(f"  NumPy:    {per_gen_numpy * 1e3:.0f} ms per generation ({args.numpy_generations} generations)")
    cpu = figures["cpu_s_per_generation"]
    print(f"  ratio:    {figures['speedup_per_generation']:.1f}x per generation (target >= 20x); in CPU time "
          f"(robust to a shared machine; parapose's summed over its threads): {cpu['numpy'] * 1e3:.0f} / "
          f"{cpu['parapose_all_threads'] * 1e3:.0f} ms = "
          f"{cpu['numpy'] / cpu['parapose_all_threads']:.1f}x")  # fmt: skip
    print(f"  where a generation goes: the population's objectives {evaluation_s * 1e3:.1f} ms "
          f"({figures['evaluation_ns_per_candidate_sample']:.2f} ns per candidate-sample), pymoo itself "
          f"{pymoo_per_gen_s * 1e3:.1f} ms (a free evaluation)")  # fmt: skip
    ghz = clock_hz() / 1e9
    print(f"  limit: {OPS_PER_CANDIDATE_SAMPLE} lane operations per candidate-sample / ({ghz:.2f} GHz "
          f"x {VECTOR_OPS_PER_CYCLE} x {LANES_PER_OPERATION} lanes x {cores} cores) = "
          f"{limit_s * 1e3:.1f} ms per population ({evaluation_s / limit_s:.1f}x above it); with pymoo's "
          f"own cost the ratio could reach {figures['limit']['speedup_per_generation']:.0f}x; every sample "
          f"in sgn's smoothing band (+{TANH_OPS} a derivative): {limit_in_band_s * 1e3:.1f} ms")  # fmt: skip
    bound = figures["numpy_per_generation_s"] / pymoo_per_gen_s
    bound_cpu = cpu["numpy"] / pymoo_cpu_per_gen_s
    figures["pymoo_bound_speedup_per_generation"] = {"wall": bound, "cpu": bound_cpu}
    print(f"  pymoo's own bound: NumPy's generation / pymoo's alone (a free evaluation) = {bound:.0f}x, in "
          f"CPU time {bound_cpu:.0f}x")  # fmt: skip
    print(f"  same model: max |J_numpy - J_parapose| = {difference:.2e} rad on 20 random candidates")
    print(f"  validation RMS (actuator 1, no polish): {figures['validation_rms_deg']:.4f} deg")
    print(f"  load average: {figures['machine']['load_average_1_5_15']}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
