"""The typed boundary at ``parapose._core``: the stub ``_core.pyi`` against the extension.

``mypy.stubtest`` (``make lint``) checks the stub's functions and classes, but not what the
TypedDicts and Literals say, since they exist for the type checker only. Here:

- every name list the core exports (kinematic statuses, simulation statuses, stop codes, axes,
  metrics) equals its ``Literal`` in the stub, in code order, and the Python constants are those
  exports; the codes the bindings return index them;
- every dict the extension returns has the keys of its TypedDict (nested ones too), and a value
  typed as a Literal is one of it;
- every configuration TypedDict has exactly the keys the Rust reader knows (the reader names them
  when it refuses an unknown key).
"""

from __future__ import annotations

import ast
import math
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import parapose.robot.results
import parapose.sim.metrics
from parapose import _core  # noqa: PLC2701 - the extension itself

STUB = Path(_core.__file__).with_name("_core.pyi")
_ONE_METRE_UP = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # added to a pose: out of reach of every leg


@cache
def _stub() -> ast.Module:
    return ast.parse(STUB.read_text(encoding="utf-8"))


@cache
def _aliases() -> dict[str, ast.expr]:
    """Module-level ``_Name = <type>`` of the stub."""
    return {
        node.targets[0].id: node.value
        for node in _stub().body
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name)
    }


@cache
def _annotations() -> dict[str, ast.expr]:
    """Module-level ``NAME: <type>`` of the stub."""
    return {
        node.target.id: node.annotation
        for node in _stub().body
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
    }


def _literal_values(annotation: ast.expr) -> list[str]:
    """The values of ``Literal[...]``, in order."""
    assert isinstance(annotation, ast.Subscript) and ast.unparse(annotation.value) == "Literal"
    elements = annotation.slice.elts if isinstance(annotation.slice, ast.Tuple) else [annotation.slice]
    return [ast.literal_eval(element) for element in elements]


def _literal(alias: str) -> list[str]:
    """The values of the stub's ``alias = Literal[...]``, in order."""
    return _literal_values(_aliases()[alias])


class _TypedDict:
    """A TypedDict of the stub: its keys' annotations and which keys are required."""

    def __init__(self, node: ast.ClassDef, parents: dict[str, _TypedDict]) -> None:
        self.fields: dict[str, ast.expr] = {}
        self.required: set[str] = set()
        total = all(
            not (keyword.arg == "total" and ast.literal_eval(keyword.value) is False)
            for keyword in node.keywords
        )
        for base in node.bases:
            if isinstance(base, ast.Name) and base.id in parents:
                parent = parents[base.id]
                self.fields.update(parent.fields)
                self.required |= parent.required
        for item in node.body:
            if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                annotation = item.annotation
                required = total
                marker = ast.unparse(annotation.value) if isinstance(annotation, ast.Subscript) else ""
                if marker in ("Required", "NotRequired"):  # PEP 655 within a total / non-total dict
                    annotation, required = annotation.slice, marker == "Required"
                self.fields[item.target.id] = annotation
                if required:
                    self.required.add(item.target.id)


@cache
def _typeddicts() -> dict[str, _TypedDict]:
    found: dict[str, _TypedDict] = {}
    for node in _stub().body:
        if isinstance(node, ast.ClassDef) and any(
            ast.unparse(base) == "TypedDict" or ast.unparse(base) in found for base in node.bases
        ):
            found[node.name] = _TypedDict(node, found)
    return found


def _names_in(annotation: ast.expr) -> list[str]:
    return [node.id for node in ast.walk(annotation) if isinstance(node, ast.Name)]


