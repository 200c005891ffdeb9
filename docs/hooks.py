"""MkDocs hooks of the documentation site: the pages generated from the code when the site
is built, so that they cannot drift from it.

- The command-line reference (``docs/cli.md``), from the parser the ``smcpin`` command
  itself uses (``smcpin.cli.build_parser()``): the page holds :data:`MARKER`, which
  :func:`on_page_markdown` replaces with :func:`cli_reference`.
- A package's exports (``docs/api/index.md`` for ``smcpin``, ``docs/api/controllers.md``):
  ``<!-- smcpin: exports PACKAGE -->`` becomes :func:`exports_reference`, a table of every
  name of the package's ``__all__`` linked to the page that documents it, and the API
  reference of what the package defines itself.
- The equations (``\\( ... \\)`` and ``\\[ ... \\]``, which ``pymdownx.arithmatex`` marks):
  :func:`on_page_content` writes each as MathML when the site is built (latex2mathml), so a
  page shows its equations with no script and no network (browsers render MathML).
"""

from __future__ import annotations

import argparse
import functools
import html
import importlib
import inspect
import re
from collections.abc import Iterator
from types import ModuleType
from typing import Any

#: the line of ``docs/cli.md`` replaced by the generated reference
MARKER = "<!-- smcpin: cli reference -->"
_SENTENCE_END = re.compile(r"(?<=[a-z0-9)`])\.\s+(?=[A-Z])")
_CODE = re.compile(r"(`+[^`]*`+)")
_ROLE = re.compile(r":(?:py:)?[a-z]+:`(?P<tilde>~?)(?P<target>[^`]+)`")
EXPORTS = re.compile(r"<!-- smcpin: exports (?P<package>[\w.]+) -->")
#: the width of the usage blocks (as argparse would wrap them on a terminal this wide)
USAGE_WIDTH = 78

#: an equation as pymdownx.arithmatex (generic mode) leaves it in the page's HTML
MATH = re.compile(r'<(?P<tag>span|div) class="arithmatex">(?P<tex>.*?)</(?P=tag)>', re.S)

_MARKDOWN_SPECIAL = str.maketrans({**{c: f"\\{c}" for c in "\\`*_[]|"}, "<": "&lt;", ">": "&gt;"})


def on_page_markdown(markdown: str, *, page: Any, config: Any, files: Any) -> str:
    """MkDocs event: put the generated reference in place of the marker (any page holding it)."""
    if MARKER in markdown:
        markdown = markdown.replace(MARKER, cli_reference())
    return EXPORTS.sub(lambda match: exports_reference(match["package"]), markdown)


def on_page_content(content: str, *, page: Any, config: Any, files: Any) -> str:
    """MkDocs event: each equation of the page's HTML as MathML (:func:`mathml`)."""
    return MATH.sub(lambda match: mathml(html.unescape(match["tex"]), block=match["tag"] == "div"), content)


def mathml(tex: str, block: bool = False) -> str:
    """One equation, ``\\(x\\)`` or ``\\[x\\]`` (its TeX), as a MathML element. A formula
    the converter cannot read fails the build with the page's TeX, not a page without it."""
    from latex2mathml.converter import convert

    body = tex.strip()
    if body[:2] in ("\\(", "\\[") and body[-2:] in ("\\)", "\\]"):
        body = body[2:-2]
    try:
        return str(convert(body, display="block" if block else "inline"))
    except Exception as err:  # the converter raises its own exception kinds
        raise ValueError(f"cannot write the equation {tex!r} as MathML: {err}") from err


def exports_reference(package: str) -> str:
    """Markdown for the API page of ``package``: a table of the names its ``__all__`` exports,
    each with the first line of its docstring and a link to where it is documented (the
    module that defines it), then mkdocstrings directives for the public names the package
    defines itself."""
    module = importlib.import_module(package)
    rows = ["| name | what it is |", "|---|---|"]
    own: list[str] = []
    for name in module.__all__:
        if name.startswith("__"):  # __version__
            continue
        obj = getattr(module, name)
        home = getattr(obj, "__module__", None) if inspect.isclass(obj) or inspect.isfunction(obj) else None
        if home is None or home == package:
            own.append(name)
            rows.append(f"| [`{name}`][{package}.{name}] | {_summary(obj, module, name)} |")
        else:
            rows.append(f"| [`{name}`][{home}.{obj.__qualname__}] | {_summary(obj, module, name)} (`{home}`) |")
    own += [
        name
        for name, obj in vars(module).items()
        if not name.startswith("_")
        and name not in own
        and (inspect.isfunction(obj) or inspect.isclass(obj))
        and obj.__module__ == package
    ]
    parts = ["\n".join(rows), ""]
    if own:
        parts.append(f"## Defined in `{package}`\n")
        parts += [f"::: {package}.{name}\n    options:\n      heading_level: 3\n" for name in own]
    return "\n".join(parts)


