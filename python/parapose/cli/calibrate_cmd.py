"""``parapose calibrate``: plan calibration poses, synthesize measurements, fit the as-built geometry."""

from __future__ import annotations

import argparse
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from parapose.calibrate import (
    LOSSES,
    THESIS_TABLE_5_5_MM,
    CalibrationPlan,
    CalibrationResult,
    PlanLimits,
    Validation,
    calibrate,
    plan_poses,
    read_measurements,
    read_plan_csv,
    synthesize,
    write_measurements_csv,
)
from parapose.calibrate.figures import pose_error_figure, singular_value_figure
from parapose.calibrate.measurements import Measurements
from parapose.calibrate.synthesize import DEFAULT_MRAD_PER_MM, with_zero_offsets
from parapose.calibrate.validation import ROWS_HEADER, PoseErrors
from parapose.errors import CalibrationError
from parapose.robot.kinds import AnyRobot, load_any_robot
from parapose.robot.stewart import StewartRobot
from parapose.sim.plots import save_figure

from .calibrate_emulate_cmd import register_emulate
from .calibrate_report import TableBlock, write_calibration_report
from .common import (
    POSE_HELP,
    Report,
    UsageError,
    add_common_arguments,
    add_pose_option,
    count,
    finite_float,
    format_table,
    output_dir,
    pose_from_cli,
    pose_json,
    pose_text,
    seed,
)

__all__ = ["fit_tables", "register", "run_fit", "run_plan", "run_synthesize"]


def _wrap(text: str) -> str:
    """A help paragraph wrapped at 100 columns (the raw formatter keeps line breaks as written)."""
    return textwrap.fill(text, 100)


_EPILOG = """\
ACTION is one of:
  plan        choose N feasible, well-conditioned calibration poses for the nominal robot
  synthesize  measurements of a known truth robot driven through a plan (tracker noise, frames)
  fit         calibrate from DATA; the default, so 'parapose calibrate DATA ...' is 'fit DATA ...'

The "ruler" model of the thesis (L_AT 165 mm, L_BT 40 mm) is the preset thesis-ruler; the robot the
thesis measured with the C-Track is thesis-as-built. Data format, parameters and method:
docs/calibration.md.

examples:
  parapose calibrate plan --robot thesis-ruler --n 60 --out out/cal/plan.csv
  parapose calibrate plan --robot thesis-ruler --n 30 --seed 2 --out out/cal/validation-plan.csv
  parapose calibrate synthesize --plan out/cal/plan.csv --truth thesis-as-built --noise-mm 0.03 \\
      --zero-offset-max-deg 0.5 --out out/cal/data.csv
  parapose calibrate out/cal/data.csv --robot thesis-ruler --out out/cal/calibrated.toml \\
      --validation out/cal/validation.csv --figures out/cal

Run 'parapose calibrate ACTION --help' for an action's options.
"""


class _AnyWord:
    """The sub-action names as argparse's choices, where every word passes (``fit`` takes the others)."""

    def __init__(self, names: dict[str, Any]) -> None:
        self._names = names

    def __contains__(self, key: object) -> bool:
        return True

    def __iter__(self) -> Any:
        return iter(self._names)


class _FitByDefault(argparse._SubParsersAction):  # type: ignore[type-arg]
    """Sub-actions where an unknown first word is the DATA of ``fit``: ``calibrate DATA`` = ``… fit DATA``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.choices = _AnyWord(self._name_parser_map)  # type: ignore[assignment]

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        if values and values[0] not in self._name_parser_map:
            values = ["fit", *values]
        super().__call__(parser, namespace, values, option_string)


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``calibrate`` (with ``plan``, ``synthesize`` and ``fit``) to the top-level sub-commands."""
    parser = commands.add_parser(
        "calibrate",
        help="geometric calibration from tracker data: plan, synthesize, fit",
        description="Identify the as-built geometry and the tracker frames from (angles, tracker pose) data.",
        epilog=_EPILOG,
    )
    actions = parser.add_subparsers(
        dest="action", metavar="ACTION", action=_FitByDefault, required=True, parser_class=type(parser)
    )
    _register_plan(actions)
    _register_synthesize(actions)
    _register_fit(actions)
    register_emulate(actions)


