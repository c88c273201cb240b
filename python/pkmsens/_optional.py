"""Optional dependencies: ``require(module, extra)`` imports an optional module or raises an
ImportError that names the extra to install (``pip install "pkmsens[extra]"``), never a raw
ModuleNotFoundError traceback from deep inside pkmsens.

The extras (pyproject.toml): ``synthesis`` (scipy), ``report`` (matplotlib, jinja2, tqdm,
markdown-it-py), ``dask`` (dask, distributed), ``pandas`` (pandas)."""

from __future__ import annotations

import sys
from types import ModuleType

#: The extra that brings each optional top-level module.
EXTRAS = {
    "scipy": "synthesis",
    "matplotlib": "report",
    "jinja2": "report",
    "markdown_it": "report",
    "tqdm": "report",
    "dask": "dask",
    "distributed": "dask",
    "pandas": "pandas",
}


class MissingDependencyError(ImportError):
    """An optional dependency of pkmsens is not installed (an ImportError naming the extra)."""


def require(module: str, extra: str | None = None, what: str = "") -> ModuleType:
    """The module ``module`` (e.g. "scipy.optimize"), imported; if it (or its top-level package)
    is missing, a MissingDependencyError (an ImportError) saying which pip extra installs it.
    extra: the extra's name (default: from EXTRAS by the top-level package); what: the feature
    that needs it, for the message (e.g. "m.allocate_tolerances")."""
    top = module.split(".")[0]
    extra = extra or EXTRAS.get(top, "all")
    try:
        __import__(module)  # (the import statement's hook: a patched builtins.__import__ is honoured)
        return sys.modules[module]
    except ImportError as exc:
        # Only the optional package itself failing to import (missing, or set to None in
        # sys.modules) is ours to explain; a module missing inside it propagates as it is.
        if exc.name is not None and exc.name.split(".")[0] != top:
            raise
        for_ = f"{what} needs " if what else "this needs "
        why = "is not installed" if isinstance(exc, ModuleNotFoundError) else f"cannot be imported ({exc})"
        raise MissingDependencyError(
            f'{for_}{top}, which {why}: pip install "pkmsens[{extra}]" (or pip install {top})'
        ) from None


def tomllib() -> ModuleType:
    """The TOML reader: the standard library's tomllib (Python 3.11+), else tomli (a
    dependency of pkmsens on Python 3.10, the same API: load, loads, TOMLDecodeError)."""
    try:
        import tomllib as mod
    except ModuleNotFoundError:
        try:
            import tomli as mod
        except ModuleNotFoundError:
            raise MissingDependencyError(
                "reading TOML needs Python 3.11 or tomli on older Pythons: pip install tomli"
            ) from None
    return mod
