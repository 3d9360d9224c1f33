"""Side-by-side kinematics benchmark: parapose against the NumPy/SciPy code a Python user would write.

Run ``python benches/bench_kinematics.py [--quick] [--json PATH]``. Everything runs in one process on
the same poses:

1. IK of 10^5 poses of the thesis workspace: ``Robot.ik`` against the vectorised NumPy IK of
   ``tests/reference_closure.py``.
   The same for the 6-UPS ``StewartRobot.ik`` against a vectorised NumPy strut IK with the stroke
   and cone checks.
2. FK along a 1 kHz thesis trajectory, each solve warm-started from the previous pose:
   ``Robot.fk(theta, guess=previous)`` in a Python loop, and ``Robot.fk(theta_batch)`` (one call),
   against ``scipy.optimize.root(method="hybr")`` on the reference closure equations.
3. FK cold from home over seeded random workspace poses (``Robot.fk_details(chained=False)``):
   convergence and iterations, with SciPy's cold-start convergence beside it.
4. One call per pose: ``Robot.ik(pose)``, ``Robot.fk(theta)``, ``Robot.jacobian(pose)`` against the
   NumPy reference called on one pose, with the checked batch path that the per-call fast path
   short-cuts beside them (``Robot._ik_batch`` and siblings).

Beside the IK and per-call figures it prints the physical limit estimated for this machine: the
batch IK's double-precision operations per pose (counted in ``kinematics/simd_ik.rs``) over the
vector rate (lanes x 2 operations per cycle x clock x usable cores), and for one call the cost of the
cheapest ``_core`` call (the binding's floor) plus one block of the kernel.

Figures are medians over repeats; machine noise applies. This is not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import parapose
import reference_closure as ref
from benchutil import clock_hz, median_seconds, print_machine
from parapose import _core  # noqa: PLC2701 - the extension itself
from parapose._arrays import as_rows  # noqa: PLC2701 - a part of the checked path, timed alone

# Targets the project states (README/brief); printed beside the measurements, never adjusted.
TARGET_IK_RATIO = 20.0
# One Robot.ik / fk / jacobian call from Python, s (issue 19).
TARGET_CALL_S = 2e-6
# Double-precision operations of the batch IK per pose, counted in kinematics/simd_ik.rs and
# simd_math.rs: 3 sin_cos (~55 each: reduction 20, two kernels 30, quadrant selects 5), the rotation
# (20), and per leg the joint (18), P, Q, K, rho (20), the branch and phi (14), atan2 (~45:
# division, reduction selects, degree-11 polynomial, quadrant) and status and margin (8): ~ 170 +
# 6 x 105 ~ 800, of which 12 are divisions or square roots.
IK_OPERATIONS_PER_POSE = 800
# The 6-UPS batch IK (kinematics/simd_ups.rs): the rotation as above (~185), and per leg the strut
# (18), its length and inverse (7, one sqrt and one division), the joint (1), the base cone cosine
# (6), R nu and the platform cone cosine (21) and the status selects (8): ~ 185 + 6 x 60 ~ 550.
# At AVX-512 it runs the AVX2 kernel (4 lanes).
UPS_IK_OPERATIONS_PER_POSE = 550
LANES_OF_LEVEL = {"avx512": 8, "avx2": 4, "baseline": 2}
TARGET_FK_RATIO = 300.0

HOME_Z_M = 0.1185
BOX_LO = np.array([-0.025, -0.025, HOME_Z_M - 0.015, -0.06, -0.06, -0.06])
BOX_HI = np.array([0.025, 0.025, HOME_Z_M + 0.015, 0.06, 0.06, 0.06])


def workspace_poses(robot: parapose.Robot, count: int, seed: int) -> np.ndarray:
    """``count`` seeded uniform poses of the thesis workspace box that the robot can reach."""
    rng = np.random.default_rng(seed)
    out = np.empty((0, 6))
    while out.shape[0] < count:
        candidates = rng.uniform(BOX_LO, BOX_HI, (count, 6))
        out = np.vstack([out, candidates[robot.ik_details(candidates).ok]])
    return out[:count]


def result_row(
    section: str,
    what: str,
    timing: tuple[float, float],
    items: int,
    baseline_per_item: float,
    target: float | None = None,
    note: str = "",
) -> dict[str, Any]:
    """One table row: per-item median (and min) time and the ratio baseline / this (medians)."""
    median, fastest = timing
    return {
        "section": section,
        "what": what,
        "seconds_per_item": median / items,
        "seconds_per_item_min": fastest / items,
        "ratio": baseline_per_item / (median / items),
        "target": target,
        "note": note,
    }


def bench_ik(robot: parapose.Robot, geometry: ref.Geometry, count: int, repeats: int) -> list[dict[str, Any]]:
    poses = workspace_poses(robot, count, seed=1)
    agreement = float(np.abs(robot.ik(poses) - ref.ik(geometry, poses)[0]).max())
    t_numpy = median_seconds(lambda: ref.ik(geometry, poses), repeats)
    t_mine = median_seconds(lambda: robot.ik(poses), repeats)
    # The core parallelises batches of >= 4096 poses; calls of 4000 stay on the calling thread.
    chunks = [np.ascontiguousarray(poses[i : i + 4000]) for i in range(0, count, 4000)]
    t_single = median_seconds(lambda: [robot.ik(chunk) for chunk in chunks], repeats)
    t_checked = median_seconds(lambda: robot._ik_batch(poses, True), repeats)
    base = t_numpy[0] / count
    note = f"max |parapose - NumPy| = {agreement:.1e} rad"
    limit_s, how = ik_limit_s_per_pose()
    limit_note = f"{how} = {limit_s * 1e9:.1f} ns; this row is {t_mine[0] / count / limit_s:.1f}x the limit"
    return [
        result_row(
            "IK", f"parapose Robot.ik, one call of {count} poses", t_mine, count, base, TARGET_IK_RATIO, note
        ),
        result_row(
            "IK",
            "physical limit (estimated, see note)",
            (limit_s * count, limit_s * count),
            count,
            base,
            None,
            limit_note,
        ),
        result_row("IK", "parapose Robot.ik, calls of 4000 poses (one thread)", t_single, count, base),
        result_row("IK", "parapose Robot.ik through the checked batch path", t_checked, count, base),
        result_row("IK", "NumPy vectorised IK, reference_closure.ik (baseline)", t_numpy, count, base),
    ]


def numpy_ups_ik(model: Any, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The vectorised NumPy 6-UPS IK a user would write: strut readings ``|p + R a - B| + o`` (m) and
    whether every strut is within its stroke and both cones (compared as cosines), per pose."""
    a, b = model.platform_joints, model.base_joints
    sa, ca = np.sin(poses[:, 3]), np.cos(poses[:, 3])
    sb, cb = np.sin(poses[:, 4]), np.cos(poses[:, 4])
    sg, cg = np.sin(poses[:, 5]), np.cos(poses[:, 5])
    rotation = np.empty((poses.shape[0], 3, 3))
    rotation[:, 0] = np.stack([cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa], axis=1)
    rotation[:, 1] = np.stack([sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa], axis=1)
    rotation[:, 2] = np.stack([-sb, cb * sa, cb * ca], axis=1)
    struts = poses[:, None, :3] + np.einsum("nij,lj->nli", rotation, a) - b[None]
    length = np.linalg.norm(struts, axis=2)
    joints = length + model.strut_offsets
    strokes = model.strokes
    base_cos = np.einsum("nli,li->nl", struts, model.base_neutral_axes) / length
    platform_axes = np.einsum("nij,lj->nli", rotation, model.platform_neutral_axes)
    platform_cos = np.einsum("nli,nli->nl", struts, platform_axes) / length
    ok = (
        (joints >= strokes[:, 0])
        & (joints <= strokes[:, 1])
        & (base_cos >= np.cos(model.base_cone_limits))
        & (platform_cos >= np.cos(model.platform_cone_limits))
    )
    return joints, ok.all(axis=1)


