"""The package's public names: each one that ``parapose.__all__`` lists resolves (they load on first
use), and ``import parapose`` alone imports nothing heavy (the command line starts at once)."""

from __future__ import annotations

import subprocess
import sys
import types

import pytest

import parapose


@pytest.mark.parametrize("name", parapose.__all__)
def test_every_public_name_resolves(name: str) -> None:
    value = getattr(parapose, name)
    assert value is not None
    if not isinstance(value, (types.ModuleType, str)):
        assert value.__module__.startswith("parapose"), value


def test_an_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'Robott'"):
        _ = parapose.Robott  # type: ignore[attr-defined]


def test_dir_lists_the_public_names() -> None:
    assert set(parapose.__all__) <= set(dir(parapose))


def test_import_parapose_alone_loads_neither_numpy_nor_the_extension() -> None:
    probe = "import sys, parapose; print(sorted({'numpy', 'parapose._core'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
