"""Shared fixtures: robots are loaded once per test session (loading parses URDFs)."""

from __future__ import annotations

import numpy as np
import pytest

import smcpin


@pytest.fixture(scope="session")
def lee() -> smcpin.Robot:
    return smcpin.load_robot("lee1991")


@pytest.fixture(scope="session")
def ferrara() -> smcpin.Robot:
    return smcpin.load_robot("ferrara2007")


@pytest.fixture(scope="session")
def panda() -> smcpin.Robot:
    return smcpin.load_robot("panda")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)
