"""The result of an identification: per actuator the parameters, the identifiable combinations, the
error figures; saved as ``result.json`` (everything, reloadable with :func:`load_identification`)
and ``parameters.toml`` (the models, an actuator model file the simulator reads)."""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..actuators import LinearMotor, NonlinearMotor, Servo
from ..actuators.model_file import write_actuator_models
from ..errors import IdentificationError

__all__ = ["ActuatorFit", "IdentificationResult", "Trace", "load_identification"]

RESULT_FILE = "result.json"
PARAMETERS_FILE = "parameters.toml"


@dataclass(frozen=True)
class Trace:
    """Measured and simulated angle of one actuator over one experiment (for the figures), rad."""

    time_s: NDArray[np.float64]
    measured_rad: NDArray[np.float64]
    simulated_rad: NDArray[np.float64]


@dataclass
class ActuatorFit:
    """The identification of one actuator.

    Attributes
    ----------
    actuator : str
        Its label.
    parameters : dict
        Every parameter of the chosen model, SI (``K, J, b, L, R, kp, kd`` or ``K1 … K8``).
    combinations : dict
        The identifiable combinations of those parameters (see :mod:`parapose.identify.space`).
    errors : dict
        Per experiment (fitted and held out) ``{"norm_rad", "max_abs_deg", "rms_deg"}``.
    points : dict
        Nonlinear only: the Pareto points ``A`` (best J2), ``B`` (the trade-off), ``C`` (best J1)
        and, if polished, ``B_polished``: each ``{"parameters": {...}, "objectives_rad": [J1, J2]}``.
    front_rad : list of [J1, J2]
        Nonlinear only: the Pareto front of the final population, sorted by J1, rad.
    evaluations : int
        Model evaluations of the optimiser (and of the polish).
    seconds : float
        Wall time of this actuator's identification, s.
    traces : dict of Trace
        Signals for the figures (not saved in ``result.json``).
    """

    actuator: str
    parameters: dict[str, float]
    combinations: dict[str, float]
    errors: dict[str, dict[str, float]]
    points: dict[str, dict[str, Any]] = field(default_factory=dict)
    front_rad: list[list[float]] = field(default_factory=list)
    evaluations: int = 0
    seconds: float = 0.0
    traces: dict[str, Trace] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class IdentificationResult:
    """The result of ``identify linear`` or ``identify nonlinear``.

    Attributes
    ----------
    kind : {"linear", "nonlinear"}
        The model identified.
    data : str
        Where the experiments came from.
    fitted : list of str
        The experiments fitted (linear: one; nonlinear: the pulse for J1 and the sine for J2).
    validation : str or None
        The held-out experiment (not used in fitting).
    fixed : dict
        The parameters held fixed and their values, SI.
    settings : dict
        Population, generations, crossover, mutation, seed, bounds factor, polish, the servo.
    notes : list of str
        What the output must say: which parameters were fixed and why, the trade-off rule.
    actuators : list of ActuatorFit
        One per actuator identified.
    """

    kind: str
    data: str
    fitted: list[str]
    validation: str | None
    fixed: dict[str, float]
    settings: dict[str, Any]
    notes: list[str]
    actuators: list[ActuatorFit]

    def motors(self) -> list[LinearMotor | NonlinearMotor]:
        """The identified motor of each actuator."""
        if self.kind == "linear":
            return [
                LinearMotor(**{n: fit.parameters[n] for n in LinearMotor.names}) for fit in self.actuators
            ]
        epsilon = float(self.settings.get("sign_epsilon_rad_s", NonlinearMotor().sign_epsilon))
        return [
            NonlinearMotor.from_array([fit.parameters[n] for n in NonlinearMotor.names], sign_epsilon=epsilon)
            for fit in self.actuators
        ]

    def servos(self) -> list[Servo]:
        """The servo of each actuator: identified (linear) or the one used (nonlinear)."""
        out = []
        for fit in self.actuators:
            base = self.settings.get("servos", {}).get(fit.actuator, self.settings["servo"])
            kp = fit.parameters.get("kp", base["kp_v_per_rad"])
            kd = fit.parameters.get("kd", base["kd_v_s_per_rad"])
            out.append(Servo(kp, kd, base["voltage_limit_v"], base["derivative_filter_tau_s"]))
        return out

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (SI and deg as the keys say; no signals)."""
        out = asdict(self)
        for fit in out["actuators"]:
            fit.pop("traces", None)
        return out

    def save(self, out_dir: str | os.PathLike[str], figures: bool = True) -> Path:
        """Write ``result.json``, ``parameters.toml`` and (``figures``) the PNG figures into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / RESULT_FILE).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
        comments = [
            f"Actuator models identified by parapose identify {self.kind} from {self.data} (SI units).",
            *self.notes,
        ]
        write_actuator_models(
            out / PARAMETERS_FILE,
            [fit.actuator for fit in self.actuators],
            self.motors(),
            self.servos(),
            comments=comments,
            extra={"fixed": self.fixed},
        )
        if figures:
            from .plots import save_figures

            save_figures(self, out)
        return out


def load_identification(out_dir: str | os.PathLike[str]) -> IdentificationResult:
    """Read back what :meth:`IdentificationResult.save` wrote (without the signals)."""
    path = Path(out_dir) / RESULT_FILE if Path(out_dir).is_dir() else Path(out_dir)
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
        fits = [ActuatorFit(**fit) for fit in document.pop("actuators")]
        return IdentificationResult(**document, actuators=fits)
    except OSError as error:
        raise IdentificationError(f"{path}: cannot read ({error.strerror})", code="unreadable") from None
    except (json.JSONDecodeError, TypeError, KeyError) as error:
        raise IdentificationError(
            f"{path}: not an identification result ({error})", code="bad_result"
        ) from None
