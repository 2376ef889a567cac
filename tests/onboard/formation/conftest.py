"""Gain designs are cvxpy solves (0.01-1.5 s each): solve each shipped shape once
per test session and share it."""
from __future__ import annotations

import functools

import pytest

from onboard.formation.gain_design import design_gains
from onboard.formation.shapes import load_shape


@functools.lru_cache(maxsize=None)
def _design(name: str):
    return design_gains(load_shape(name))


@pytest.fixture(scope="session")
def design_for():
    return _design