_Unit = tuple[Callable[[float], float], Callable[[float], float]]
"""An option's unit: (from SI to it, from it to SI)."""
_MM: _Unit = (lambda si_m: si_m * 1e3, lambda mm: mm * 1e-3)
_DEG: _Unit = (lambda rad: float(np.degrees(rad)), lambda deg: float(np.radians(deg)))
_AS_IS: _Unit = (lambda value: value, lambda value: value)

_PLAN_LIMIT_OPTIONS: tuple[tuple[str, str, _Unit, str, str], ...] = (
    ("--xy-mm", "xy_m", _MM, "MM", "box half-width in x, y"),
    ("--z-mm", "z_m", _MM, "MM", "box half-height in z"),
    ("--angle-deg", "angle_rad", _DEG, "DEG", "half-range of alpha, beta, gamma"),
    ("--min-margin", "min_margin", _AS_IS, "M", "smallest leg margin"),
    ("--limit-margin-deg", "limit_margin_rad", _DEG, "DEG", "distance kept from the joint limits"),
    ("--max-condition", "max_condition", _AS_IS, "C", "largest condition"),
)
"""The options of ``calibrate plan`` that set a :class:`PlanLimits` field: (option, field, (SI to the
option's unit, the option's unit to SI), metavar, help); the default is ``PlanLimits()``'s."""


def _register_plan(actions: argparse._SubParsersAction[Any]) -> None:
    defaults = PlanLimits()
    parser = actions.add_parser(
        "plan",
        help="choose calibration poses",
        description=_wrap(
            "Choose N feasible, well-conditioned calibration poses: seeded random candidates in a box "
            "around home, filtered by margin, joint limits and conditioning, then greedy D-optimal "
            "selection on the identification Jacobian. Refuses a degenerate (rank-deficient) plan."
        ),
        epilog=_wrap(
            "The CSV has the poses (x_mm ... gamma_deg) and the nominal robot's angles for them "
            "(theta1_deg ... theta6_deg): drive the robot to the angles and record the tracker."
        ),
    )
    add_common_arguments(parser)
    parser.add_argument("--n", type=count, required=True, metavar="N", help="number of poses")
    parser.add_argument("--out", required=True, metavar="CSV", help="plan file to write")
    parser.add_argument("--seed", type=seed, default=0, metavar="S", help="candidate seed (default 0)")
    parser.add_argument(
        "--candidates", type=count, default=2000, metavar="C", help="random candidates drawn (default 2000)"
    )
    for option, field, (to_option, _), metavar, text in _PLAN_LIMIT_OPTIONS:
        parser.add_argument(
            option, type=finite_float, default=to_option(getattr(defaults, field)), metavar=metavar, help=text
        )
    parser.add_argument("--figures", metavar="DIR", help="write singular_values.png to DIR")
    parser.set_defaults(run=run_plan)


def _register_synthesize(actions: argparse._SubParsersAction[Any]) -> None:
    parser = actions.add_parser(
        "synthesize",
        help="measurements of a known truth robot",
        description=_wrap(
            "Drive a truth robot to a plan's angles (its FK gives the true pose), map it through known "
            "frames and add seeded tracker noise. Writes calibration data with the true poses beside."
        ),
    )
    add_common_arguments(parser, robot=False)
    parser.add_argument("--plan", required=True, metavar="CSV", help="plan file (parapose calibrate plan)")
    parser.add_argument(
        "--truth", required=True, metavar="ROBOT", help="the as-built robot (e.g. thesis-as-built)"
    )
    parser.add_argument("--out", required=True, metavar="CSV", help="data file to write")
    parser.add_argument(
        "--noise-mm", type=finite_float, default=0.0, metavar="S", help="tracker σ on x, y, z, mm"
    )
    parser.add_argument(
        "--noise-mrad",
        type=finite_float,
        metavar="S",
        help="tracker σ on the angles, mrad (default: noise-mm × 0.05/0.03, the C-Track ratio)",
    )
    parser.add_argument(
        "--angle-noise-deg", type=finite_float, default=0.0, metavar="S", help="σ on the recorded angles, deg"
    )
    parser.add_argument(
        "--zero-offset-max-deg",
        type=finite_float,
        default=0.0,
        metavar="D",
        help="add seeded potentiometer zero offsets U(-D, D) deg to the truth's theta0",
    )
    add_pose_option(
        parser,
        "--tracker-pose",
        f"true pose of the base frame in the tracker frame: {POSE_HELP} (default identity)",
    )
    add_pose_option(
        parser,
        "--target-pose",
        "true pose of the tracked target in the platform frame, same units (default identity)",
    )
    parser.add_argument("--seed", type=seed, default=0, metavar="S", help="noise seed (default 0)")
    parser.add_argument(
        "--offset-seed",
        type=seed,
        default=0,
        metavar="S",
        help="zero-offset seed (default 0): keep it to synthesize validation data of the same truth",
    )
    parser.set_defaults(run=run_synthesize)