def _check(value: Any, annotation: ast.expr, where: str) -> None:
    """``value`` against a stub annotation: a TypedDict's keys (recursively) and Literal values."""
    names = _names_in(annotation)
    typed = [name for name in names if name in _typeddicts()]
    literals = [
        name for name in names if name in _aliases() and ast.unparse(_aliases()[name]).startswith("Literal")
    ]
    if value is None:
        optional = any(isinstance(node, ast.Constant) and node.value is None for node in ast.walk(annotation))
        assert optional, f"{where}: None, but typed {ast.unparse(annotation)}"
    elif isinstance(value, dict) and typed:
        _check_dict(value, typed[0], where)
    elif isinstance(value, dict) and literals:  # dict[_Literal, int]
        for key in value:
            assert key in _literal(literals[0]), f"{where}: key {key!r} not in {literals[0]}"
    elif isinstance(value, list) and typed:
        for index, item in enumerate(value):
            _check_dict(item, typed[0], f"{where}[{index}]")
    elif isinstance(value, str) and literals:
        assert value in _literal(literals[0]), f"{where}: {value!r} not in {literals[0]}"


def _check_dict(value: dict[str, Any], name: str, where: str | None = None) -> None:
    spec = _typeddicts()[name]
    where = where or name
    assert spec.required <= value.keys(), f"{where}: missing {sorted(spec.required - value.keys())}"
    assert value.keys() <= spec.fields.keys(), (
        f"{where}: not in the stub {sorted(value.keys() - spec.fields)}"
    )
    for key, item in value.items():
        _check(item, spec.fields[key], f"{where}.{key}")


def test_the_stub_parses_into_typeddicts() -> None:
    assert {"SimulationSummary", "RunReport", "EmulatorStats", "ControllerSpec"} <= _typeddicts().keys()
    assert _typeddicts()["EmulatorStats"].fields.keys() > _typeddicts()["TimingSummary"].fields.keys()
    assert _typeddicts()["ControllerSpec"].required == {"kind"}


# --- name lists ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("export", "alias"),
    [
        ("LEG_STATUS_NAMES", "_LegStatusName"),
        ("FK_STATUS_NAMES", "_FkStatusName"),
        ("SINGULARITY_NAMES", "_SingularityName"),
        ("UPS_LEG_STATUS_NAMES", "_UpsLegStatusName"),
        ("STATUS_NAMES", "_SimStatusName"),
        ("AXIS_NAMES", "_AxisName"),
        ("METRIC_NAMES", "_MetricName"),
    ],
)
def test_exported_names_equal_the_stub_literals(export: str, alias: str) -> None:
    assert ast.unparse(_annotations()[export]) == f"list[{alias}]"
    assert getattr(_core, export) == _literal(alias)


def test_stop_code_names_equal_the_stub_literal() -> None:
    assert ast.unparse(_annotations()["STOP_CODES"]) == "list[tuple[int, _StopCodeName, str]]"
    assert [name for _, name, _ in _core.STOP_CODES] == _literal("_StopCodeName")


def test_python_constants_are_the_core_exports() -> None:
    assert tuple(_core.LEG_STATUS_NAMES) == parapose.robot.results.LEG_STATUS_NAMES
    assert tuple(_core.FK_STATUS_NAMES) == parapose.robot.results.FK_STATUS_NAMES
    assert tuple(_core.SINGULARITY_NAMES) == parapose.robot.results.SINGULARITY_NAMES
    assert tuple(_core.AXIS_NAMES) == parapose.sim.metrics.AXES
    assert tuple(_core.METRIC_NAMES) == parapose.sim.metrics.METRICS


def test_codes_index_the_names() -> None:
    model = _core.RobotModel.builtin_thesis()
    home = model.home[None, :]
    poses = np.vstack([home, np.full((1, 6), np.nan), home + _ONE_METRE_UP])
    _, _, leg_status = model.ik(poses)
    assert {_core.LEG_STATUS_NAMES[code] for code in leg_status[0]} == {"ok"}
    assert {_core.LEG_STATUS_NAMES[code] for code in leg_status[1]} == {"non_finite"}
    assert {_core.LEG_STATUS_NAMES[code] for code in leg_status[2]} == {"unreachable"}
    angles, _, _ = model.ik(home)
    _, _, fk_status = model.fk(np.vstack([angles, np.full((1, 6), np.nan)]), model.home, chained=False)
    assert [_core.FK_STATUS_NAMES[code] for code in fk_status] == ["converged", "non_finite_input"]
    kind, _, _, _ = model.singularity(model.home)
    assert _core.SINGULARITY_NAMES[kind] == "none"
    summary = _core.simulate(model, np.repeat(home, 3, axis=0), record=False)
    assert _core.STATUS_NAMES[summary["status_code"]] == summary["status"] == "completed"
    assert {number: name for number, name, _ in _core.STOP_CODES}[0] == "finished"


