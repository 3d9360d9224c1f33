"""Side-by-side closed-loop benchmark: parapose's simulator against the same loop in NumPy and SciPy.

Run ``python benches/bench_simulation.py [--quick] [--duration S] [--json PATH]``. Scenario
``thesis-nonlinear`` (issue 3's speed target): plant and model the ``thesis`` robot, the
``thesis-nonlinear`` trajectory at 1 kHz, controller ``thesis-ga-pid``, six nonlinear motors spread
3 % with actuator seed 7 (nominal servo, ideal sensor and pose feedback). Everything runs in one
process:

1. parapose: ``parapose._core.simulate`` of the 10 s run (no signals recorded): time per run and
   the real-time factor (simulated seconds per wall second; the target is >= 500x on one core).
2. The same closed loop written in NumPy, as a Python user would write it from docs/design.md §3–§6:
   feedforward ``theta_ff = IK(setpoint)`` precomputed (vectorised NumPy IK of
   ``tests/reference_closure.py``, an independent re-derivation of the kinematics); per 1 ms sample
   the IK of the true pose (the controller's measurement, also the FK's verification), the joint
   PID of ``thesis-ga-pid`` (Kp 7.627, Ki 7.692 1/s, Kd 2.561 s, derivative filter 10 ms, bumpless
   start), the PD servo (table 3.1, derivative filter 10 ms, +-10 V), the nonlinear motor model
   (eq. 3.21-3.22 with ``sgn(w) ~ tanh(w / 1e-3)``, the six spread parameter sets) and the FK of
   the plant by Newton's method in NumPy (analytic Jacobian, ``numpy.linalg.solve``, warm-started
   from the previous pose, leg-length tolerance 1e-14 m).

   The motors are integrated with ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6, atol 1e-9) over
   each 1 ms sample with the servo voltage held (zero-order hold): the controller and the servo
   are digital and sampled at 1 kHz, so this is the model; integrating the whole horizon with the
   controller inside the right-hand side would make them continuous (another system) and needs
   ``max_step <= 1 ms`` anyway. The same loop with a hand-written fixed-step RK4 (parapose's
   integrator) checks that the two loops are the same: its trajectory matches parapose's to
   round-off, while solve_ivp's differs by the integration error of RK4 at 1 kHz (both printed).

   The NumPy loops run for ``--duration`` simulated seconds (default 2 s; they are slow) and are
   compared per simulated second.
3. Batch: 64 parameter sets (the GA-PID gains with Kp, Kd x f and Ki / f, f = 0.8 ... 1.2) through
   ``parapose._core.simulate_batch`` on rayon's pool (all cores) against the same batch on one
   thread (a child process with ``RAYON_NUM_THREADS=1``): the speed-up (the target: the batch uses
   both cores of a 2-core machine). 64 ``simulate`` calls one after the other are printed beside it.
4. Every controller preset through ``parapose.simulate("thesis-nonlinear", preset)``, Python
   included (the scenario parsed and its trajectory checked once per scenario, cached): the real-time
   factor of each (the target: >= 500x for every preset).
5. The cascade's pose estimator: ``parapose.simulate`` of ``parapose-cascade`` with its offset's
   slopes (the default) against the constant offset (``slope_memory_s = 0``), on
   ``thesis-experiment`` (a 29 Hz tracker: one regression update per 34 samples) and on
   ``thesis-linear-noise-disturbance`` (pose samples at 1 kHz: one update, six 7 x 7 Cholesky solves,
   every sample, the estimator's worst case): the ratio of the times per run.

Figures are medians over repeats of wall time; machine noise applies (the machine may be shared).
This is not a test.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import reference_closure as ref
from benchutil import median_seconds, print_machine
from parapose import _core, simulate  # noqa: PLC2701 - the extension itself
from parapose.sim.controller_file import ControllerConfig

# Targets of issue 3, printed beside the measurements, never adjusted.
TARGET_REAL_TIME_FACTOR = 500.0
TARGET_BATCH_SPEEDUP = 1.5  # "uses both cores": well above 1 on a 2-core machine

DT_S = 1e-3
DURATION_S = 10.0
TRAJECTORY = "thesis-nonlinear"
ACTUATORS: dict[str, Any] = {"kind": "nonlinear", "spread": 0.03, "seed": 7}
BATCH_RUNS = 64

# thesis-ga-pid (table 4.4) and its derivative filter (parapose's DEFAULT_DERIVATIVE_FILTER_S).
PID_KP, PID_KI, PID_KD, PID_FILTER_S = 7.627, 7.692, 2.561, 0.01
# solve_ivp's tolerances: tight enough that its integration error is below RK4's at 1 kHz.
IVP_RTOL, IVP_ATOL = 1e-6, 1e-9
# FK: Newton until every leg-length error |f_i| / (2 L_AT) is at most this, m (parapose's default).
FK_TOLERANCE_M = 1e-14
FK_MAX_ITERATIONS = 50


# ---------------------------------------------------------------------------------------------
# The closed loop in NumPy and SciPy.


@dataclass(frozen=True)
class Motors:
    """Six nonlinear motors (eq. 3.21-3.22): rows of ``k`` are ``K1 ... K8`` per actuator."""

    k: NDArray[np.float64]  # (6, 8)
    sign_epsilon: float  # rad/s

    def derivative(self, y: NDArray[np.float64], voltage: NDArray[np.float64]) -> NDArray[np.float64]:
        """``dy/dt`` of the stacked state ``y = (theta (6), omega (6), i (6))`` under ``voltage`` (6,) V."""
        k1, k2, k3, k4, k5, k6, k7, k8 = self.k.T
        omega, current = y[6:12], y[12:18]
        sign = np.tanh(omega / self.sign_epsilon)
        omega_dot = -k1 * omega - (k2 + k3 * np.exp(-k4 * np.abs(omega))) * sign + k5 * current
        current_dot = k6 * voltage - k7 * omega - k8 * current
        return np.concatenate([omega, omega_dot, current_dot])


def step_solve_ivp(
    motors: Motors, y: NDArray[np.float64], voltage: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The motors over one sample with the voltage held: ``solve_ivp`` (RK45)."""
    solution = solve_ivp(
        lambda _t, state: motors.derivative(state, voltage),
        (0.0, DT_S),
        y,
        method="RK45",
        rtol=IVP_RTOL,
        atol=IVP_ATOL,
    )
    return solution.y[:, -1]


