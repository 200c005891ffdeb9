"""The README's Python examples run as written (a user copies them)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

import smcpin

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readmes_python_runs(tmp_path, monkeypatch):
    blocks = _blocks()
    assert len(blocks) >= 3
    monkeypatch.chdir(tmp_path)  # the quickstart saves a file
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)
    assert (tmp_path / "ctm_case3.npz").is_file()
    assert len(namespace["results"]) == 4 and all(r.status == "completed" for r in namespace["results"])
    # the law of "Writing a law" tracks: gravity is cancelled, the PD does the rest
    result = smcpin.simulate("lee1991", namespace["PDGravity"](), duration=1.0)
    assert result.status == "completed" and max(result.metrics()["error_max"]) < 5e-3
    np.testing.assert_allclose(result.signals["e"], result.error, atol=1e-15)
