"""The documentation: every public name has a docstring, the generated pages cover what they
document, and the pages and figures are those the site builds from.

The site itself is built with ``mkdocs build --strict`` in CI (``.ci/run``); these tests check
what the build relies on without building it.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import importlib.util
import inspect
import pkgutil
import re
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

import smcpin
import smcpin.controllers
import smcpin.experiments

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PACKAGES = (smcpin, smcpin.controllers, smcpin.experiments)


def public_modules() -> list[ModuleType]:
    """The public packages and their public (non-underscore) modules."""
    modules: list[ModuleType] = []
    for package in PACKAGES:
        modules.append(package)
        for info in pkgutil.iter_modules(package.__path__):
            if not info.name.startswith("_") and not info.ispkg:
                modules.append(importlib.import_module(f"{package.__name__}.{info.name}"))
    return modules


def _own_docstring(cls: type) -> str:
    """A class's own docstring; '' for none, or for the signature a dataclass writes in its place."""
    doc = cls.__dict__.get("__doc__") or ""
    if dataclasses.is_dataclass(cls) and doc.startswith(f"{cls.__name__}("):
        return ""
    return doc.strip()


def _members(cls: type) -> list[tuple[str, Any]]:
    """The public methods and properties a class defines itself (inherited ones are its bases')."""
    out = []
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(value, staticmethod | classmethod):
            out.append((name, value.__func__))
        elif inspect.isfunction(value) or isinstance(value, property):
            out.append((name, getattr(cls, name) if not isinstance(value, property) else value))
    return out


def undocumented() -> list[str]:
    """Every public name without a docstring: the modules, the names of ``__all__``, and the
    classes, functions, methods and properties each public module defines. An override may
    inherit its base's docstring (as ``help()`` shows it, and the API reference does)."""
    missing = []
    for module in public_modules():
        where = module.__name__
        if not (module.__doc__ or "").strip():
            missing.append(f"{where} (module)")
        exported = [getattr(module, name) for name in getattr(module, "__all__", ()) if not name.startswith("__")]
        defined = [
            obj
            for name, obj in vars(module).items()
            if not name.startswith("_")
            and (inspect.isclass(obj) or inspect.isfunction(obj))
            and obj.__module__ == where
        ]
        for obj in [*exported, *defined]:
            if inspect.isclass(obj):
                if not _own_docstring(obj):
                    missing.append(f"{obj.__module__}.{obj.__qualname__} (class)")
                for name, member in _members(obj):
                    if not (inspect.getdoc(member) or "").strip():
                        missing.append(f"{obj.__module__}.{obj.__qualname__}.{name}")
            elif inspect.isfunction(obj) and not (obj.__doc__ or "").strip():
                missing.append(f"{obj.__module__}.{obj.__qualname__}")
    return sorted(set(missing))


def test_every_public_name_has_a_docstring():
    assert len(public_modules()) > 30  # the walk found the modules
    missing = undocumented()
    assert not missing, "public names without a docstring:\n" + "\n".join(missing)


def test_the_walk_finds_a_missing_docstring():
    class Bare:
        def method(self) -> None:
            pass

    assert [name for name, _ in _members(Bare)] == ["method"]
    assert not _own_docstring(Bare) and not inspect.getdoc(Bare.method)

    @dataclasses.dataclass
    class Fields:
        x: int = 0

    assert not _own_docstring(Fields)  # the dataclass's generated signature is not a docstring


def _load(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"smcpin_docs_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def hooks() -> ModuleType:
    return _load(DOCS / "hooks.py")


def test_the_cli_reference_has_every_command_and_option(hooks):
    from smcpin.cli import build_parser

    page = (DOCS / "cli.md").read_text()
    assert page.count(hooks.MARKER) == 1
    text = hooks.on_page_markdown(page, page=None, config=None, files=None)
    assert hooks.MARKER not in text
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert {"simulate", "reproduce", "sweep", "matrix", "play", "plot", "bench", "robots", "controllers"} <= set(
        commands
    )
    for name, sub in commands.items():
        assert f"## `smcpin {name}`" in text
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):  # -h: in the usage line alone
                continue
            for option in action.option_strings:
                assert f"`{option}" in text or f", {option}" in text, (name, option)
            if not action.option_strings and action.dest != "help":
                assert f"- `{action.metavar or action.dest}`" in text, (name, action.dest)
    # the usage lines are argparse's own
    assert "usage: smcpin simulate [-h]" in text


def test_the_cli_reference_follows_the_parser(hooks):
    parser = argparse.ArgumentParser(prog="tool", description="A tool.")
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run *it* <now>")
    run.add_argument("path", help="a file")
    run.add_argument("--rate", type=float, default=2.5, help="samples per second")
    run.add_argument("--tag", action="append", default=[], help="a label")
    run.add_argument("--mode", choices=["a", "b"], required=True, help="how")
    text = hooks.cli_reference(parser)
    assert "## `tool run`" in text and "run \\*it\\* &lt;now&gt;" in text
    assert "- `path`: a file" in text
    assert "- `--rate RATE`: samples per second (default `2.5`)" in text
    assert "- `--tag TAG`: a label (repeatable)" in text
    assert "- `--mode {a,b}`: how (required)" in text


