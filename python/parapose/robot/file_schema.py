"""The one reader of robot files, for every robot kind: where a value sits (for messages), how a
key's value is read to SI and written back (:class:`Codec`), the table readers that refuse unknown,
missing and mistyped keys with a :class:`~parapose.errors.RobotConfigError` naming the key, and the
file itself (:func:`parse_robot_text`, presets, writing back) over one :class:`KindSchema` per kind.

:mod:`.robot_file` (6-RSS) and :mod:`.ups_file` (6-UPS) hold only their kind's key table and spec
classes; :mod:`.kinds` reads a file of either kind.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any, Protocol

import tomli_w

from ..errors import RobotConfigError
from ..files.tables import (
    Fail,
    describe,
    did_you_mean,
    parse_toml,
    read_number,
    read_numbers,
    read_text,
    suggest_key,
    unit_of_key,
)
from ..files.units import DEG, MM, Unit, stem

__all__ = [
    "LEG_COUNT",
    "LEG_KEYS_BY_KIND",
    "POSE_CODECS",
    "ROBOT_CODECS",
    "ROBOT_KINDS",
    "TOP_KEYS",
    "Codec",
    "Kind",
    "KindSchema",
    "LegKey",
    "Numbers",
    "Text",
    "Where",
    "expect_table",
    "file_refusal",
    "kind_preset_names",
    "load_kind_preset",
    "missing_key",
    "parse_robot_text",
    "pose_table",
    "read_leg_values",
    "read_pose",
    "read_robot_file",
    "read_table",
    "reject_unknown",
    "require",
    "schema_toml_key",
    "write_robot_toml",
]

LEG_COUNT = 6
"""Number of ``[[legs]]`` tables a robot file must have, every kind."""


# --- where a value sits in the file, for error messages ------------------------------------------


@dataclass(frozen=True)
class Where:
    """The position of a value in a robot file: its source, dotted path and (0-based) leg."""

    source: str
    path: str = ""
    leg: int | None = None

    def key(self, name: str) -> Where:
        """Return the position of key ``name`` inside this table."""
        return Where(self.source, f"{self.path}.{name}" if self.path else name, self.leg)

    def leg_item(self, index: int) -> Where:
        """Return the position of the ``index``-th (0-based) table of this array (``legs``)."""
        return Where(self.source, f"{self.path}[{index}]", index)

    def label(self) -> str:
        """Return the path as shown in messages, with the 1-based leg number for people counting 1..6."""
        text = self.path or "robot file"
        return text if self.leg is None else f"{text} (leg {self.leg + 1})"

    def error(self, code: str, problem: str, *, field: str | None = None) -> RobotConfigError:
        """Build a :class:`RobotConfigError` about this position (or about ``field`` inside it)."""
        return RobotConfigError(
            f"{self.label()}: {problem}", field=field or self.path or None, source=self.source, code=code
        )

    def fail(self) -> Fail:
        """:meth:`error` as ``fail(code, problem)``, for the number readers of :mod:`parapose.files`."""
        return lambda code, problem: self.error(code, problem)


# --- values: reading from the file (to SI) and writing back ---------------------------------------


class Codec(Protocol):
    """How one key's value is checked and converted to SI, and written back to file units."""

    def read(self, value: object, where: Where) -> Any:
        """Check ``value`` as found in the file and convert it to SI."""

    def write(self, value: Any) -> Any:
        """Convert an SI value back to the TOML value of the file."""


@dataclass(frozen=True)
class Numbers:
    """A number (``length=None``) or an array of ``length`` numbers in one unit."""

    unit: Unit
    length: int | None = None

    def read(self, value: object, where: Where) -> float | tuple[float, ...]:
        """Check a finite number (or array of them) and convert it to SI."""
        if self.length is None:
            return read_number(value, self.unit, where.fail())
        return read_numbers(value, self.length, self.unit, where.fail())

    def write(self, value: float | tuple[float, ...]) -> float | list[float]:
        """Convert an SI number (or tuple) back to file units."""
        if isinstance(value, tuple):
            return [self.unit.from_si(float(item)) for item in value]
        return self.unit.from_si(float(value))