# --- results ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def model() -> _core.RobotModel:
    return _core.RobotModel.builtin_thesis()


def _setpoints(model: _core.RobotModel, samples: int) -> np.ndarray:
    return np.repeat(model.home[None, :], samples, axis=0)


def test_check_trajectory_is_a_trajectory_check(model: _core.RobotModel) -> None:
    passing = model.check_trajectory(_setpoints(model, 3), np.arange(3) * 1e-3)
    _check_dict(passing, "TrajectoryCheck")
    assert passing["first_failure"] is None
    failing = model.check_trajectory(_setpoints(model, 3) + _ONE_METRE_UP)
    _check_dict(failing, "TrajectoryCheck")
    sample, leg, reason, value = failing["first_failure"]
    assert (sample, reason) == (0, "unreachable") and reason in _literal("_TrajectoryFailureReason")
    assert isinstance(leg, int) and math.isfinite(value)


def test_ups_check_trajectory_is_a_ups_trajectory_check() -> None:
    ups = _core.UpsModel.builtin_linuxcnc_hexapod()
    poses = np.repeat(ups.home[None, :], 3, axis=0)
    passing = ups.check_trajectory(poses, np.arange(3) * 1e-3)
    _check_dict(passing, "UpsTrajectoryCheck")
    assert passing["first_failure"] is None
    failing = ups.check_trajectory(poses + _ONE_METRE_UP)
    _check_dict(failing, "UpsTrajectoryCheck")
    sample, leg, reason, value, limit = failing["first_failure"]
    assert (sample, leg, reason) == (0, 0, "outside_stroke")
    assert reason in _literal("_UpsTrajectoryFailureReason")
    assert value > limit


def test_constants_dicts_are_their_typeddicts() -> None:
    _check_dict(_core.actuator_defaults(), "ActuatorDefaults")
    _check_dict(_core.protocol_constants(), "ProtocolConstants")


def test_simulate_results_are_their_typeddicts(model: _core.RobotModel) -> None:
    summary = _core.simulate(model, _setpoints(model, 200), feedback="tracker", record=True)
    _check_dict(summary, "SimulationSummary")
    assert summary["tracker"] is not None and summary["signals"] is not None
    _check_dict(_core.simulate(model, _setpoints(model, 3), record=False), "SimulationSummary")
    batch = _core.simulate_batch(model, _setpoints(model, 3), [{"seed": 1}, {"controller": "thesis-pid"}])
    _check_dict(batch, "BatchSummary")


def test_emulator_stats_are_emulator_stats(model: _core.RobotModel) -> None:
    emulator = _core.RobotEmulator(model, bind="127.0.0.1:0")
    _check_dict(emulator.run(0.02), "EmulatorStats")


def test_runtime_status_and_report_are_their_typeddicts(model: _core.RobotModel) -> None:
    angles = model.ik(model.home[None, :])[0][0].tolist()

    class Driver:  # an ActuatorDriver that holds the robot at home
        def read_state(self, timeout_s: float) -> tuple[list[float], None, int]:
            return angles, None, 0

        def exchange(
            self, sequence: int, mode: str, values: list[float], timeout_s: float
        ) -> tuple[list[float], None, int]:
            return angles, None, 0

    run = _core.start_run(model, _setpoints(model, 20), actuators=Driver(), realtime=False)
    _check_dict(run.status(), "RunStatus")
    report = run.wait(30.0)
    assert report is not None
    _check_dict(report, "RunReport")
    assert report["stop"]["name"] == "finished"