def bench_ups_ik(count: int, repeats: int) -> list[dict[str, Any]]:
    """IK of ``count`` 6-UPS workspace poses: ``StewartRobot.ik`` against :func:`numpy_ups_ik`."""
    robot = parapose.StewartRobot.preset("linuxcnc-hexapod")
    model = robot._model
    rng = np.random.default_rng(3)
    home = robot.home
    box = np.array([0.1, 0.1, 0.06, 0.1, 0.1, 0.1])
    poses = home + rng.uniform(-box, box, (count * 2, 6))
    poses = np.ascontiguousarray(poses[numpy_ups_ik(model, poses)[1]][:count])
    agreement = float(np.abs(robot.ik(poses) - numpy_ups_ik(model, poses)[0]).max())
    t_numpy = median_seconds(lambda: numpy_ups_ik(model, poses), repeats)
    t_mine = median_seconds(lambda: robot.ik(poses), repeats)
    t_core = median_seconds(lambda: model.ik(poses), repeats)
    base = t_numpy[0] / count
    note = f"max |parapose - NumPy| = {agreement:.1e} m"
    limit_s, how = ik_limit_s_per_pose(UPS_IK_OPERATIONS_PER_POSE, max_lanes=4)
    limit_note = f"{how} = {limit_s * 1e9:.1f} ns; this row is {t_mine[0] / count / limit_s:.1f}x the limit"
    limit = (limit_s * count, limit_s * count)
    return [
        result_row(
            "UPS IK", f"parapose StewartRobot.ik, one call of {count} poses", t_mine, count, base, None, note
        ),
        result_row("UPS IK", "physical limit (estimated, see note)", limit, count, base, None, limit_note),
        result_row("UPS IK", "parapose _core.UpsModel.ik (lanes + cone angles)", t_core, count, base),
        result_row("UPS IK", "NumPy vectorised 6-UPS IK with the checks (baseline)", t_numpy, count, base),
    ]