def step_rk4(motors: Motors, y: NDArray[np.float64], voltage: NDArray[np.float64]) -> NDArray[np.float64]:
    """The motors over one sample with the voltage held: one classical RK4 step (parapose's)."""
    h = DT_S
    k1 = motors.derivative(y, voltage)
    k2 = motors.derivative(y + 0.5 * h * k1, voltage)
    k3 = motors.derivative(y + 0.5 * h * k2, voltage)
    k4 = motors.derivative(y + h * k3, voltage)
    return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def fk_newton(
    geometry: ref.Geometry, theta: NDArray[np.float64], guess: NDArray[np.float64]
) -> tuple[NDArray[np.float64], int]:
    """FK by Newton's method on the closure equations: ``(pose (6,), iterations)``."""
    tips = ref.crank_tips(geometry, theta)[0]
    pose = np.array(guess, dtype=np.float64)
    two_l = 2.0 * geometry.l_at
    for iteration in range(FK_MAX_ITERATIONS + 1):
        residual = ref.closure_residual(geometry, pose, tips)
        if np.max(np.abs(residual) / two_l) <= FK_TOLERANCE_M:
            return pose, iteration
        pose = pose - np.linalg.solve(ref.closure_jacobian(geometry, pose, tips), residual)
    raise RuntimeError(f"FK did not converge for theta = {theta}")


