"""Shared test configuration: a deterministic hypothesis profile and the `thesis` robot."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

import parapose

# Deterministic property tests: the same examples on every run and machine (docs/design.md §10, fixed
# seeds) and no example database; no per-example deadline, so that a slow CI machine cannot turn a
# pass into a flaky failure.
settings.register_profile(
    "parapose",
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=150,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("parapose")


@pytest.fixture(scope="session")
def thesis() -> parapose.Robot:
    """The ``thesis`` preset robot (immutable, shared by all tests)."""
    return parapose.Robot.preset("thesis")