def ik_limit_s_per_pose(operations: int = IK_OPERATIONS_PER_POSE, max_lanes: int = 8) -> tuple[float, str]:
    """The batch IK's compute floor per pose on this machine, s, and how it was estimated:
    ``operations`` a pose at the detected level's lanes (at most ``max_lanes``)."""
    level = _core.RobotModel.simd_level()
    lanes = min(LANES_OF_LEVEL.get(level, 1), max_lanes)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    rate = lanes * 2 * clock_hz() * cores
    how = (
        f"limit ~{operations} flop/pose / ({lanes} lanes ({level}) x 2/cycle x "
        f"{clock_hz() / 1e9:.2f} GHz x {cores} cores)"
    )
    return operations / rate, how


def bench_per_call(robot: parapose.Robot, geometry: ref.Geometry, repeats: int) -> list[dict[str, Any]]:
    pose = HOME_Z_M * np.array([0, 0, 1, 0, 0, 0]) + np.array([0.004, -0.003, 0.002, 0.02, -0.01, 0.03])
    theta = robot.ik(pose)
    model = robot._model  # the binding's floor: its cheapest call
    calls = 2000

    def per_call(work: Callable[[], Any]) -> tuple[float, float]:
        def run() -> None:
            for _ in range(calls):
                work()

        return median_seconds(run, repeats)

    floor = per_call(lambda: model.platform_radius)[0] / calls
    # Where the checked path's time goes: its coercion, its core call, its status checks.
    rows_in = pose.reshape(1, 6)
    _, _, status = model.ik(rows_in)
    ok = (status == 0).all(axis=1)
    breakdown = [
        ("checked ik, part: as_rows(pose) (coercion, range check)", lambda: as_rows(pose, 6, "poses")),
        ("checked ik, part: _core ik of a (1, 6) batch, three arrays out", lambda: model.ik(rows_in)),
        (
            "checked ik, part: status check (status == 0).all(axis=1)",
            lambda: (status == 0).all(axis=1),
        ),
        ("checked ik, part: ok.all()", lambda: ok.all()),
        ("fast ik, part: _core ik_strict(pose) alone", lambda: model.ik_strict(pose, 1e6)),
    ]
    figures = [
        ("ik", lambda: robot.ik(pose), lambda: robot._ik_batch(pose, True), lambda: ref.ik(geometry, pose)),
        ("fk", lambda: robot.fk(theta), lambda: robot._fk_batch(theta, None, True), None),
        (
            "jacobian",
            lambda: robot.jacobian(pose),
            lambda: robot._jacobian_checked(pose),
            lambda: ref.closure_jacobian(geometry, pose, ref.crank_tips(geometry, theta)[0]),
        ),
    ]
    rows = []
    for name, fast, checked, numpy_call in figures:
        t_fast = per_call(fast)
        t_checked = per_call(checked)
        base = t_checked[0] / calls
        met = "MET" if t_fast[0] / calls <= TARGET_CALL_S else "NOT MET"
        note = f"target <= {TARGET_CALL_S * 1e6:g} us: {met}"
        rows.append(
            result_row(
                "per call", f"parapose Robot.{name}(one pose), fast path", t_fast, calls, base, None, note
            )
        )
        rows.append(
            result_row(
                "per call", f"parapose Robot.{name}, checked batch path (baseline)", t_checked, calls, base
            )
        )
        if numpy_call is not None:
            what = (
                "NumPy reference IK of one pose" if name == "ik" else "NumPy reference closure Jacobian J_x"
            )
            rows.append(result_row("per call", what, per_call(numpy_call), calls, base))
    ik_checked = rows[1]["seconds_per_item"]  # the ratios of the parts: against the whole checked ik
    for what, work in breakdown:
        rows.append(result_row("per call", what, per_call(work), calls, ik_checked))
    limit = f"limit: a _core call {floor * 1e6:.2f} us + the kernel's block (see IK limit)"
    rows.append(
        result_row(
            "per call", "parapose._core getter (the binding's floor)", (floor, floor), 1, base, None, limit
        )
    )
    return rows


