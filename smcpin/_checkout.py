"""Importing smcpin from a source checkout without installing it."""

from __future__ import annotations


def _laws_of_a_checkout() -> None:
    """Installed, ``smcpin.controllers`` is the repository's ``controllers/`` folder (mapped
    by pyproject.toml). Imported from a source checkout without installing, the package has
    no such subfolder: find it beside the package, as the installed mapping does."""
    import importlib.util
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parent
    laws = here.parent / "controllers"
    if (here / "controllers").is_dir() or not (laws / "base.py").is_file():
        return

    class _Laws:
        @staticmethod
        def find_spec(name: str, path: object = None, target: object = None) -> object:
            if name != "smcpin.controllers":
                return None
            return importlib.util.spec_from_file_location(
                name, laws / "__init__.py", submodule_search_locations=[str(laws)]
            )

    if not any(getattr(f, "__name__", "") == "_Laws" for f in sys.meta_path):  # once, should it be reloaded
        sys.meta_path.append(_Laws)  # type: ignore[arg-type]


_laws_of_a_checkout()
