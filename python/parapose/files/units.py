"""Units as files write them (in a key's or a column's name: ``latency_ms``, ``x_mm``) and their
exact conversions to SI and back.

A unit that is a power-of-ten part of the SI unit converts by dividing (``118.5 mm / 1000`` gives
``0.1185 m`` correctly rounded, which multiplying by ``1e-3`` does not); degrees convert as
:func:`math.radians` and :func:`math.degrees` do (the same products of doubles as NumPy's
``radians``/``degrees`` and Rust's ``to_radians``). The conversions take a float or an ndarray.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DEG",
    "DEG_S",
    "DEG_S2",
    "DEG_S3",
    "HZ",
    "MM",
    "MM2",
    "MM_S",
    "MM_S2",
    "MM_S3",
    "MRAD",
    "MRAD2",
    "MS",
    "ONE",
    "PERCENT",
    "RAD",
    "UNITS_OF",
    "US",
    "M",
    "S",
    "Unit",
    "V",
    "stem",
]

Value = TypeVar("Value", float, NDArray[np.float64])

_DEG_TO_RAD = math.pi / 180.0
"""CPython's ``degToRad`` (``math.radians``) and NumPy's ``NPY_PI / 180``."""
_RAD_TO_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class Unit:
    """A file unit and its conversions: SI value = file value ``/ per_si``, or ``* DEG_TO_RAD`` for
    an angle in degrees.

    Attributes
    ----------
    symbol : str
        As written in a key or shown in messages: ``"mm"``, ``"deg"``, ``"%"``; ``""`` dimensionless.
    quantity : str
        What it measures: ``"length"``, ``"angle"``, ``"time"`` …; ``""`` dimensionless.
    per_si : float
        How many of this unit make one SI unit (``1000`` for mm); unused for degrees.
    degrees : bool
        Whether the unit is the degree (of an angle or an angular rate).
    wording : str
        How a message names the unit when that is not "in <symbol>" (``"lengths are given in mm"``).
    """

    symbol: str
    quantity: str = ""
    per_si: float = 1.0
    degrees: bool = False
    wording: str = ""

    def to_si(self, value: Value) -> Value:
        """The SI value of ``value`` in this unit (a float or an ndarray)."""
        if self.degrees:
            return value * _DEG_TO_RAD
        return value if self.per_si == 1.0 else value / self.per_si

    def from_si(self, value: Value) -> Value:
        """The value in this unit of the SI ``value`` (a float or an ndarray)."""
        if self.degrees:
            return value * _RAD_TO_DEG
        return value if self.per_si == 1.0 else value * self.per_si

    @property
    def phrase(self) -> str:
        """How a message names the unit: ``"lengths are given in mm"``, ``"in ms"``,
        ``"this value is dimensionless"``."""
        if self.wording:
            return self.wording
        return f"in {self.symbol}" if self.symbol else "this value is dimensionless"


ONE = Unit("")
S = Unit("s", "time")
MS = Unit("ms", "time", 1e3)
US = Unit("µs", "time", 1e6)
HZ = Unit("Hz", "frequency")
M = Unit("m", "length")
MM = Unit("mm", "length", 1e3, wording="lengths are given in mm")
MM2 = Unit("mm²", "variance", 1e6)
RAD = Unit("rad", "angle")
MRAD = Unit("mrad", "angle", 1e3)
MRAD2 = Unit("mrad²", "variance", 1e6)
DEG = Unit("deg", "angle", degrees=True, wording="angles are given in degrees")
PERCENT = Unit("%", "fraction", 100.0)
V = Unit("V", "voltage")
MM_S = Unit("mm/s", "speed", 1e3)
MM_S2 = Unit("mm/s²", "acceleration", 1e3)
MM_S3 = Unit("mm/s³", "jerk", 1e3)
DEG_S = Unit("deg/s", "angular speed", degrees=True)
DEG_S2 = Unit("deg/s²", "angular acceleration", degrees=True)
DEG_S3 = Unit("deg/s³", "angular jerk", degrees=True)

UNITS_OF: Mapping[str, Mapping[str, Unit]] = {
    "length": {"mm": MM, "m": M},
    "angle": {"deg": DEG, "rad": RAD},
    "time": {"s": S},
}
"""The units a CSV column or a key of a quantity may be written in, by their suffix."""

_SUFFIXES = ("_mm", "_cm", "_m", "_deg", "_rad")
"""Unit suffixes of keys: the files' own and the ones people try instead."""


def stem(key: str) -> str:
    """``key`` without its unit suffix (``"l_at_mm"`` -> ``"l_at"``)."""
    for suffix in _SUFFIXES:
        if key.endswith(suffix):
            return key[: -len(suffix)]
    return key