def simulate_numpy(
    geometry: ref.Geometry,
    setpoints: NDArray[np.float64],
    motors: Motors,
    servo: tuple[float, float, float, float],
    integrate: Callable[[Motors, NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]],
) -> dict[str, Any]:
    """One run of the closed loop (parapose's sample order, see ``Simulation`` in simulator.rs)."""
    samples = setpoints.shape[0]
    servo_kp, servo_kd, voltage_limit, servo_tau = servo
    servo_pole = math.exp(-DT_S / servo_tau)
    pid_pole = math.exp(-DT_S / PID_FILTER_S)
    feedforward = ref.ik(geometry, setpoints)[0]  # (N + 1, 6), computed once
    y = np.concatenate([feedforward[0], np.zeros(12)])  # at rest at theta_ff(0)
    pose, _ = fk_newton(geometry, y[:6], setpoints[0])
    pose_true = np.empty_like(setpoints)
    fk_iterations = 0
    integral = derivative = previous_error = np.zeros(6)
    servo_rate = servo_previous = np.zeros(6)
    for k in range(samples):
        # The controller's measurement: the model's IK of the (ideal) pose estimate; it also
        # verifies the FK (the same angles within 1e-9 rad).
        measurement = ref.ik(geometry, pose[None, :])[0][0]
        if k > 0 and not np.all(np.abs(measurement - y[:6]) <= 1e-9):
            raise RuntimeError(f"FK verification failed at sample {k}")
        error = feedforward[k] - measurement
        if k == 0:  # bumpless start: C_0 = 0
            integral, derivative, previous_error = -PID_KP * error, np.zeros(6), error
            correction = np.zeros(6)
        else:
            derivative = pid_pole * derivative + (1.0 - pid_pole) * (error - previous_error) / DT_S
            correction = PID_KP * error + integral + PID_KD * derivative
            integral = integral + PID_KI * error * DT_S
            previous_error = error
        joint_setpoints = feedforward[k] + correction
        pose_true[k] = pose
        if k == samples - 1:
            break
        # The PD servo on the potentiometer (ideal: the true angle), then the motors.
        servo_error = joint_setpoints - y[:6]
        if k > 0:
            servo_rate = servo_pole * servo_rate + (1.0 - servo_pole) * (servo_error - servo_previous) / DT_S
        servo_previous = servo_error
        voltage = np.clip(servo_kp * servo_error + servo_kd * servo_rate, -voltage_limit, voltage_limit)
        y = integrate(motors, y, voltage)
        pose, iterations = fk_newton(geometry, y[:6], pose)
        fk_iterations = max(fk_iterations, iterations)
    return {"pose_true": pose_true, "max_fk_iterations": fk_iterations}


# ---------------------------------------------------------------------------------------------
# The benchmark.


def parapose_run(
    plant: Any,
    setpoints: NDArray[np.float64],
    record: bool,
    controller: str | dict[str, Any] = "thesis-ga-pid",
) -> dict[str, Any]:
    return _core.simulate(
        plant, setpoints, DT_S, model=plant, controller=controller, actuators=ACTUATORS, record=record
    )


def sample_times(duration_s: float) -> NDArray[np.float64]:
    """``t_k = k dt`` for ``k = 0 ... N``, s."""
    return np.arange(round(duration_s / DT_S) + 1, dtype=np.float64) * DT_S


def batch_variants() -> list[dict[str, Any]]:
    variants = []
    for i in range(BATCH_RUNS):
        f = 0.8 + 0.4 * i / (BATCH_RUNS - 1)
        gains = {"kind": "pid", "kp": PID_KP * f, "ki": PID_KI / f, "kd": PID_KD * f}
        variants.append({"controller": gains})
    return variants


def run_batch(plant: Any, setpoints: NDArray[np.float64], repeats: int) -> dict[str, Any]:
    """Median time of ``simulate_batch`` over the 64 variants, on this process's rayon pool."""
    variants = batch_variants()

    def batch() -> dict[str, Any]:
        return _core.simulate_batch(
            plant, setpoints, variants, DT_S, model=plant, controller="thesis-ga-pid", actuators=ACTUATORS
        )

    completed = int((batch()["status_code"] == 0).sum())
    median, _ = median_seconds(batch, repeats)
    threads = os.environ.get("RAYON_NUM_THREADS") or str(os.cpu_count())
    return {"seconds": median, "completed": completed, "threads": threads}


def batch_in_child(repeats: int, threads: int) -> dict[str, Any]:
    """:func:`run_batch` in a child process whose rayon pool has ``threads`` threads."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    command = [sys.executable, __file__, "--batch-worker", str(repeats)]
    output = subprocess.run(command, env=env, check=True, capture_output=True, text=True).stdout
    return dict(json.loads(output.strip().splitlines()[-1]))


ESTIMATOR_SCENARIOS = ("thesis-experiment", "thesis-linear-noise-disturbance")


def estimator_cost(repeats: int) -> list[dict[str, Any]]:
    """Per scenario: median seconds per run of the cascade with and without the offset's slopes."""
    rows = []
    for scenario in ESTIMATOR_SCENARIOS:
        seconds = {}
        for label, estimator in (("slopes", {}), ("constant", {"slope_memory_s": 0.0})):
            cascade = ControllerConfig("parapose-cascade", "parapose-cascade", "preset", estimator)

            def run(scenario: str = scenario, cascade: ControllerConfig = cascade) -> None:
                simulate(scenario, cascade, record=False)

            seconds[label] = median_seconds(run, repeats)[0]
        rows.append(
            {
                "scenario": scenario,
                "slopes_s": seconds["slopes"],
                "constant_offset_s": seconds["constant"],
                "ratio": seconds["slopes"] / seconds["constant"],
            }
        )
    return rows