@dataclass(frozen=True)
class Text:
    """A string."""

    def read(self, value: object, where: Where) -> str:
        """Check that ``value`` is a string."""
        if not isinstance(value, str):
            raise where.error(
                "wrong_type", f'expected a string, got {describe(value)}; write it in quotes, e.g. "text"'
            )
        return value

    def write(self, value: str) -> str:
        """Return the string as it is."""
        return value


POSE_CODECS: dict[str, Codec] = {"position_mm": Numbers(MM, 3), "orientation_deg": Numbers(DEG, 3)}
"""The keys of a ``[home]`` or ``[tool]`` table."""


ROBOT_KINDS = ("rss", "ups")
"""The robot kinds of ``[robot] kind``: ``"rss"`` (cranks, the default) and ``"ups"`` (struts)."""

LEG_KEYS_BY_KIND: dict[str, tuple[str, ...]] = {
    "rss": (
        "base_joint_mm",
        "platform_joint_mm",
        "theta0_deg",
        "crank_axis",
        "crank_reference",
        "l_z_mm",
        "l_bt_mm",
        "l_at_mm",
        "joint_limits_deg",
        "ik_branch",
    ),
    "ups": (
        "base_joint_mm",
        "platform_joint_mm",
        "strut_offset_mm",
        "stroke_mm",
        "base_cone_limit_deg",
        "platform_cone_limit_deg",
        "base_neutral_axis",
        "platform_neutral_axis",
    ),
}
"""The per-leg keys of each kind (each kind's schema is these, in this order; a test checks)."""


@dataclass(frozen=True)
class Kind:
    """``[robot] kind``: one of :data:`ROBOT_KINDS`."""

    def read(self, value: object, where: Where) -> str:
        """Check the kind name."""
        if value not in ROBOT_KINDS:
            choices = ", ".join(f'"{name}"' for name in ROBOT_KINDS)
            raise where.error(
                "bad_kind", f'unknown robot kind {value!r}; use one of {choices} (default "rss")'
            )
        return str(value)

    def write(self, value: str) -> str:
        """Return the kind name."""
        return value


ROBOT_CODECS: dict[str, Codec] = {"name": Text(), "kind": Kind(), "description": Text()}
"""The keys of the ``[robot]`` table, every kind."""

TOP_KEYS = ("robot", "home", "tool", "defaults", "legs")
"""The top-level tables of a robot file, every kind."""


# --- tables ----------------------------------------------------------------------------------------


def expect_table(value: object, where: Where) -> dict[str, Any]:
    """Return ``value`` if it is a TOML table, else raise ``wrong_type``."""
    if not isinstance(value, dict):
        header = "[[legs]]" if where.leg is not None else f"[{where.path}]"
        raise where.error(
            "wrong_type", f"expected a table, got {describe(value)}; write it as a {header} table"
        )
    return value


def reject_unknown(
    table: Mapping[str, object], where: Where, allowed: Collection[str], other_kind: str | None = None
) -> None:
    """Raise ``unknown_key`` for the first key of ``table`` that is not in ``allowed``, or
    ``other_kind_key`` when it is a per-leg key of the robot kind ``other_kind`` (a file mixing kinds)."""
    for key in table:
        if key not in allowed:
            if other_kind is not None and key in LEG_KEYS_BY_KIND[other_kind]:
                raise where.error(
                    "other_kind_key",
                    f"'{key}' is a key of kind = \"{other_kind}\" robots, not of this file's kind; "
                    f"a leg of this kind has: {', '.join(allowed)}",
                    field=where.key(key).path,
                )
            hint = suggest_key(key, allowed) or f"; remove it, or use one of: {', '.join(allowed)}"
            raise where.error("unknown_key", f"unknown key '{key}'{hint}", field=where.key(key).path)