# --- configuration keys -------------------------------------------------------------------------


def _known_keys(call: Any) -> set[str]:
    """The keys a Rust reader knows: it lists them when refusing the unknown key ``zzz``."""
    with pytest.raises((_core.SimulationError, _core.RunError)) as refusal:
        call({"zzz": 1})
    message = str(refusal.value.args[-1])
    assert 'unknown key "zzz"; known keys: ' in message, message
    return set(message.rsplit("known keys: ", 1)[1].split(", "))


class _HoldDriver:
    def read_state(self, timeout_s: float) -> None:
        return None

    def exchange(self, sequence: int, mode: str, values: list[float], timeout_s: float) -> None:
        return None


def _simulate_with(model: _core.RobotModel, argument: str) -> Any:
    return lambda extra: _core.simulate(model, _setpoints(model, 3), record=False, **{argument: extra})


def _start_with(model: _core.RobotModel, argument: str, base: dict[str, Any]) -> Any:
    def call(extra: dict[str, Any]) -> Any:
        options: dict[str, Any] = {"actuators": _HoldDriver(), "realtime": False}
        options[argument] = {**base, **extra}
        return _core.start_run(model, _setpoints(model, 3), **options)

    return call


@pytest.mark.parametrize(
    ("argument", "typeddict"),
    [
        ("actuators", "ActuatorsConfig"),
        ("feedback", "FeedbackConfig"),
        ("measurement_noise", "MeasurementNoiseConfig"),
        ("stop", "StopConfig"),
        ("metrics", "MetricsConfig"),
        ("estimator", "EstimatorConfig"),
    ],
)
def test_simulation_config_keys_are_the_readers(
    model: _core.RobotModel, argument: str, typeddict: str
) -> None:
    assert _known_keys(_simulate_with(model, argument)) == _typeddicts()[typeddict].fields.keys()


def test_controller_spec_keys_are_every_kinds_keys(model: _core.RobotModel) -> None:
    kinds = _literal_values(_typeddicts()["ControllerSpec"].fields["kind"])
    known: set[str] = set()
    for kind in kinds:
        known |= _known_keys(
            lambda extra, kind=kind: _simulate_with(model, "controller")({"kind": kind, **extra})
        )
    assert known == _typeddicts()["ControllerSpec"].fields.keys()


def test_batch_variant_keys_are_the_readers(model: _core.RobotModel) -> None:
    def call(extra: dict[str, Any]) -> Any:
        return _core.simulate_batch(model, _setpoints(model, 3), [extra])

    assert _known_keys(call) == _typeddicts()["BatchVariant"].fields.keys()


def test_runtime_config_keys_are_the_readers(model: _core.RobotModel) -> None:
    assert _known_keys(_start_with(model, "limits", {})) == _typeddicts()["LimitsConfig"].fields.keys()
    tracker = _known_keys(_start_with(model, "tracker", {"kind": "serial", "device": "/dev/null"}))
    tracker |= _known_keys(_start_with(model, "tracker", {"kind": "udp"}))
    tracker |= _known_keys(_start_with(model, "tracker", {"kind": "vrpn", "address": "127.0.0.1:1"}))
    tracker |= _known_keys(_start_with(model, "tracker", {"kind": "natnet", "address": "127.0.0.1:1"}))
    tracker |= _known_keys(_start_with(model, "tracker", {"kind": "qtm", "address": "127.0.0.1:1"}))
    assert tracker == _typeddicts()["TrackerConfig"].fields.keys()
    kinds = _literal_values(_typeddicts()["TrackerConfig"].fields["kind"])
    assert kinds == ["serial", "udp", "natnet", "vrpn", "qtm"]
    udp = _known_keys(_start_with(model, "actuators", {"kind": "udp"}))
    assert udp == _typeddicts()["UdpActuatorsConfig"].fields.keys()