def _register_fit(actions: argparse._SubParsersAction[Any]) -> None:
    parser = actions.add_parser(
        "fit",
        help="calibrate from DATA (default action)",
        description=_wrap(
            "Fit the per-leg lengths, theta0, joint positions and the two frames to calibration DATA "
            "(robust nonlinear least squares on IK closure residuals), with an identifiability analysis."
        ),
        epilog=_wrap(
            "DATA: CSV with theta1_deg..theta6_deg and x_mm..gamma_deg (tracker pose) per row, or with "
            "--poses a separate pose file. Writes the calibrated robot file (--out) and the frames beside "
            "it (<out stem>.frames.toml). --validation DATA2: before/after pose errors on held-out "
            "measurements, against their true_* poses when present, else the measured ones. Exit code 1 "
            "when the solver does not converge (results still written)."
        ),
    )
    parser.add_argument("data", metavar="DATA", help="calibration data (CSV, or the .mcap log of a run)")
    add_common_arguments(parser)
    parser.add_argument("--out", required=True, metavar="TOML", help="calibrated robot file to write")
    parser.add_argument(
        "--poses", metavar="CSV", help="measured poses in a separate file, rows paired with DATA"
    )
    parser.add_argument("--validation", metavar="DATA2", help="held-out measurements to validate on")
    parser.add_argument(
        "--fix",
        default="",
        metavar="NAMES",
        help="comma-separated parameters to hold at nominal, e.g. a[1].z",
    )
    parser.add_argument("--loss", choices=LOSSES, default="cauchy", help="robust loss (default cauchy)")
    parser.add_argument("--figures", metavar="DIR", help="write residuals.png, singular_values.png to DIR")
    parser.set_defaults(run=run_fit)


# --- plan ----------------------------------------------------------------------------------------------


def _plan_progress(step: int, total: int) -> None:
    if step == total or step % 10 == 0:
        print(f"plan: {step}/{total} poses chosen", file=sys.stderr)


def run_plan(args: argparse.Namespace) -> Report:
    """Choose the poses, write the plan CSV (and the singular-value figure)."""
    robot = load_any_robot(args.robot)
    limits = PlanLimits(
        **{
            field: to_si(getattr(args, option[2:].replace("-", "_")))
            for option, field, (_, to_si), _, _ in _PLAN_LIMIT_OPTIONS
        }
    )
    plan = plan_poses(
        robot, args.n, seed=args.seed, candidates=args.candidates, limits=limits, progress=_plan_progress
    )
    out = plan.write_csv(args.out)
    figures = []
    if args.figures:
        figures.append(
            save_figure(
                singular_value_figure(plan.identifiability), output_dir(args.figures) / "singular_values.png"
            )
        )
    return Report(_plan_data(plan, out, figures), _plan_text(plan, out))


def _plan_data(plan: CalibrationPlan, out: Path, figures: list[Path]) -> dict[str, Any]:
    analysis = plan.identifiability
    return {
        "robot": plan.robot,
        "poses": plan.poses.shape[0],
        "feasible_candidates": plan.candidates,
        "seed": plan.seed,
        "out": out,
        "figures": figures,
        "identifiability": analysis.summary(),
        "joint_unit": "mm" if plan.joint_unit == "m" else "deg",
        "plan": [
            {
                **pose_json(pose),
                **(
                    {"joints_mm": (joints * 1e3).tolist()}
                    if plan.joint_unit == "m"
                    else {"angles_deg": np.degrees(joints).tolist()}
                ),
            }
            for pose, joints in zip(plan.poses, plan.angles, strict=True)
        ],
    }


