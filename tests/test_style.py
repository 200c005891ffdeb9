"""The code base stays lint-clean (ruff, configured in pyproject.toml)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_is_clean():
    if importlib.util.find_spec("ruff") is None:
        pytest.skip("ruff is not installed (pip install '.[test]')")
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "--quiet", str(ROOT)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_every_package_is_installed():
    """pyproject.toml lists the packages explicitly (robots/ is mapped in as package data):
    a new subpackage must be listed, or an installed copy would miss it."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "smcpin").rglob("__init__.py")}
    laws = (ROOT / "controllers").rglob("__init__.py")
    found |= {".".join(("smcpin", *p.parent.relative_to(ROOT).parts)) for p in laws}
    assert found <= listed, f"not installed: {sorted(found - listed)}"
