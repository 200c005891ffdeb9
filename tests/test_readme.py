"""The Python examples of the README and of the documentation pages run as written (a user
copies them): every ```python block, a page's blocks in order in one namespace."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import smcpin

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
#: the documentation pages that hold Python examples
PAGES = sorted(p for p in DOCS.rglob("*.md") if "```python\n" in p.read_text())


def python_blocks(path: Path) -> list[str]:
    """The ```python blocks of a Markdown file (fenced at the start of a line)."""
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), flags=re.S | re.M)


def run_blocks(path: Path) -> dict:
    """Execute the page's blocks in order in one namespace; return it."""
    namespace: dict = {}
    for block in python_blocks(path):
        exec(compile(block, str(path), "exec"), namespace)
    return namespace


def check_quickstart(namespace: dict, folder: Path) -> None:
    """What the quickstart promises: the case-3 run saved, one completed Result per rollout."""
    assert (folder / "ctm_case3.npz").is_file()
    assert smcpin.load_result(folder / "ctm_case3.npz").status == "completed"
    assert len(namespace["results"]) == 4 and all(r.status == "completed" for r in namespace["results"])


def test_the_readmes_python_runs(tmp_path, monkeypatch):
    assert len(python_blocks(README)) >= 2  # the quickstart and the rollouts
    monkeypatch.chdir(tmp_path)  # the quickstart saves a file
    check_quickstart(run_blocks(README), tmp_path)


def test_the_examples_are_where_the_docs_say():
    names = {p.relative_to(DOCS).as_posix() for p in PAGES}
    assert {"index.md", "writing-a-law.md"} <= names
    assert len(python_blocks(README)) + sum(len(python_blocks(p)) for p in PAGES) >= 3


@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(DOCS).as_posix() for p in PAGES])
def test_the_docs_python_runs(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    namespace = run_blocks(page)
    name = page.relative_to(DOCS).as_posix()
    if name == "index.md":
        check_quickstart(namespace, tmp_path)
    if name == "writing-a-law.md":
        # the law of "Writing a law" tracks: gravity is cancelled, the PD does the rest
        result = smcpin.simulate("lee1991", namespace["PDGravity"](), duration=1.0)
        assert result.status == "completed" and max(result.metrics()["error_max"]) < 5e-3
        np.testing.assert_allclose(result.signals["e"], result.error, atol=1e-15)
        # batched over payloads it does not know, its error grows with the payload
        errors = [max(r.metrics()["error_max"]) for r in namespace["results"]]
        assert errors == sorted(errors) and all(r.status == "completed" for r in namespace["results"])