def presets_through_python(repeats: int) -> list[dict[str, Any]]:
    """Per controller preset: one 10 s ``thesis-nonlinear`` run through ``parapose.simulate`` (the
    scenario parsed and its trajectory checked once, cached; the metrics computed), median s, and
    its real-time factor."""
    rows = []
    for controller in _core.CONTROLLER_PRESET_NAMES:

        def run(controller: str = controller) -> None:
            simulate("thesis-nonlinear", controller, record=False)

        seconds = median_seconds(run, repeats)[0]
        rows.append({"controller": controller, "seconds": seconds, "real_time_factor": DURATION_S / seconds})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter NumPy runs and fewer repeats")
    parser.add_argument(
        "--duration", type=float, default=None, help="simulated seconds of the NumPy loops (default 2)"
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results as JSON")
    parser.add_argument("--batch-worker", type=int, metavar="REPEATS", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.batch_worker:
        plant = _core.RobotModel.builtin_thesis()
        setpoints = _core.thesis_trajectory(TRAJECTORY, sample_times(DURATION_S))
        print(json.dumps(run_batch(plant, setpoints, args.batch_worker)))
        return 0
    numpy_duration = args.duration if args.duration is not None else (0.5 if args.quick else 2.0)
    repeats = 5 if args.quick else 15
    batch_repeats = 3 if args.quick else 5
    numpy_repeats = 1 if args.quick else 3

    info = print_machine("parapose closed-loop simulation benchmark", args.quick, scipy=True)
    print(f"scenario: {TRAJECTORY}, thesis-ga-pid, actuators {ACTUATORS}, dt {DT_S * 1e3:g} ms")
    print("Figures are medians of repeated runs (after a warm-up) of wall time; machine noise applies.\n")

    plant = _core.RobotModel.builtin_thesis()
    setpoints = _core.thesis_trajectory(TRAJECTORY, sample_times(DURATION_S))

    # 1. parapose, one 10 s run on the calling thread.
    summary = parapose_run(plant, setpoints, record=False)
    assert summary["status"] == "completed", summary["message"]
    single = median_seconds(lambda: parapose_run(plant, setpoints, record=False), repeats)
    rtf = DURATION_S / single[0]
    verdict = "MET" if rtf >= TARGET_REAL_TIME_FACTOR else "NOT MET"
    print(
        f"parapose  one {DURATION_S:g} s run: {single[0] * 1e3:.2f} ms (min {single[1] * 1e3:.2f} ms), "
        f"{rtf:.0f}x real time (target >= {TARGET_REAL_TIME_FACTOR:g}x: {verdict})"
    )

    # 2. The NumPy loops, against parapose's recorded trajectory of the same duration.
    n = round(numpy_duration / DT_S) + 1
    short = np.ascontiguousarray(setpoints[:n])
    reference = parapose_run(plant, short, record=True)["signals"]["pose_true"]
    defaults = _core.actuator_defaults()
    motors = Motors(
        _core.motor_spread_six(
            "nonlinear",
            defaults["nonlinear"],
            defaults["sign_epsilon"],
            ACTUATORS["spread"],
            ACTUATORS["seed"],
        ),
        defaults["sign_epsilon"],
    )
    geometry = ref.Geometry.thesis()
    rows = []
    for name, integrate in (("solve_ivp RK45", step_solve_ivp), ("fixed-step RK4", step_rk4)):
        result: dict[str, Any] = {}

        def run(
            integrate: Callable[..., NDArray[np.float64]] = integrate, out: dict[str, Any] = result
        ) -> None:
            out.update(simulate_numpy(geometry, short, motors, defaults["servo"], integrate))

        start = time.perf_counter()
        run()
        timings = [time.perf_counter() - start]
        for _ in range(numpy_repeats - 1):
            start = time.perf_counter()
            run()
            timings.append(time.perf_counter() - start)
        per_second = statistics.median(timings) / numpy_duration
        difference = np.abs(result["pose_true"] - reference)
        rows.append(
            {
                "loop": f"NumPy + {name}",
                "seconds_per_simulated_second": per_second,
                "ratio_to_parapose": per_second / (single[0] / DURATION_S),
                "max_position_difference_m": float(difference[:, :3].max()),
                "max_angle_difference_rad": float(difference[:, 3:].max()),
                "max_fk_iterations": result["max_fk_iterations"],
            }
        )
    print(
        f"NumPy loops over {numpy_duration:g} s simulated (median of {numpy_repeats}), per simulated second "
        f"(parapose: {single[0] / DURATION_S * 1e3:.3f} ms):"
    )
    for row in rows:
        print(
            f"  {row['loop']:<26} {row['seconds_per_simulated_second']:8.3f} s  = "
            f"{row['ratio_to_parapose']:7.0f}x parapose's time; max |pose - parapose's| "
            f"{row['max_position_difference_m']:.1e} m, {row['max_angle_difference_rad']:.1e} rad "
            f"(FK iterations <= {row['max_fk_iterations']})"
        )

    # 3. Batch of 64 parameter sets: rayon's pool against one call after the other, and against the
    # same batch on one thread (a child process with RAYON_NUM_THREADS=1: the pool is per process).
    batch = run_batch(plant, setpoints, batch_repeats)
    single_thread = batch_in_child(batch_repeats, threads=1)

    def sequential() -> None:
        for variant in batch_variants():
            parapose_run(plant, setpoints, record=False, controller=variant["controller"])

    t_sequential = median_seconds(sequential, batch_repeats)
    speedup = single_thread["seconds"] / batch["seconds"]
    verdict = "MET" if speedup >= TARGET_BATCH_SPEEDUP else "NOT MET"
    print(
        f"batch of {BATCH_RUNS} ({batch['completed']} complete the 10 s): simulate_batch "
        f"{batch['seconds'] * 1e3:.0f} ms on {batch['threads']} threads, "
        f"{single_thread['seconds'] * 1e3:.0f} ms on 1 thread: speed-up {speedup:.2f}x "
        f"(target >= {TARGET_BATCH_SPEEDUP:g}x: {verdict}); "
        f"{BATCH_RUNS} simulate calls one after the other {t_sequential[0] * 1e3:.0f} ms "
        f"({t_sequential[0] / batch['seconds']:.2f}x the batch)"
    )

    # 4. Every controller preset through parapose.simulate (Python included).
    preset_rows = presets_through_python(repeats)
    print(f"parapose.simulate('thesis-nonlinear', preset), one {DURATION_S:g} s run (target >= "
          f"{TARGET_REAL_TIME_FACTOR:g}x real time for every preset):")  # fmt: skip
    for row in preset_rows:
        verdict = "MET" if row["real_time_factor"] >= TARGET_REAL_TIME_FACTOR else "NOT MET"
        factor = row["real_time_factor"]
        print(f"  {row['controller']:<18} {row['seconds'] * 1e3:7.1f} ms, {factor:5.0f}x ({verdict})")

    # 5. The cascade's estimator: the offset's slopes against the constant offset.
    estimator_rows = estimator_cost(repeats)
    print("parapose-cascade per run, offset with slopes / constant offset (slope_memory_s = 0):")
    for row in estimator_rows:
        print(
            f"  {row['scenario']:<32} {row['slopes_s'] * 1e3:7.1f} ms / "
            f"{row['constant_offset_s'] * 1e3:7.1f} ms = {row['ratio']:.2f}x"
        )
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "machine": info,
                    "scenario": {
                        "trajectory": TRAJECTORY,
                        "controller": "thesis-ga-pid",
                        "actuators": ACTUATORS,
                    },
                    "parapose": {
                        "seconds_per_run": single[0],
                        "seconds_per_run_min": single[1],
                        "duration_s": DURATION_S,
                        "real_time_factor": rtf,
                    },
                    "numpy": {"duration_s": numpy_duration, "rows": rows},
                    "batch": {
                        "runs": BATCH_RUNS,
                        "completed": batch["completed"],
                        "batch_s": batch["seconds"],
                        "batch_threads": batch["threads"],
                        "batch_one_thread_s": single_thread["seconds"],
                        "speedup": speedup,
                        "sequential_calls_s": t_sequential[0],
                    },
                    "estimator": estimator_rows,
                    "presets_through_python": preset_rows,
                },
                indent=2,
            )
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