def bench_fk_trajectory(
    robot: parapose.Robot, geometry: ref.Geometry, count: int, repeats: int, scipy_repeats: int
) -> list[dict[str, Any]]:
    poses = parapose.thesis_trajectory("thesis-fk").poses[:count]
    theta = robot.ik(poses)
    home = robot.home
    model = _core.RobotModel.builtin_thesis()

    def loop_public() -> np.ndarray:
        previous = home
        out = np.empty_like(theta)
        for i, angles in enumerate(theta):
            previous = out[i] = robot.fk(angles, guess=previous)
        return out

    def loop_core() -> np.ndarray:
        previous = home
        out = np.empty_like(theta)
        for i in range(theta.shape[0]):
            previous = out[i] = model.fk(theta[i : i + 1], previous)[0][0]
        return out

    def scipy_loop(analytic: bool, xtol: float) -> Callable[[], np.ndarray]:
        def run() -> np.ndarray:
            previous = home
            out = np.empty_like(theta)
            for i, angles in enumerate(theta):
                previous = out[i] = ref.fk_scipy(
                    geometry, angles, previous, analytic_jacobian=analytic, xtol=xtol
                )[0]
            return out

        return run

    # What a Python user writes first: root(f, x0, method="hybr"), scipy's finite-difference
    # Jacobian and default xtol. The analytic-Jacobian variant is tighter but slower here.
    scipy_plain = scipy_loop(False, 1.49012e-08)
    scipy_analytic = scipy_loop(True, 1e-12)

    def error(work: Callable[[], np.ndarray]) -> str:
        return f"max err {np.abs(work() - poses).max():.1e}"

    notes = {
        "loop": error(loop_public),
        "batch": error(lambda: robot.fk(theta)),
        "core": error(loop_core),
        "plain": error(scipy_plain),
        "analytic": error(scipy_analytic),
    }
    n = theta.shape[0]
    t_plain = median_seconds(scipy_plain, scipy_repeats)
    t_analytic = median_seconds(scipy_analytic, scipy_repeats)
    t_loop = median_seconds(loop_public, repeats)
    t_core = median_seconds(loop_core, repeats)
    t_batch = median_seconds(lambda: robot.fk(theta), repeats)
    base = t_plain[0] / n
    section = "FK traj"
    return [
        result_row(
            section,
            "parapose Robot.fk(theta, guess=previous), Python loop",
            t_loop,
            n,
            base,
            TARGET_FK_RATIO,
            notes["loop"],
        ),
        result_row(
            section,
            f"parapose Robot.fk(theta_batch), one call of {n}",
            t_batch,
            n,
            base,
            TARGET_FK_RATIO,
            notes["batch"],
        ),
        result_row(
            section,
            "parapose._core RobotModel.fk loop (private; diagnostic)",
            t_core,
            n,
            base,
            None,
            notes["core"],
        ),
        result_row(
            section,
            "scipy root hybr, FD Jacobian, default xtol (baseline)",
            t_plain,
            n,
            base,
            None,
            notes["plain"],
        ),
        result_row(
            section,
            "scipy root hybr, analytic Jacobian, xtol 1e-12",
            t_analytic,
            n,
            base,
            None,
            notes["analytic"],
        ),
    ]