def read_table(
    value: object, where: Where, codecs: Mapping[str, Codec], other_kind: str | None = None
) -> dict[str, Any]:
    """Check a table against ``codecs`` and return its keys' SI values (only the keys present);
    ``other_kind``: the robot kind whose per-leg keys are refused as such (see :func:`reject_unknown`)."""
    table = expect_table(value, where)
    reject_unknown(table, where, codecs, other_kind)
    return {key: codecs[key].read(item, where.key(key)) for key, item in table.items()}


def missing_key(where: Where, key: str, fix: str) -> RobotConfigError:
    """Build the ``missing_key`` error for ``key`` in the table at ``where``, saying how to ``fix`` it."""
    return where.error("missing_key", f"missing key '{key}'; {fix}", field=where.key(key).path)


def require(table: Mapping[str, Any], where: Where, key: str, fix: str) -> Any:
    """Return ``table[key]``, or raise ``missing_key`` saying how to ``fix`` it."""
    if key not in table:
        raise missing_key(where, key, fix)
    return table[key]


def read_pose(value: object, where: Where) -> tuple[float, ...]:
    """Read a ``[home]`` or ``[tool]`` table as ``(x, y, z, alpha, beta, gamma)``, m and rad."""
    pose = read_table(value, where, POSE_CODECS)
    position = require(pose, where, "position_mm", f"add position_mm = [x, y, z] to [{where.path}]")
    orientation = require(
        pose, where, "orientation_deg", f"add orientation_deg = [alpha, beta, gamma] to [{where.path}]"
    )
    return (*position, *orientation)


def file_refusal(source: str) -> Fail:
    """The refusal of the whole robot file ``source`` (it cannot be read, its TOML does not parse)."""
    return lambda code, message: RobotConfigError(message, source=source, code=code)


def pose_table(pose: tuple[float, ...]) -> dict[str, Any]:
    """Build a ``[home]``/``[tool]`` table in file units from an SI pose."""
    return {
        "position_mm": POSE_CODECS["position_mm"].write(pose[:3]),
        "orientation_deg": POSE_CODECS["orientation_deg"].write(pose[3:]),
    }


@dataclass(frozen=True)
class LegKey:
    """A per-leg key: the spec attribute it fills, its codec and its built-in fallback."""

    attr: str
    codec: Codec
    fallback: Any = None
    """SI value used when neither the leg nor ``[defaults]`` sets the key; ``None``: required."""
    optional: bool = False
    """True: an absent key is ``None`` (not an error)."""


def read_leg_values(
    value: object, where: Where, keys: Mapping[str, LegKey], defaults: Mapping[str, Any], other_kind: str
) -> dict[str, Any]:
    """Read one ``[[legs]]`` table against ``keys``: its values by spec attribute, unset keys from
    ``defaults`` and then the built-in fallbacks; a required key set nowhere is ``missing_key``."""
    own = read_table(value, where, {key: leg_key.codec for key, leg_key in keys.items()}, other_kind)
    resolved = {}
    for key, leg_key in keys.items():
        resolved[leg_key.attr] = own.get(key, defaults.get(key, leg_key.fallback))
        if resolved[leg_key.attr] is None and not leg_key.optional:
            unit = unit_of_key(key).phrase
            raise missing_key(
                where, key, f"set it in this [[legs]] table, or once for all legs in [defaults] ({unit})"
            )
    return resolved


# --- the file of one kind --------------------------------------------------------------------------

_LOADERS = {"rss": "parapose.Robot", "ups": "parapose.StewartRobot"}
"""The class that loads a file of each kind, named in ``wrong_kind`` refusals."""