def test_the_equations_are_written_as_mathml_with_no_script(hooks):
    """The site shows its equations as MathML written when it is built: an equation of a
    page's HTML becomes a <math> element (a display one a block), the TeX's escapes read
    back; a formula the converter cannot read fails the build naming it; and no page loads
    a script from the network."""
    inline = '<p>so <span class="arithmatex">\\(e = q_r - q\\)</span> and</p>'
    text = hooks.on_page_content(inline, page=None, config=None, files=None)
    assert 'class="arithmatex"' not in text and text.startswith("<p>so <math") and text.endswith("</math> and</p>")
    assert 'display="inline"' in text and "<mi>e</mi>" in text and "<msub>" in text
    block = '<div class="arithmatex">\\[\\begin{align*} a &amp;= b &amp;&amp; (1) \\end{align*}\\]</div>'
    text = hooks.on_page_content(block, page=None, config=None, files=None)
    assert 'display="block"' in text and "<mtable" in text and "&amp;" not in text  # aligned at the =
    with pytest.raises(ValueError, match=r"cannot write the equation .*x\^"):
        hooks.on_page_content('<span class="arithmatex">\\(x^\\)</span>', page=None, config=None, files=None)
    config = (ROOT / "mkdocs.yml").read_text()
    assert not re.findall(r"^\s*-\s*(?:https?:)?//", config, re.M), "a script or style sheet from the network"


def test_the_export_tables_link_every_exported_name(hooks):
    for package in (smcpin, smcpin.controllers):
        text = hooks.exports_reference(package.__name__)
        for name in package.__all__:
            if not name.startswith("__"):
                assert f"[`{name}`][" in text, (package.__name__, name)
    text = hooks.exports_reference("smcpin.controllers")
    assert "[`Controller`][smcpin.controllers.base.Controller]" in text
    assert "::: smcpin.controllers.make_controller" in text  # defined in the package: documented there


def test_the_api_reference_covers_every_public_module():
    documented = set()
    for page in (DOCS / "api").glob("*.md"):
        documented |= set(re.findall(r"^::: ([\w.]+)", page.read_text(), flags=re.M))
    for identifier in documented:
        importlib.import_module(identifier)  # every directive names a module
    missing = {m.__name__ for m in public_modules()} - documented
    assert not missing, f"public modules without an API page (docs/api/, and mkdocs.yml's nav): {sorted(missing)}"


def test_the_griffe_extension_reads_the_laws_and_their_markup():
    griffe = pytest.importorskip("griffe")
    extension = _load(DOCS / "griffe_smcpin.py")
    loader = griffe.GriffeLoader(
        extensions=griffe.load_extensions(extension.SmcpinDocs()),
        search_paths=[str(ROOT)],
        docstring_parser=griffe.Parser.google,
    )
    package = loader.load("smcpin")
    base = package["controllers.base.Controller"]
    assert base.docstring is not None and "rollout columns" in base.docstring.value
    lee = package["controllers.lee_smc"].docstring.value
    assert "$$" in lee and "\\begin{align*}" in lee and ".. math::" not in lee  # a display equation
    assert '<autoref identifier="smcpin.controllers.lee_smc.lemma1" optional>' in lee  # :func:`lemma1`
    assert ":func:" not in lee
    kp = package["controllers.lee_smc.LeeSMCParams.Kp"]
    assert kp.docstring is not None and kp.docstring.value.startswith("[1/s^2]")  # the units comment


def _pages_and_readme() -> list[Path]:
    return [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]


def test_every_page_is_in_the_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    for page in DOCS.rglob("*.md"):
        assert f": {page.relative_to(DOCS).as_posix()}" in nav, page


def test_the_figures_are_small_and_used():
    text = "\n".join(p.read_text() for p in _pages_and_readme())
    figures = sorted((DOCS / "figures").rglob("*.png"))
    assert len(figures) >= 26  # the three papers' figures and the recording
    for figure in figures:
        assert figure.stat().st_size < 200_000, figure
        assert figure.relative_to(DOCS).as_posix() in text, f"{figure} is not shown on any page"


def test_the_docs_cite_the_papers_not_the_developers_notes():
    for page in _pages_and_readme():
        assert "SPEC.md" not in page.read_text(), page
    for module in public_modules():
        for name, obj in [("", module), *vars(module).items()]:
            if getattr(obj, "__module__", module.__name__) == module.__name__:
                assert "SPEC.md" not in (getattr(obj, "__doc__", None) or ""), (module.__name__, name)
