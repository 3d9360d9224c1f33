"""The outcome of :func:`parapose.tune.tuning.tune`: :class:`TuningResult` (the best gains, the
history, the comparison with the baseline), its JSON document, controller file, figure and files."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..sim.metrics import AXES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

from .space import GAIN_UNITS, OBJECTIVES, PENALTY, TuningError, metric_total

__all__ = ["TuningResult"]

# --- the result ------------------------------------------------------------------------------------


def _nan_none(value: Any) -> Any:
    """NaN and infinities as None, recursively (JSON has no NaN)."""
    if isinstance(value, dict):
        return {key: _nan_none(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_nan_none(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _none_nan(metrics: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, float]]:
    """Metrics read from JSON: None back to NaN."""
    return {
        axis: {key: math.nan if value is None else float(value) for key, value in row.items()}
        for axis, row in metrics.items()
    }


@dataclass(frozen=True, eq=False)
class TuningResult:
    """The outcome of :func:`tune`: best gains, objective, history, and the baseline comparison.

    Attributes
    ----------
    scenario : str
        The scenario's name.
    kind : str
        The tuned controller's kind (``pid``, ``filtered-pi``).
    objective : str
        ``l2`` or ``itae`` (:data:`OBJECTIVES`).
    gains : dict
        The best gains, ``{"kp": …, "ki": …, "kd": …}`` (``kp`` rad/rad, ``ki`` 1/s, ``kd`` s; six
        values each per joint).
    controller : dict
        The core's controller configuration of the best candidate (``{"kind": "pid", …}``, SI).
    objective_value : float
        Its objective (mm, or mm s² for ``itae``); the penalty when no candidate completed.
    stable : bool
        Whether the best candidate's run completed (False: every candidate in the bounds failed).
    baseline : str
        The controller compared with (default ``thesis-ga-pid``).
    baseline_value : float
        The baseline's objective on the same runs (the penalty if it did not complete).
    metrics, baseline_metrics : dict
        ``{axis: {metric: value}}`` of the best candidate's and the baseline's runs (mm and rad, as
        :class:`~parapose.sim.result.SimulationResult`; lag NaN).
    status, baseline_status : str
        How those two runs ended.
    history : list of dict
        Per generation: ``generation``, ``evaluations`` (cumulative), ``best`` (objective of the best
        so far), ``mean`` and ``median`` of the completed candidates of the population, ``penalised``
        (candidates of that generation's evaluation that did not complete), ``best_gains``, ``elapsed_s``.
    settings : dict
        ``population``, ``generations``, ``crossover``, ``mutation``, ``seed``, ``bounds``
        (``{variable: [lower, upper]}``), ``per_joint``, ``fixed``, ``duration_s``, ``noise_seed``,
        ``scenario_source``.
    wall_time_s : float
        Wall time of the GA, s.
    """

    scenario: str
    kind: str
    objective: str
    gains: dict[str, Any]
    controller: dict[str, Any]
    objective_value: float
    stable: bool
    baseline: str
    baseline_value: float
    metrics: dict[str, dict[str, float]]
    baseline_metrics: dict[str, dict[str, float]]
    status: str
    baseline_status: str
    history: list[dict[str, Any]]
    settings: dict[str, Any]
    wall_time_s: float

    # --- comparisons -----------------------------------------------------------------------------

    @property
    def itae(self) -> float:
        """The best candidate's total ITAE, mm s² (angles in deg s²), as the ``itae`` objective."""
        return metric_total(self.metrics, "itae")

    @property
    def baseline_itae(self) -> float:
        """The baseline's total ITAE, same units."""
        return metric_total(self.baseline_metrics, "itae")

    @property
    def beats_baseline(self) -> dict[str, bool]:
        """``{"objective", "itae", "itae_every_axis"}``: where the tuned controller is strictly better."""
        every = all(
            self.metrics[axis]["itae"] < self.baseline_metrics[axis]["itae"]
            or not math.isfinite(self.baseline_metrics[axis]["itae"])
            for axis in AXES
        )
        return {
            "objective": self.stable and self.objective_value < self.baseline_value,
            "itae": self.stable and self.itae < self.baseline_itae,
            "itae_every_axis": self.stable and every,
        }

    # --- output ------------------------------------------------------------------------------------

    def controller_name(self) -> str:
        """The name written in the controller file: ``tuned-<kind>-<scenario>-<objective>``."""
        return f"tuned-{self.kind}-{self.scenario}-{self.objective}"

    def controller_toml(self) -> str:
        """A controller file (``docs/tuning.md``) that :func:`~parapose.sim.controller_file.load_controller`
        reads."""
        import tomli_w

        description = (
            f"{self.kind} tuned by GA on {self.scenario}, objective {self.objective} = "
            f"{self.objective_value:.6g} ({self.baseline}: {self.baseline_value:.6g}), "
            f"GA seed {self.settings['seed']}"
        )
        document = {"name": self.controller_name(), "description": description, "controller": self.controller}
        header = "# Written by parapose tune (docs/tuning.md): kp rad/rad, ki 1/s, kd s.\n"
        return header + tomli_w.dumps(document)

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (NaN as None); :meth:`load` reads it back."""
        return _nan_none(
            {
                "scenario": self.scenario,
                "kind": self.kind,
                "objective": self.objective,
                "objective_definition": OBJECTIVES[self.objective],
                "gains": self.gains,
                "gain_units": {gain: GAIN_UNITS[gain] for gain in self.gains},
                "controller": self.controller,
                "objective_value": self.objective_value,
                "stable": self.stable,
                "status": self.status,
                "itae": self.itae,
                "baseline": self.baseline,
                "baseline_value": self.baseline_value,
                "baseline_status": self.baseline_status,
                "baseline_itae": self.baseline_itae,
                "beats_baseline": self.beats_baseline,
                "metrics": self.metrics,
                "baseline_metrics": self.baseline_metrics,
                "settings": self.settings,
                "wall_time_s": self.wall_time_s,
                "history": self.history,
            }
        )

    def to_json(self) -> str:
        """:meth:`to_dict` as one indented JSON document."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def plot(self) -> Figure:
        """Convergence: best objective so far and the population's median per generation (log scale),
        with the baseline's objective as a horizontal line."""
        from matplotlib.figure import Figure

        figure = Figure(figsize=(7.0, 4.0), layout="constrained")
        axes = figure.add_subplot()
        generations = [row["generation"] for row in self.history]
        median = [math.nan if row["median"] is None else row["median"] for row in self.history]
        axes.plot(generations, [row["best"] for row in self.history], label="best so far", color="C0")
        axes.plot(generations, median, label="population median (completed runs)", color="C1", alpha=0.7)
        if math.isfinite(self.baseline_value) and self.baseline_value < PENALTY:
            axes.axhline(self.baseline_value, color="C3", linestyle="--", label=self.baseline)
        axes.set_yscale("log")
        axes.set_xlabel("generation")
        unit = "mm" if self.objective == "l2" else "mm s²"
        axes.set_ylabel(f"objective {self.objective} ({unit})")
        axes.set_title(f"GA tuning of {self.kind} on {self.scenario}", fontsize=10)
        axes.grid(True, which="both", alpha=0.3)
        axes.legend(fontsize=8)
        return figure

    def save(self, directory: str | os.PathLike[str], *, figures: bool = True) -> list[Path]:
        """Write ``tuning.json``, ``controller.toml`` (only when :attr:`stable`) and, with
        ``figures``, ``convergence.png`` into ``directory`` (created). Returns the paths written."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        summary = out / "tuning.json"
        summary.write_text(self.to_json() + "\n", encoding="utf-8")
        files = [summary]
        if self.stable:
            preset = out / "controller.toml"
            preset.write_text(self.controller_toml(), encoding="utf-8")
            files.append(preset)
        if figures:
            from ..sim.plots import save_figure

            files.append(save_figure(self.plot(), out / "convergence.png"))
        return files

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> TuningResult:
        """The result saved by :meth:`save` in ``directory`` (its ``tuning.json``).

        Raises
        ------
        TuningError
            ``bad_result_file`` when the file is missing or not a tuning result.
        """
        path = Path(directory) / "tuning.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            return cls(
                scenario=data["scenario"],
                kind=data["kind"],
                objective=data["objective"],
                gains=data["gains"],
                controller=data["controller"],
                objective_value=float(data["objective_value"]),
                stable=bool(data["stable"]),
                baseline=data["baseline"],
                baseline_value=float(data["baseline_value"]),
                metrics=_none_nan(data["metrics"]),
                baseline_metrics=_none_nan(data["baseline_metrics"]),
                status=data["status"],
                baseline_status=data["baseline_status"],
                history=data["history"],
                settings=data["settings"],
                wall_time_s=float(data["wall_time_s"]),
            )
        except FileNotFoundError:
            raise TuningError(
                f"{path}: not found; give the --out folder of a tuning run", code="bad_result_file"
            ) from None
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise TuningError(
                f"{path}: not a tuning result ({type(error).__name__}: {error})", code="bad_result_file"
            ) from None