def _identifiability_rows(analysis: Any) -> list[tuple[str, Any]]:
    values = analysis.singular_values
    weakest = " ".join(f"{c:+.2f}·{name}" for name, c in analysis.weakest)
    return [
        ("estimated parameters", len(analysis.free)),
        ("fixed (unobservable)", ", ".join(analysis.fixed) or "-"),
        ("singular values (scaled)", f"{values[0]:.4g} … {values[-1]:.4g}"),
        ("condition number", round(analysis.condition, 1)),
        ("least determined combination", weakest),
    ]


def _equivalents_table(analysis: Any) -> TableBlock:
    """Each fixed parameter and the combination of estimated ones with the same effect on the data."""
    rows = [
        (name, " ".join(f"{c:+.3f}·{term}" for term, c in terms) or "-")
        for name, terms in analysis.equivalents.items()
    ]
    return (
        "unobservable: each fixed parameter moves the data as this combination does (largest terms):",
        ("fixed parameter", "same effect as (scaled units: mm, or 1 mm / platform radius)"),
        rows,
    )


def _plan_text(plan: CalibrationPlan, out: Path) -> str:
    extreme: tuple[str, Any]
    if plan.joint_unit == "m":
        extreme = ("strut range (mm)", tuple(np.round([plan.angles.min() * 1e3, plan.angles.max() * 1e3], 2)))
    else:
        extreme = ("max |theta| (deg)", round(float(np.degrees(np.abs(plan.angles).max())), 2))
    rows = [
        ("poses", plan.poses.shape[0]),
        ("feasible candidates", plan.candidates),
        ("seed", plan.seed),
        extreme,
        *_identifiability_rows(plan.identifiability),
        ("written", str(out)),
    ]
    summary = format_table(None, rows, title=f"calibration plan for robot '{plan.robot}':")
    title, header, equivalents = _equivalents_table(plan.identifiability)
    return summary + "\n\n" + format_table(header, equivalents, title=title)


# --- synthesize ----------------------------------------------------------------------------------------


def run_synthesize(args: argparse.Namespace) -> Report:
    """Measurements of the truth robot through the plan; write them as calibration data."""
    truth = load_any_robot(args.truth)
    noise_mrad = args.noise_mm * DEFAULT_MRAD_PER_MM if args.noise_mrad is None else args.noise_mrad
    offsets = np.zeros(6)
    if isinstance(truth, StewartRobot) and (args.zero_offset_max_deg > 0 or args.angle_noise_deg > 0):
        raise UsageError(
            f"robot '{truth.name}' has struts (6-UPS): --zero-offset-max-deg and --angle-noise-deg are the "
            "cranks'; its strut offsets are o_i = strut_offset_mm in the truth robot file"
        )
    if not isinstance(truth, StewartRobot) and args.zero_offset_max_deg > 0:
        truth, offsets = with_zero_offsets(truth, args.zero_offset_max_deg, args.offset_seed)
    _, angles = read_plan_csv(args.plan)
    tracker = None if args.tracker_pose is None else pose_from_cli(args.tracker_pose)
    target = None if args.target_pose is None else pose_from_cli(args.target_pose)
    data = synthesize(
        truth,
        angles,
        noise_mm=args.noise_mm,
        noise_mrad=noise_mrad,
        tracker_pose=tracker,
        target_pose=target,
        angle_noise_deg=args.angle_noise_deg,
        seed=args.seed,
        source=args.plan,
    )
    out = write_measurements_csv(args.out, data)
    frames = {
        "tracker_pose": pose_json(np.zeros(6) if tracker is None else tracker),
        "target_pose": pose_json(np.zeros(6) if target is None else target),
    }
    report = {
        "truth": truth.name,
        "plan": args.plan,
        "samples": data.samples,
        "noise_mm": args.noise_mm,
        "noise_mrad": noise_mrad,
        "zero_offsets_deg": np.degrees(offsets).tolist(),
        **frames,
        "out": out,
    }
    rows = [
        ("truth", truth.name),
        ("measurements", data.samples),
        (
            "tracker noise σ",
            f"{args.noise_mm:g} mm, {noise_mrad:g} mrad"
            + (" (the C-Track ratio)" if args.noise_mrad is None else ""),
        ),
        ("zero offsets (deg)", tuple(np.round(np.degrees(offsets), 4))),
        ("tracker frame", pose_text(np.zeros(6) if tracker is None else tracker)),
        ("target frame", pose_text(np.zeros(6) if target is None else target)),
        ("written", str(out)),
    ]
    return Report(
        report, format_table(None, rows, title=f"synthetic calibration data from plan {args.plan}:")
    )


