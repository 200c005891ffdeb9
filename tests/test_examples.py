"""Every example runs headless (as a user would run it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_headless(path, tmp_path):
    proc = subprocess.run(
        [sys.executable, str(path), "--headless", "--save", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip()
    assert any(tmp_path.glob("*.npz"))


def test_there_are_examples():
    assert EXAMPLES