@dataclass(frozen=True)
class KindSchema:
    """What a robot file of one kind holds: its per-leg keys and the spec classes they fill."""

    kind: str
    """``[robot] kind``: one of :data:`ROBOT_KINDS`."""
    noun: str
    """What the kind is called in messages and in the file's header comment (``"6-UPS robot"``)."""
    leg_keys: Mapping[str, LegKey]
    """The per-leg keys, in file order (``LEG_KEYS_BY_KIND[kind]``)."""
    make_leg: Callable[..., Any]
    """The leg spec class, called with one keyword per :attr:`LegKey.attr`."""
    make_spec: Callable[..., Any]
    """The robot spec class: ``name``, ``description``, ``legs``, ``home``, ``tool``, ``source``."""
    preset_folder: str
    """Sub-folder of ``parapose/robots`` holding this kind's presets (``""``: the folder itself)."""

    @property
    def other_kind(self) -> str:
        """The kind whose per-leg keys this kind refuses as ``other_kind_key``."""
        return next(kind for kind in ROBOT_KINDS if kind != self.kind)

    def codecs(self) -> dict[str, Codec]:
        """The codecs of the per-leg keys (also the keys of ``[defaults]``)."""
        return {key: leg_key.codec for key, leg_key in self.leg_keys.items()}


def _wrong_kind(where: Where, found: str, expected: Collection[str]) -> RobotConfigError:
    wanted = " or ".join(f'kind = "{kind}"' for kind in expected)
    return where.error(
        "wrong_kind",
        f'this file describes a kind = "{found}" robot ({"the default" if found == "rss" else "struts"}); '
        f"load it with {_LOADERS[found]} (or parapose.robot.kinds.load_any_robot, either kind), "
        f"or write {wanted} and that kind's keys (docs/robot-file.md)",
    )


def _read_legs(
    value: object, where: Where, schema: KindSchema, defaults: Mapping[str, Any]
) -> tuple[Any, ...]:
    if not isinstance(value, list):
        raise where.error(
            "wrong_type",
            f"expected an array of tables, got {describe(value)}; write each leg as a [[legs]] table "
            "(double brackets)",
        )
    if len(value) != LEG_COUNT:
        raise where.error(
            "leg_count",
            f"found {len(value)} [[legs]] tables, need exactly {LEG_COUNT} (legs 1..{LEG_COUNT} in order); "
            f"{'add' if len(value) < LEG_COUNT else 'remove'} {abs(LEG_COUNT - len(value))}",
        )
    return tuple(
        schema.make_leg(
            **read_leg_values(item, where.leg_item(index), schema.leg_keys, defaults, schema.other_kind)
        )
        for index, item in enumerate(value)
    )


def parse_robot_text(text: str, source: str, schemas: Mapping[str, KindSchema]) -> Any:
    """Parse and structurally validate a robot file of one of the kinds in ``schemas``.

    Parameters
    ----------
    text : str
        The TOML text (lengths in mm, angles in degrees, ``docs/robot-file.md``).
    source : str
        Where the text came from; put in error messages and in the spec's ``source``.
    schemas : mapping of kind to KindSchema
        The kinds accepted (one for a kind's own reader, every kind for :mod:`.kinds`).

    Returns
    -------
    The spec of the file's kind (``make_spec`` of its schema), SI units.

    Raises
    ------
    RobotConfigError
        ``toml_syntax``, ``unknown_key``, ``missing_key``, ``wrong_type``, ``wrong_length``,
        ``non_finite``, ``leg_count``, ``bad_branch``, ``bad_kind``; ``wrong_kind`` (a kind not in
        ``schemas``); ``other_kind_key`` (a per-leg key of the other kind: a file mixing kinds).
    """
    doc = parse_toml(text, file_refusal(source))
    root = Where(source)
    reject_unknown(doc, root, TOP_KEYS)
    robot_at = root.key("robot")
    robot = read_table(
        require(doc, root, "robot", 'add a [robot] table with name = "..."'), robot_at, ROBOT_CODECS
    )
    kind = robot.get("kind", "rss")
    if kind not in schemas:
        raise _wrong_kind(robot_at.key("kind"), kind, schemas)
    schema = schemas[kind]
    home_fix = "add a [home] table with position_mm = [x, y, z] and orientation_deg = [alpha, beta, gamma]"
    legs_fix = f"add {LEG_COUNT} [[legs]] tables, one per leg, in order 1..{LEG_COUNT}"
    defaults = read_table(doc.get("defaults", {}), root.key("defaults"), schema.codecs(), schema.other_kind)
    return schema.make_spec(
        name=require(robot, robot_at, "name", 'add name = "..." to [robot]'),
        description=robot.get("description", ""),
        home=read_pose(require(doc, root, "home", home_fix), root.key("home")),
        tool=read_pose(doc["tool"], root.key("tool")) if "tool" in doc else None,
        legs=_read_legs(require(doc, root, "legs", legs_fix), root.key("legs"), schema, defaults),
        source=source,
    )


