"""Shared fixtures: robots are loaded once per test session (loading parses URDFs)."""

from __future__ import annotations

import os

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


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Browser tests skip where there is no browser, except in CI, where that is a failure."""
    from browser import missing

    why = missing()
    if not why:
        return
    for item in items:
        if "browser" in item.keywords:
            if os.environ.get("CI"):  # a skipped browser test in CI would hide a broken viewer
                item.add_marker(pytest.mark.usefixtures("_fail_without_browser"))
            else:
                item.add_marker(pytest.mark.skip(reason=why))


@pytest.fixture
def _fail_without_browser() -> None:
    from browser import missing

    pytest.fail(f"CI must run the browser tests: {missing()}")