def _summary(obj: Any, module: ModuleType, name: str) -> str:
    """The first sentence of ``obj``'s docstring, its reST roles as code; for a plain value,
    the ``#:`` comment above its assignment in ``module`` (else its type)."""
    if inspect.isclass(obj) or inspect.isfunction(obj):
        doc = inspect.getdoc(obj) or ""
    else:
        above = re.search(rf"((?:^#:.*\n)+)^{re.escape(name)}\b", inspect.getsource(module), flags=re.M)
        doc = " ".join(line[2:].strip() for line in above[1].splitlines()) if above else f"a `{type(obj).__name__}`"
    paragraph = " ".join(doc.split("\n\n", 1)[0].split())
    sentence = _SENTENCE_END.split(paragraph, maxsplit=1)[0].rstrip(".")
    sentence = _ROLE.sub(lambda m: f"`{m['target'].rsplit('.', 1)[-1] if m['tilde'] else m['target']}`", sentence)
    # a table cell: a pipe outside code would end it (inside code it is safe)
    return "".join(part if part.startswith("`") else part.replace("|", "\\|") for part in _CODE.split(sentence))


def cli_reference(parser: argparse.ArgumentParser | None = None) -> str:
    """The reference of every command of ``parser`` (default: ``smcpin``'s) as Markdown: per
    command its summary, its usage as argparse prints it, and each argument with its help."""
    if parser is None:
        from smcpin.cli import build_parser

        parser = build_parser()
    parts = [_usage(parser), parser.description or "", "", "| command | what it does |", "|---|---|"]
    commands = list(_subcommands(parser))
    for name, summary, _ in commands:
        parts.append(f"| [`{parser.prog} {name}`](#{parser.prog}-{name}) | {_text(summary)} |")
    parts.append("")
    parts += _arguments(parser)
    for name, summary, sub in commands:
        parts += [f"## `{parser.prog} {name}`", "", _text(summary), "", _usage(sub), *_arguments(sub)]
    return "\n".join(parts).rstrip() + "\n"


def _subcommands(parser: argparse.ArgumentParser) -> Iterator[tuple[str, str, argparse.ArgumentParser]]:
    """(name, summary, parser) of each subcommand. argparse has no public accessor for
    these: its ``_SubParsersAction`` holds them (as sphinx-argparse and others read them)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            summaries = {choice.dest: choice.help or "" for choice in action._choices_actions}
            for name, sub in action.choices.items():
                yield name, summaries.get(name, ""), sub


def _usage(parser: argparse.ArgumentParser) -> str:
    """The usage line as argparse prints it, wrapped at :data:`USAGE_WIDTH` whatever the terminal."""
    formatter_class = parser.formatter_class
    parser.formatter_class = functools.partial(formatter_class, width=USAGE_WIDTH)  # type: ignore[assignment]
    try:
        usage = parser.format_usage().strip()
    finally:
        parser.formatter_class = formatter_class
    return f"```text\n{usage}\n```\n"


def _arguments(parser: argparse.ArgumentParser) -> list[str]:
    """One bullet per argument (positionals first), then which options exclude each other."""
    actions = [a for a in parser._actions if not isinstance(a, argparse._HelpAction | argparse._SubParsersAction)]
    actions.sort(key=lambda a: bool(a.option_strings))
    lines = [f"- `{_invocation(a)}`: {_help(a, parser)}" for a in actions if a.help != argparse.SUPPRESS]
    for group in parser._mutually_exclusive_groups:
        names = " and ".join(f"`{a.option_strings[0]}`" for a in group._group_actions)
        lines.append(f"- {names} exclude each other.")
    return [*lines, ""] if lines else []


def _invocation(action: argparse.Action) -> str:
    if not action.option_strings:
        return str(action.metavar or action.dest)
    names = ", ".join(action.option_strings)
    if action.nargs == 0:
        return names
    if action.metavar is not None:
        value = str(action.metavar)
    elif action.choices is not None:
        value = "{" + ",".join(map(str, action.choices)) + "}"
    else:
        value = action.dest.upper()
    if action.nargs == "?":
        value = f"[{value}]"
    elif action.nargs == "*":
        value = f"[{value} ...]"
    elif action.nargs == "+":
        value = f"{value} [{value} ...]"
    return f"{names} {value}"


def _help(action: argparse.Action, parser: argparse.ArgumentParser) -> str:
    text = action.help or ""
    if "%" in text:  # argparse's own expansion: %(default)s, %(prog)s, ...
        text = text % {**vars(action), "prog": parser.prog}
    notes = []
    if action.required and action.option_strings:
        notes.append("required")
    if isinstance(action, argparse._AppendAction) and "repeat" not in text:
        notes.append("repeatable")
    default = action.default
    shown = default not in (None, argparse.SUPPRESS, False, [], "") and not isinstance(action, argparse._VersionAction)
    if shown and "default" not in text:
        notes.append(f"default `{default}`")
    return _text(text) + (f" ({', '.join(notes)})" if notes else "")


def _text(text: str) -> str:
    """Help text as Markdown: its characters, not markup."""
    return " ".join(text.split()).translate(_MARKDOWN_SPECIAL)