# --- fit -----------------------------------------------------------------------------------------------


def _fit_progress(stage: str, evaluations: int, cost: float) -> None:
    print(f"calibrate: {stage}: iteration {evaluations}, cost {cost:.6g} (mm²)", file=sys.stderr)


def _error_rows(before: PoseErrors, after: PoseErrors) -> list[list[Any]]:
    validation = Validation(before, after, "measured", before.errors.shape[0])
    return validation.rows()


_LEG_HEADERS = {
    False: ("leg", "L_AT (mm)", "L_BT (mm)", "L_z (mm)", "Δtheta0 (deg)", "|Δa| (mm)", "|Δb| (mm)"),
    True: ("leg", "offset o (mm)", "|Δa| (mm)", "|Δb| (mm)", "Δa (mm)", "Δb (mm)"),
}
"""The per-leg table's header of a 6-RSS (False) and a 6-UPS (True) calibration."""


def _leg_rows(result: CalibrationResult) -> list[list[Any]]:
    rows = {row["name"]: row for row in result.parameter_rows()}
    table = []
    for leg in range(1, 7):

        def cell(name: str, leg: int = leg) -> str:
            row = rows[name]
            text = f"{row['calibrated']:.4f}" if name[:6] != "theta0" else f"{row['change']:+.4f}"
            return text + ("" if row["estimated"] else " (fixed)")

        joints = np.array([rows[f"a[{leg}].{axis}"]["change"] for axis in "xyz"])
        bases = np.array([rows[f"b[{leg}].{axis}"]["change"] for axis in "xyz"])
        sizes = [round(float(np.linalg.norm(joints)), 4), round(float(np.linalg.norm(bases)), 4)]
        if result.space.struts:
            table.append([str(leg), cell(f"o[{leg}]"), *sizes, np.round(joints, 4), np.round(bases, 4)])
            continue
        lengths = [cell(f"{name}[{leg}]") for name in ("l_at", "l_bt", "l_z", "theta0")]
        table.append([str(leg), *lengths, *sizes])
    return table


def _check_data_kind(nominal: AnyRobot, data: Measurements) -> None:
    """Refuse joint values of the other kind: strut readings for a crank robot or the reverse."""
    struts = isinstance(nominal, StewartRobot)
    if struts != (data.joint_unit == "m"):
        has, needs = (
            ("q1_mm..q6_mm", "theta1_deg..theta6_deg") if not struts else ("theta1_deg..", "q1_mm..q6_mm")
        )
        raise CalibrationError(
            f"{data.source}: the data has {has} joint columns but robot '{nominal.name}' is a "
            f"{'6-UPS' if struts else '6-RSS'} robot; give its {needs} columns, or the robot the data "
            "were measured on",
            code="unexplained_data",
        )


