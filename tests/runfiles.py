"""Run-file text for the tests: the sections every run test shares and what each adds.

The common part is the thesis's experiment: the ``thesis`` robot, its ``thesis-pi`` controller, the
``thesis-experiment`` trajectory (``docs/run-file.md``)."""

from __future__ import annotations


def thesis_run(duration_s: float, *, name: str = "t", sections: str = "") -> str:
    """A run file's text: ``[experiment] name``, the ``thesis`` robot with ``thesis-pi`` on
    ``thesis-experiment`` for ``duration_s`` s, then ``sections`` (further TOML tables: the tracker,
    the actuators, the loop, ...)."""
    return f"""
[experiment]
name = "{name}"
[robot]
model = "thesis"
[controller]
use = "thesis-pi"
[trajectory]
thesis = "thesis-experiment"
duration_s = {duration_s}
{sections.lstrip(chr(10))}"""
