"""The Python package's import structure (docs/architecture.md#import-layers).

* import-linter checks the contracts of pyproject.toml ([tool.importlinter]): no import circle at
  any depth, and the layers (the command line, the reports, the studies, the machine facade, the
  feature modules, the foundations), exhaustively;
* nothing but the compiled core is imported from the package root inside the package (the layers
  contract ignores `from . import _core`, which import-linter reads as an import of the package);
* the library imports at module level only: a function-level import is allowed for an optional
  or heavy dependency alone.
"""

import ast
import os
import pathlib
import textwrap

import pytest

importlinter_cli = pytest.importorskip("importlinter.cli", reason="import-linter (requirements-dev.txt)")

import pkmsens  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
PKG = pathlib.Path(pkmsens.__file__).resolve().parent
# The command line, the reports and the Dask layer are applications of the library; the Klipper
# extras module runs inside Klipper.
APPLICATIONS = ("cli", "report", "klipper_extras", "distributed.py", "__main__.py")
# Imported inside functions on purpose: optional dependencies, and derive (sympy, for machines
# loaded at run time).
OPTIONAL = {
    "dask",
    "derive",
    "distributed",
    "matplotlib",
    "pandas",
    "SALib",
    "scipy",
    "threadpoolctl",
    "tomli",
    "tomllib",
    "tqdm",
}


def _library_files():
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG)
        if rel.parts[0] in APPLICATIONS:
            continue
        yield rel, path


def _lint(config: pathlib.Path) -> int:
    return importlinter_cli.lint_imports(config_filename=str(config), no_cache=True, no_logo=True)


def test_import_contracts_hold():
    assert _lint(ROOT / "pyproject.toml") == 0  # the report above names every broken import


def test_import_contracts_can_fail(tmp_path):
    # The same checker on a contract the package breaks (_machine imports _validate): it must say so.
    cfg = tmp_path / "broken.toml"
    cfg.write_text(
        textwrap.dedent(
            """
            [tool.importlinter]
            root_packages = ["pkmsens"]
            exclude_type_checking_imports = true

            [[tool.importlinter.contracts]]
            name = "upside down"
            type = "layers"
            containers = ["pkmsens"]
            layers = ["_validate", "_machine"]
            """
        )
    )
    assert _lint(cfg) != 0


def test_layers_name_every_module():
    # exhaustive = true makes import-linter refuse a module missing from the layers; this checks
    # that the contract stays exhaustive and names only real modules.
    import tomllib

    conf = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    layers = next(c for c in conf["contracts"] if c["type"] == "layers")
    assert layers["exhaustive"] is True
    named = {m.strip() for layer in layers["layers"] for m in layer.replace(":", "|").split("|")}
    children = {p.stem for p in PKG.glob("*.py") if p.stem != "__init__"}
    children |= {p.parent.name for p in PKG.glob("*/__init__.py")}
    assert named == children


def _root_names(tree: ast.AST, rel: pathlib.Path):
    """(line, name) of every name imported from the package root (`from . import x` at the top
    level of the package, `from .. import x` one level down, or `import pkmsens`)."""
    depth = len(rel.parts) - 1  # 0 for pkmsens/x.py
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            root = (node.level == depth + 1 and node.module is None) or (node.level == 0 and node.module == "pkmsens")
            if root:
                for a in node.names:
                    yield node.lineno, a.name
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "pkmsens" or a.name.startswith("pkmsens."):
                    yield node.lineno, a.name


def test_nothing_but_modules_from_the_package_root():
    modules = {p.stem for p in PKG.glob("*.py")} | {p.parent.name for p in PKG.glob("*/__init__.py")} | {"_core"}
    bad = []
    for rel, path in _library_files():
        if rel.name == "__init__.py" and len(rel.parts) == 1:
            continue  # the package itself
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for line, name in _root_names(tree, rel):
            if name not in modules:
                bad.append(f"{rel}:{line}: {name}")
    assert not bad, "names imported from the package root (import the module that defines them): " + ", ".join(bad)


def test_library_imports_at_module_level():
    bad = []
    for rel, path in _library_files():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Import):
                    tops = [a.name.split(".")[0] for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    tops = [(node.module or "").split(".")[0]] if node.level == 0 else ["." * node.level]
                else:
                    continue
                for top in tops:
                    if top not in OPTIONAL:
                        bad.append(f"{rel}:{node.lineno}: {ast.unparse(node)}")
    assert not bad, "function-level imports in the library:\n" + "\n".join(sorted(set(bad)))


def test_the_checks_see_the_package_files():
    # Guards against a vacuous pass: the scans above read the package's modules.
    files = [rel.as_posix() for rel, _ in _library_files()]
    assert "_machine.py" in files and "_synthesis.py" in files and len(files) > 30
    assert os.path.isfile(ROOT / "pyproject.toml")
