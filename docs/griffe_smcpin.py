"""Griffe extension for the API reference: where smcpin's laws live, and its docstrings' markup.

- ``smcpin.controllers`` is installed from the repository's ``controllers/`` folder
  (``[tool.setuptools.package-dir]`` in pyproject.toml), so a static reading of ``smcpin/``
  does not find it: the extension reads that folder as the subpackage ``smcpin.controllers``.
- The docstrings are written for Python's ``help()`` in reST: roles (``:func:`simulate```,
  ``:class:`~smcpin.nominal.NominalModel```) and ``.. math::`` blocks. The extension turns a
  role into a code span, linked to its target where the target is part of smcpin (a name
  is looked up as Python would from where the docstring is: its class, its module, the
  package), and a math block into a display equation for MathJax.

The docstrings themselves are not changed; only what the site renders from them.
"""

from __future__ import annotations

import io
import re
import tokenize
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import griffe

ROOT = Path(__file__).resolve().parents[1]
LAWS = ROOT / "controllers"

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|attr|mod|data|exc|obj|const):`(?P<tilde>~?)(?P<text>[^`]+)`")
_EXPLICIT = re.compile(r"^(?P<title>.+?)\s*<(?P<target>[^>]+)>$")


class SmcpinDocs(griffe.Extension):
    """Reads ``controllers/`` as ``smcpin.controllers`` and renders the docstrings' reST markup."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        if pkg.name != "smcpin":
            return
        if "controllers" not in pkg.members and (LAWS / "__init__.py").is_file():
            laws = _visit(loader, "controllers", LAWS / "__init__.py", pkg)
            for path in sorted(LAWS.glob("*.py")):
                if path.name != "__init__.py":
                    _visit(loader, path.stem, path, laws)
            loader.expand_exports(laws)
        objects = list(_objects(pkg))
        for obj in objects:
            if obj.is_attribute and obj.docstring is None:
                comment = _comment(obj, loader)
                if comment:
                    obj.docstring = griffe.Docstring(comment, parent=obj)
            if obj.docstring is not None:
                obj.docstring.value = render(obj.docstring.value, obj, pkg)
        for obj in objects:  # an override without a docstring shows its base's, as help() does
            if obj.docstring is None and obj.parent is not None and obj.parent.is_class:
                inherited = _inherited_docstring(obj)
                if inherited is not None:
                    obj.docstring = griffe.Docstring(inherited, parent=obj)


def render(text: str, obj: griffe.Object, package: griffe.Module) -> str:
    """``text``, a docstring of ``obj`` in ``package``, with its reST roles and math blocks in
    the site's markup."""
    scopes = [s.path for s in _scopes(obj)]

    def role(match: re.Match[str]) -> str:
        text = match["text"].strip()
        explicit = _EXPLICIT.match(text)
        target = (explicit["target"] if explicit else text).lstrip("~.").removesuffix("()")
        if explicit:
            title = explicit["title"]
        elif match["tilde"]:
            title = target.rsplit(".", 1)[-1]
        else:
            title = text.lstrip(".")
        for candidate in (target, *(f"{scope}.{target}" for scope in scopes)):
            found = _find(package, candidate)
            if found is not None:
                return f'<autoref identifier="{found}" optional><code>{title}</code></autoref>'
        return f"<code>{title}</code>"

    return _ROLE.sub(role, _math_blocks(text))


def _math_blocks(text: str) -> str:
    """Each ``.. math::`` block (the directive, then its indented lines) as a ``$$`` display."""
    lines = text.splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        i += 1
        if line.strip() != ".. math::":
            out.append(line)
            continue
        indent = len(line) - len(line.lstrip())
        if out and out[-1].strip():
            out.append("")
        body: list[str] = []
        while i < len(lines) and (not lines[i].strip() or len(lines[i]) - len(lines[i].lstrip()) > indent):
            body.append(lines[i].strip())
            i += 1
        equations = "\n".join(b for b in body if b)
        if "&" in equations or "\\\\" in equations:
            equations = f"\\begin{{align*}}\n{equations}\n\\end{{align*}}"
        out += [line[:indent] + "$$", *(line[:indent] + e for e in equations.splitlines()), line[:indent] + "$$", ""]
    return "\n".join(out)


def _scopes(obj: griffe.Object) -> Iterator[griffe.Object]:
    """Where a relative name in ``obj``'s docstring is looked up: the object itself, its
    enclosing classes and modules, innermost first."""
    scope: griffe.Object | None = obj
    while scope is not None:
        if scope.is_class or scope.is_module:
            yield scope
        scope = scope.parent


def _find(package: griffe.Module, path: str) -> str | None:
    """The canonical path of the object ``path`` names in ``package`` (None: not there)."""
    head, _, rest = path.partition(".")
    if head != package.name:
        return None
    obj: Any = package
    try:
        for part in rest.split(".") if rest else ():
            obj = obj.members[part]
        return str(obj.canonical_path)
    except (KeyError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None


def _comment(attr: griffe.Object, loader: griffe.GriffeLoader) -> str:
    """What the source says of an attribute in comments: the ``#:`` lines above it, else the
    comment that ends its statement (the units beside a gain: ``Kp: float = 400.0  # [1/s^2]``)."""
    path = attr.filepath
    lines = loader.lines_collection[path] if isinstance(path, Path) and path in loader.lines_collection else None
    if not lines or attr.lineno is None:
        return ""
    above: list[str] = []
    k = attr.lineno - 2
    while k >= 0 and lines[k].strip().startswith("#:"):
        above.insert(0, lines[k].strip()[2:].strip())
        k -= 1
    if above:
        return " ".join(above)
    statement = "\n".join(lines[attr.lineno - 1 : attr.endlineno or attr.lineno]) + "\n"
    try:
        tokens = list(tokenize.generate_tokens(io.StringIO(statement).readline))
    except (tokenize.TokenError, SyntaxError, IndentationError):
        return ""
    comments = [t.string.lstrip("#").strip() for t in tokens if t.type == tokenize.COMMENT]
    return " ".join(c for c in comments if c and not c.startswith(("type:", "noqa", "pragma")))


def _inherited_docstring(member: griffe.Object) -> str | None:
    """The docstring of the member of the same name in the nearest base class that has one."""
    try:
        bases = member.parent.mro()  # type: ignore[union-attr]
    except Exception:  # a base outside the package, or one that does not resolve
        return None
    for base in bases:
        other = base.members.get(member.name)
        if other is not None and other.docstring is not None:
            return str(other.docstring.value)
    return None


def _objects(obj: griffe.Object) -> Iterator[griffe.Object]:
    """``obj`` and every object defined in it (aliases, which are documented where they are
    defined, excluded)."""
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _objects(member)  # type: ignore[arg-type]


def _visit(loader: griffe.GriffeLoader, name: str, path: Path, parent: griffe.Module) -> griffe.Module:
    """Read one module of ``controllers/`` statically, as the loader reads the rest."""
    code = path.read_text(encoding="utf-8")
    loader.lines_collection[path] = code.splitlines()
    module = griffe.visit(
        name,
        filepath=path,
        code=code,
        extensions=loader.extensions,
        parent=parent,
        docstring_parser=loader.docstring_parser,
        docstring_options=loader.docstring_options,
        lines_collection=loader.lines_collection,
        modules_collection=loader.modules_collection,
    )
    parent.set_member(name, module)
    return module
