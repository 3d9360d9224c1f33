"""Controllers: the core's presets, controller files (TOML) and controller dicts.

A **controller** is a preset of the core (:func:`list_controllers`), a TOML file with a
``[controller]`` table (``kind = "pid"``, ``kp = …``: the core's controller configuration, SI, as the
tuner writes it) and an optional ``[estimator]`` table, or the same table as a dict;
:func:`load_controller` resolves any of them and has the core validate it. The file is read with
:class:`parapose.files.tables.Table` (``docs/tuning.md``).

Every refusal is a :class:`~parapose.errors.ScenarioError` with a stable ``code``
(``unknown_controller``, ``invalid_controller``, and the file's ``toml_syntax``, ``unknown_key``,
``missing_key``, ``wrong_type``, ``file_not_found``, ``unreadable``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .. import _core
from ..errors import ScenarioError
from ..files.tables import Table, did_you_mean, looks_like_path, read_text

if TYPE_CHECKING:
    from .._core import ControllerSpec, EstimatorConfig

__all__ = ["ControllerConfig", "controller_preset_names", "list_controllers", "load_controller"]

_CONTROLLER_DESCRIPTIONS = {
    "open-loop": "no feedback, C = 0: the servos track IK(setpoint) (the thesis's 'without controller')",
    "thesis-pid": "joint-space PID tuned by trial and error, thesis table 4.1: Kp 12, Ki 100 1/s, Kd 0.2 s",
    "thesis-ga-pid": "joint-space PID tuned by GA, thesis table 4.4: Kp 7.627, Ki 7.692 1/s, Kd 2.561 s",
    "thesis-pi": "per-joint PI with a low-pass filter on the measurement, thesis table 5.6 (experiment)",
    "parapose-ff": "Parapose's own: feedforward inverting the nominal servo and motor model (flatness), "
    "an on-line correction of it, and PI feedback",
    "parapose-cascade": "parapose-ff closed on the actuator angles, steered to IK(setpoint - offset) by "
    "Parapose's pose estimator (tracker offset: latency-compensated, step-detecting mean, its change "
    "with the pose regressed)",
}
"""One line per controller preset; the names are the core's (``_core.CONTROLLER_PRESET_NAMES``)."""


def controller_preset_names() -> list[str]:
    """The names of the core's controller presets."""
    return list(_core.CONTROLLER_PRESET_NAMES)


def list_controllers() -> dict[str, str]:
    """The core's controller presets with one-line descriptions."""
    return {
        name: _CONTROLLER_DESCRIPTIONS.get(name, "controller preset of the core")
        for name in controller_preset_names()
    }


@dataclass(frozen=True)
class ControllerConfig:
    """A controller ready for the core, with the name results are labelled by.

    Attributes
    ----------
    name : str
        The preset name, the file's ``name`` (default its stem), or a summary of a dict.
    spec : str or dict
        What the core takes: a preset name or the ``{"kind": ...}`` configuration (SI).
    source : str
        ``"preset"``, the file path, or ``"<dict>"``.
    estimator : dict or bool, optional
        The pose estimator (the core's ``estimator`` keys, SI: ``window_s``, ``drift_sigma``,
        ``threshold_sigma``, ``position_rate_m_s``, ``angle_rate_rad_s``, ``smoothing_s``, ...),
        ``True`` for its defaults, ``False`` for none; ``None``: the preset's (``parapose-cascade``
        has one, the others none).
    """

    name: str
    spec: str | ControllerSpec
    source: str
    estimator: EstimatorConfig | bool | None = None


def _check_with_core(config: ControllerConfig) -> ControllerConfig:
    """``config`` once the core accepted it (a two-sample run at home: the core's own validation)."""
    model = _core.RobotModel.builtin_thesis()
    try:
        _core.simulate(
            model,
            np.repeat(model.home[None, :], 2, axis=0),
            controller=config.spec,
            estimator=config.estimator,
            record=False,
        )
    except (_core.SimulationError, _core.ActuatorError) as error:
        source = None if config.source == "<dict>" else config.source
        raise ScenarioError(
            str(error.args[-1]), field="controller", source=source, code="invalid_controller"
        ) from None
    return config


def _dict_name(spec: Mapping[str, Any]) -> str:
    """``"pid(kp=1e4, kd=0.5)"``: the kind and the scalar settings of a controller dict."""
    values = ", ".join(f"{key}={value:g}" for key, value in spec.items() if isinstance(value, (int, float)))
    return f"{spec.get('kind', '?')}({values})"


def _controller_file(path: str | os.PathLike[str]) -> ControllerConfig:
    """A controller TOML file: optional ``name`` and ``description``, the ``[controller]`` table, and
    an optional ``[estimator]`` table (the pose estimator the controller closes on, SI keys)."""
    source = os.fspath(path)
    text = read_text(
        path, "controller", lambda code, message: ScenarioError(message, source=source, code=code)
    )
    root = Table.document(text, source, ScenarioError)
    name = root.text("name", Path(path).stem)
    root.text("description", "")
    table = root.table("controller", required=True)
    table.text("kind", fix='give e.g. kind = "pid" with kp, ki (1/s), kd (s)')
    estimator = cast("EstimatorConfig", root.table("estimator").raw()) if root.has("estimator") else None
    root.finish()
    return _check_with_core(ControllerConfig(name, cast("ControllerSpec", table.raw()), source, estimator))


def load_controller(
    controller: str | os.PathLike[str] | Mapping[str, Any] | ControllerConfig, *, validate: bool = True
) -> ControllerConfig:
    """A controller from a preset name, a controller TOML file, or a ``{"kind": ...}`` dict.

    With ``validate`` the core checks a dict's keys, types and values now, so a bad controller is
    refused before any run; without, a dict is taken as it is (a batch then marks a variant with bad
    values ``refused`` and runs the others). Files are always validated.

    Raises
    ------
    ScenarioError
        ``unknown_controller`` (with the presets and the closest name), ``invalid_controller``
        (the core's message naming the key), or a refusal of the file.
    """
    if isinstance(controller, ControllerConfig):
        return controller
    if isinstance(controller, Mapping):
        spec = cast("ControllerSpec", dict(controller))  # the core validates it
        config = ControllerConfig(_dict_name(spec), spec, "<dict>")
        return _check_with_core(config) if validate else config
    text = os.fspath(controller)
    presets = controller_preset_names()
    if text in presets:
        return ControllerConfig(text, text, "preset")
    if looks_like_path(text):
        return _controller_file(text)
    raise ScenarioError(
        f"unknown controller {text!r}: not a preset ({', '.join(presets)}) and not a controller .toml file"
        f"{did_you_mean(text, presets, cutoff=0.5)}",
        code="unknown_controller",
    )