def bench_fk_cold(
    robot: parapose.Robot, geometry: ref.Geometry, count: int, scipy_count: int, repeats: int
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    targets = workspace_poses(robot, count, seed=2)
    theta = robot.ik(targets)
    result = robot.fk_details(theta, chained=False)
    t_cold = median_seconds(lambda: robot.fk_details(theta, chained=False), repeats)
    converged = result.ok
    correct = converged & (np.abs(result.poses - targets).max(axis=1) <= 1e-9)
    iterations = result.iterations[converged]
    statuses = {
        name: int((result.status == code).sum())
        for code, name in enumerate(parapose.robot.results.FK_STATUS_NAMES)
    }

    scipy_ok = 0
    scipy_correct = 0
    nfev = []
    start = time.perf_counter()
    for i in range(scipy_count):
        pose, success, evaluations = ref.fk_scipy(
            geometry, theta[i], robot.home, analytic_jacobian=False, xtol=1.49012e-08
        )
        scipy_ok += success
        scipy_correct += success and np.abs(pose - targets[i]).max() <= 1e-9
        nfev.append(evaluations)
    elapsed = time.perf_counter() - start
    summary = {
        "poses": count,
        "converged_percent": 100.0 * converged.mean(),
        "correct_pose_percent": 100.0 * correct.mean(),
        "median_iterations": float(np.median(iterations)) if iterations.size else None,
        "max_iterations": int(iterations.max()) if iterations.size else None,
        "status_counts": statuses,
        "scipy_poses": scipy_count,
        "scipy_success_percent": 100.0 * scipy_ok / scipy_count,
        "scipy_correct_percent": 100.0 * scipy_correct / scipy_count,
        "scipy_median_nfev": float(np.median(nfev)),
    }
    base = elapsed / scipy_count
    mine_note = (
        f"{summary['converged_percent']:.2f}% converged, {summary['correct_pose_percent']:.2f}% right pose, "
        f"median {summary['median_iterations']:.0f} it (max {summary['max_iterations']})"
    )
    scipy_note = (
        f"{summary['scipy_success_percent']:.2f}% success, "
        f"{summary['scipy_correct_percent']:.2f}% right pose, median nfev {summary['scipy_median_nfev']:.0f}"
    )
    rows = [
        result_row(
            "FK cold",
            f"parapose fk_details(chained=False), {count} poses",
            t_cold,
            count,
            base,
            None,
            mine_note,
        ),
        result_row(
            "FK cold",
            f"scipy root hybr FD J from home, {scipy_count} poses (1 run)",
            (elapsed, elapsed),
            scipy_count,
            base,
            None,
            scipy_note,
        ),
    ]
    return rows, summary


def format_time(seconds: float) -> str:
    if seconds >= 1e-3:
        return f"{seconds * 1e3:8.3f} ms"
    if seconds >= 1e-6:
        return f"{seconds * 1e6:8.3f} us"
    return f"{seconds * 1e9:8.1f} ns"


def print_table(rows: list[dict[str, Any]]) -> None:
    header = f"{'section':<8} {'what':<62} {'per item':>11} {'ratio':>9} {'target':>8}  note"
    print(header)
    print("-" * len(header))
    for row in rows:
        target = row.get("target")
        target_text = "" if target is None else f">={target:g}x"
        verdict = "" if target is None else ("  MET" if row["ratio"] >= target else "  NOT MET")
        print(
            f"{row['section']:<8} {row['what']:<62} {format_time(row['seconds_per_item']):>11} "
            f"{row['ratio']:>8.1f}x {target_text:>8}{verdict}  {row.get('note', '')}"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer poses and repeats (a smoke run)")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results as JSON")
    args = parser.parse_args(argv)

    if args.quick:
        settings = {
            "ik_poses": 100_000,
            "fk_trajectory_samples": 1_001,
            "fk_cold_poses": 2_000,
            "scipy_cold_poses": 200,
            "repeats": 5,
            "scipy_repeats": 5,
        }
    else:
        settings = {
            "ik_poses": 100_000,
            "fk_trajectory_samples": 10_001,
            "fk_cold_poses": 10_000,
            "scipy_cold_poses": 1_000,
            "repeats": 7,
            "scipy_repeats": 5,
        }

    robot = parapose.Robot.preset("thesis")
    geometry = ref.Geometry.thesis()
    info = print_machine("parapose kinematics benchmark", args.quick, cpu=True, scipy=True)
    print(f"settings: {settings}")
    print("Figures are medians of repeated runs (after a warm-up) of wall time; machine noise applies.")
    print("'ratio' is the baseline's time over this row's (higher = faster than the baseline).\n")

    rows = bench_ik(robot, geometry, settings["ik_poses"], settings["repeats"])
    rows += bench_ups_ik(settings["ik_poses"], settings["repeats"])
    rows += bench_fk_trajectory(
        robot, geometry, settings["fk_trajectory_samples"], settings["repeats"], settings["scipy_repeats"]
    )
    cold_rows, cold = bench_fk_cold(
        robot, geometry, settings["fk_cold_poses"], settings["scipy_cold_poses"], settings["repeats"]
    )
    rows += cold_rows
    rows += bench_per_call(robot, geometry, settings["repeats"])
    print_table(rows)
    print(
        "\nIK baseline: NumPy vectorised IK. FK baseline: scipy.optimize.root(f, x0, method='hybr') on the "
        "reference closure equations (finite-difference Jacobian, default xtol), warm-started from the "
        "previous pose along thesis-fk at 1 kHz; FK cold: the same from the home pose. 'max err' is "
        "against the trajectory's poses (m and rad mixed, max over components)."
    )
    print(f"FK cold start status counts: {cold['status_counts']}")
    if args.json:
        args.json.write_text(
            json.dumps(
                {"machine": info, "settings": settings, "rows": rows, "fk_cold": cold},
                indent=2,
                default=float,
            )
        )
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
