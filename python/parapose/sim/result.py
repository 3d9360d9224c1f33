"""The outcome of one closed-loop run of the digital twin: :class:`SimulationResult` (status,
metrics, signals), its JSON document, figures and files."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
from ..robot.kinds import joint_unit_of
from .metrics import AXES, UNITS, json_nulls
from .scenario import Scenario

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .._core import TrackerCounts

__all__ = ["SIGNAL_KEYS", "SimulationResult"]

SIGNAL_KEYS = {
    "time": "time",
    "pose_setpoint": "pose_setpoint",
    "pose_true": "pose_true",
    "pose_measured": "pose_estimate",
    "joint_setpoints": "joint_setpoints",
    "joint_angles": "joint_angles",
    "joint_measured": "joint_measured",
    "voltages": "voltages",
}
"""Result attribute → key of the core's signals."""


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One closed-loop run: status, metrics and (when recorded) the signals, SI units.

    Signals have ``n = samples_run`` rows, one per step at ``time[k] = k · step``; a run that
    stopped early (``status != "completed"``) ends at its stop sample and every value is finite.
    They are None for a run without recording (:func:`simulate_batch`, ``record=False``).

    Attributes
    ----------
    scenario : Scenario
        What was run.
    controller : str
        The controller's name.
    seed : int
        The noise seed of the run.
    duration_s : float
        The planned length of the run, s.
    status : str
        ``completed``, ``diverged``, ``fk_failed``, ``actuator_fault``, ``controller_fault`` or
        ``refused`` (a batch variant whose configuration the core refused).
    stop_sample : int or None
        The sample at which the run stopped (the first one not run); None when completed.
    message : str
        One line: ``"completed"`` or where and why the run stopped.
    detail : str
        Stable name of the stop reason (``joint_setpoint``, ``pose_error``, …); ``""`` when completed.
    samples_run : int
        Samples run (``N + 1`` when completed).
    metrics, metrics_measured : dict
        ``{axis: {metric: value}}`` against the true and the measured pose; units :data:`UNITS`.
    tracker : dict or None
        Tracker frames ``{"captured", "dropped", "delivered"}``; None with ideal feedback.
    time : ndarray, shape (n,), or None
        s.
    pose_setpoint, pose_true, pose_measured : ndarray, shape (n, 6), or None
        The setpoint, the plant's true pose (disturbance included) and the pose the controller
        saw (tracker and measurement noise), m and rad.
    joint_setpoints, joint_angles, joint_measured : ndarray, shape (n, 6), or None
        The servos' setpoints ``θ_ff + C``, the true joint values and their sensor readings, in the
        joint unit: rad for a crank (6-RSS), m for a strut (6-UPS).
    voltages : ndarray, shape (n, 6), or None
        The servos' output voltages, V.
    """

    scenario: Scenario
    controller: str
    seed: int
    duration_s: float
    status: str
    stop_sample: int | None
    message: str
    detail: str
    samples_run: int
    metrics: dict[str, dict[str, float]]
    metrics_measured: dict[str, dict[str, float]]
    tracker: TrackerCounts | None = None
    time: NDArray[np.float64] | None = None
    pose_setpoint: NDArray[np.float64] | None = None
    pose_true: NDArray[np.float64] | None = None
    pose_measured: NDArray[np.float64] | None = None
    joint_setpoints: NDArray[np.float64] | None = None
    joint_angles: NDArray[np.float64] | None = None
    joint_measured: NDArray[np.float64] | None = None
    voltages: NDArray[np.float64] | None = None

    @property
    def completed(self) -> bool:
        """Whether every sample was run."""
        return self.status == "completed"

    @property
    def stop_time_s(self) -> float | None:
        """Time of the stop sample, s; None when completed."""
        return None if self.stop_sample is None else self.stop_sample * self.scenario.step_s

    def error(self, measured: bool = False) -> NDArray[np.float64]:
        """The tracking error ``setpoint − pose`` (true, or measured), shape (n, 6), m and rad.

        Angle differences are wrapped to ``(−π, π]`` as the metrics do.
        """
        response = self.signal("pose_measured" if measured else "pose_true")
        error = self.signal("pose_setpoint") - response
        error[:, 3:] = -np.remainder(np.pi - error[:, 3:], 2 * np.pi) + np.pi
        return error

    def signal(self, name: str) -> NDArray[np.float64]:
        """A copy of the recorded signal ``name`` (``"time"``, ``"pose_true"``, …).

        Raises
        ------
        InvalidInputError
            ``no_signals`` when the run recorded none (a batch run, ``record=False``).
        """
        value = getattr(self, name)
        if value is None:
            raise InvalidInputError(
                f"{name}: this run recorded no signals; run simulate(..., record=True)", code="no_signals"
            )
        return np.array(value)

    def to_dict(self) -> dict[str, Any]:
        """The JSON document: scenario, controller, duration_s, status, metrics (NaN as None), units."""
        return json_nulls(
            {
                "scenario": self.scenario.name,
                "controller": self.controller,
                "duration_s": self.duration_s,
                "seed": self.seed,
                "status": self.status,
                "stop_sample": self.stop_sample,
                "stop_time_s": self.stop_time_s,
                "message": self.message,
                "samples_run": self.samples_run,
                "tracker": self.tracker,
                "metrics": self.metrics,
                "metrics_measured": self.metrics_measured,
                "units": UNITS,
            }
        )

    def to_json(self) -> str:
        """:meth:`to_dict` as one indented JSON document."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def plot(self) -> dict[str, Figure]:
        """The thesis-style figures (figs 4.30–4.35): ``{"tracking": …, "error": …}``.

        ``tracking``: setpoint, true and measured pose per axis; ``error``: the error of the true
        and of the measured pose per axis, with the steady-state window. mm and degrees.
        """
        from . import plots  # matplotlib only when a figure is asked for

        return {"tracking": plots.tracking_figure(self), "error": plots.tracking_error_figure(self)}

    def save(
        self, directory: str | os.PathLike[str], *, figures: bool = True, signals: bool = True
    ) -> list[Path]:
        """Write ``metrics.json``, the figures of :meth:`plot` as ``<name>.png`` (``figures``),
        ``signals.npz`` and ``signals.csv`` (``signals``) and the page ``report.html`` (docs/reports.md)
        into ``directory`` (created if needed).

        The NPZ holds the signal arrays under their attribute names, SI; the CSV one row per
        sample with units in the header (mm, deg, V). Returns the paths written.
        """
        from . import plots, report_page

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        metrics = out / "metrics.json"
        metrics.write_text(self.to_json() + "\n", encoding="utf-8")
        files = [metrics]
        if figures:
            files += [plots.save_figure(figure, out / f"{name}.png") for name, figure in self.plot().items()]
        if signals:
            arrays = {name: self.signal(name) for name in SIGNAL_KEYS}
            np.savez_compressed(out / "signals.npz", **arrays)  # type: ignore[arg-type]
            files += [out / "signals.npz", self._write_csv(out / "signals.csv", arrays)]
        page = report_page.simulation_report(self, out, files, figures)
        files.append(page.write(out / report_page.REPORT_NAME))
        return files

    def _write_csv(self, path: Path, arrays: dict[str, NDArray[np.float64]]) -> Path:
        """The signals as CSV: ``t_s``, the three poses (mm, deg), joint signals (deg for cranks,
        ``theta…_deg``; mm for struts, ``q…_mm``), voltages (V)."""
        pose_units = ["mm"] * 3 + ["deg"] * 3
        header, columns = ["t_s"], [arrays["time"][:, None]]
        for prefix, name in (
            ("setpoint", "pose_setpoint"),
            ("true", "pose_true"),
            ("measured", "pose_measured"),
        ):
            header += [f"{prefix}_{axis}_{unit}" for axis, unit in zip(AXES, pose_units, strict=True)]
            pose = arrays[name].copy()
            pose[:, :3] *= 1e3
            pose[:, 3:] = np.degrees(pose[:, 3:])
            columns.append(pose)
        strut = joint_unit_of(self.scenario.plant) == "m"
        symbol, unit = ("q", "mm") if strut else ("theta", "deg")
        for suffix, name in (("_set", "joint_setpoints"), ("", "joint_angles"), ("_meas", "joint_measured")):
            header += [f"{symbol}{suffix}{leg}_{unit}" for leg in range(1, 7)]
            columns.append(arrays[name] * 1e3 if strut else np.degrees(arrays[name]))
        header += [f"voltage{leg}_V" for leg in range(1, 7)]
        columns.append(arrays["voltages"])
        np.savetxt(path, np.hstack(columns), delimiter=",", header=",".join(header), comments="", fmt="%.10g")
        return path