def read_robot_file(path: str | os.PathLike[str], schemas: Mapping[str, KindSchema]) -> Any:
    """Read and validate a robot file of one of the kinds in ``schemas`` (``file_not_found``,
    ``unreadable``, or any code of :func:`parse_robot_text`)."""
    source = str(path)
    names = [name for schema in schemas.values() for name in kind_preset_names(schema)]
    text = read_text(
        path, "robot", file_refusal(source), hint=f", or use a built-in preset ({', '.join(names)})"
    )
    return parse_robot_text(text, source, schemas)


def _preset_files(schema: KindSchema) -> dict[str, Any]:
    folder = resources.files("parapose.robots")
    if schema.preset_folder:
        folder = folder / schema.preset_folder
    return {
        entry.name.removesuffix(".toml"): entry
        for entry in folder.iterdir()
        if entry.name.endswith(".toml") and entry.is_file()
    }


def kind_preset_names(schema: KindSchema) -> list[str]:
    """The names of the built-in robots of one kind, sorted."""
    return sorted(_preset_files(schema))


def load_kind_preset(schema: KindSchema, name: str) -> Any:
    """Load a built-in robot of one kind (``unknown_preset`` listing that kind's names)."""
    presets = _preset_files(schema)
    if name not in presets:
        raise RobotConfigError(
            f"unknown robot preset {name!r}; available presets: {', '.join(sorted(presets))} "
            f"({schema.noun}s; or load your own file with load_robot_file){did_you_mean(str(name), presets)}",
            code="unknown_preset",
        )
    text = presets[name].read_text(encoding="utf-8")
    return parse_robot_text(text, f"preset '{name}'", {schema.kind: schema})


def write_robot_toml(schema: KindSchema, spec: Any) -> str:
    """Write a spec of ``schema``'s kind as TOML (mm, deg), every per-leg value expanded (no
    ``[defaults]``), such that :func:`parse_robot_text` gives it back (except ``source``) to about 1 ulp."""
    doc: dict[str, Any] = {
        "robot": {"name": spec.name, "kind": schema.kind, "description": spec.description},
        "home": pose_table(spec.home),
    }
    if spec.tool is not None:
        doc["tool"] = pose_table(spec.tool)
    doc["legs"] = [
        {
            key: leg_key.codec.write(getattr(leg, leg_key.attr))
            for key, leg_key in schema.leg_keys.items()
            if getattr(leg, leg_key.attr) is not None
        }
        for leg in spec.legs
    ]
    header = f"# {schema.noun} description for parapose: lengths in mm, angles in degrees.\n\n"
    return header + tomli_w.dumps(doc)


def schema_toml_key(schema: KindSchema, core_field: str) -> str:
    """The robot-file key of a core ``ModelField`` name (``"l_at"`` -> ``"l_at_mm"``, ``"stroke"`` ->
    ``"stroke_mm"``), ``home`` and ``tool`` as they are.

    Raises
    ------
    ValueError
        If ``core_field`` is not a field of this kind.
    """
    keys = {stem(key): key for key in schema.leg_keys} | {"home": "home", "tool": "tool"}
    if core_field not in keys:
        raise ValueError(
            f"unknown core field {core_field!r} of a {schema.noun}; expected one of {', '.join(keys)}"
        )
    return keys[core_field]