def run_fit(args: argparse.Namespace) -> Report:
    """Calibrate, write the robot file and the frames, and report identifiability and pose errors."""
    nominal = load_any_robot(args.robot)
    data = read_measurements(args.data, args.poses)
    held_out = None if args.validation is None else read_measurements(args.validation)  # fail early
    for measured in (data,) if held_out is None else (data, held_out):
        _check_data_kind(nominal, measured)
    fix = [name.strip() for name in args.fix.split(",") if name.strip()]
    result = calibrate(
        nominal, data.angles, data.poses, fix=fix, loss=args.loss, progress=_fit_progress, source=data.source
    )
    out = Path(args.out)
    out.write_text(result.to_toml(), encoding="utf-8")
    frames_out = out.with_name(out.stem + ".frames.toml")
    frames_out.write_text(result.frames_toml(), encoding="utf-8")
    validation = None if held_out is None else result.validate(held_out)
    before, after = (
        (result.fit_before, result.fit_after) if validation is None else (validation.before, validation.after)
    )
    what = "calibration data" if validation is None else f"validation data ({validation.reference} poses)"
    drawn = {
        "singular_values.png": singular_value_figure(result.identifiability),
        "residuals.png": pose_error_figure(before, after, f"pose errors on the {what}"),
    }
    figures = []
    if args.figures:
        folder = output_dir(args.figures)
        figures = [save_figure(figure, folder / name) for name, figure in drawn.items()]
    failure = (
        None
        if result.converged
        else f"the solver did not converge ({result.message}); results written anyway"
    )
    data_json = {
        "nominal": nominal.name,
        "robot": result.robot.name,
        "source": data.source,
        "samples": data.samples,
        "out": out,
        "frames_out": frames_out,
        "figures": figures,
        "converged": result.converged,
        "solver_message": result.message,
        "evaluations": result.evaluations,
        "loss": result.loss,
        "f_scale_mm": result.f_scale,
        "tracker_pose": pose_json(result.tracker_pose),
        "target_pose": pose_json(result.target_pose),
        "identifiability": result.identifiability.summary(),
        "parameters": result.parameter_rows(),
        "fit": {"before": result.fit_before.summary(), "after": result.fit_after.summary()},
        "validation": None if validation is None else validation.summary(),
        "thesis_table_5_5_max_mm": list(THESIS_TABLE_5_5_MM),
    }
    tables = fit_tables(result, validation, out, frames_out)
    data_json["report"] = write_calibration_report(result, tables, drawn, [out, frames_out, *figures])
    return Report(data_json, _fit_text(result, validation, out, frames_out), failure)


def fit_tables(
    result: CalibrationResult, validation: Validation | None, out: Path, frames_out: Path
) -> list[TableBlock]:
    """The tables of a calibration, ``(title, header or None for a key/value block, rows)``: for the
    terminal (:func:`_fit_text`) and for ``report.html`` (:mod:`.calibrate_report`)."""
    blocks: list[TableBlock] = [
        (
            f"calibrated robot '{result.robot.name}' from nominal '{result.nominal.name}':",
            None,
            [
                ("measurements", f"{result.samples} ({result.source})"),
                ("solver", f"{'converged' if result.converged else 'NOT converged'}: {result.message}"),
                ("loss", f"{result.loss} (scale {result.f_scale:.3g} mm)"),
                *_identifiability_rows(result.identifiability),
                ("tracker frame (base in tracker)", pose_text(result.tracker_pose)),
                ("target frame (target in platform)", pose_text(result.target_pose)),
                ("robot file", str(out)),
                ("frames", str(frames_out)),
            ],
        ),
        _equivalents_table(result.identifiability),
        (
            "calibrated per-leg geometry:",
            _LEG_HEADERS[result.space.struts],
            _leg_rows(result),
        ),
        (
            "pose errors on the calibration data (a fit, not a validation):",
            ROWS_HEADER,
            _error_rows(result.fit_before, result.fit_after),
        ),
    ]
    if validation is not None:
        rows = validation.rows()
        if validation.reference == "measured" and validation.noise_rms is not None:
            factor = np.array([1e3, 1e3, 1e3, *(3 * [180.0 / np.pi])])
            for row, noise in zip(rows, validation.noise_rms * factor, strict=True):
                row.append(round(float(noise), 4))
        blocks.append(
            (
                f"validation on {validation.samples} held-out measurements against their "
                f"{validation.reference} poses (before: nominal geometry; after: calibrated):",
                (*ROWS_HEADER, "noise floor RMS") if validation.reference == "measured" else ROWS_HEADER,
                rows,
            )
        )
    return blocks


def _fit_text(result: CalibrationResult, validation: Validation | None, out: Path, frames_out: Path) -> str:
    blocks = fit_tables(result, validation, out, frames_out)
    return "\n\n".join(format_table(header, rows, title=title) for title, header, rows in blocks)
