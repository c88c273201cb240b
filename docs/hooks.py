"""MkDocs hooks of the pkmsens documentation (mkdocs.yml: ``hooks``).

- Figures drawn at build time: every ``docs/figures/*.py`` that defines ``svg() -> bytes`` becomes
  ``figures/<name>.svg`` on the site (nothing generated is committed).
- Notebooks: every ``examples/*.ipynb`` becomes the page ``examples/<name>.ipynb`` and gets an
  entry in the "Notebooks" section of the navigation, titled by its first heading. The notebooks
  are executed here, all at once on two threads (nbclient; a failing cell fails the build), into
  ``build/docs-notebooks/``, and mkdocs-jupyter renders the executed copies, so the figures are
  the current code's. ``PKMSENS_DOCS_EXECUTE=false`` renders them unexecuted (a quick preview). A
  new notebook in examples/ needs no edit here.
- The reference (docs/api/reference.md): the constants of the package with their values, where the
  page says ``<!-- pkmsens-constants -->`` (the package is imported for them).
"""

from __future__ import annotations

import importlib.util
import json
import logging
import os
import pathlib
import shutil
import time
from concurrent.futures import ThreadPoolExecutor

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
EXAMPLES = ROOT / "examples"
EXECUTED = ROOT / "build" / "docs-notebooks"  # holds examples/<name>.ipynb, executed
log = logging.getLogger("mkdocs.hooks.pkmsens")


def _notebook_title(path: pathlib.Path) -> str:
    nb = json.loads(path.read_text(encoding="utf-8"))
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "markdown":
            for line in "".join(cell.get("source", [])).splitlines():
                if line.startswith("# "):
                    return line[2:].strip().replace("`", "")
    return path.stem


def notebooks() -> list[pathlib.Path]:
    return sorted(EXAMPLES.glob("*.ipynb"))


def on_config(config, **kwargs):
    entries = [{_notebook_title(nb): f"examples/{nb.name}"} for nb in notebooks()]
    if entries:
        config.nav.append({"Notebooks": entries})
    return config


def _execute(path: pathlib.Path) -> None:
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    nb = nbformat.read(path, as_version=4)
    try:
        NotebookClient(nb, timeout=600, resources={"metadata": {"path": str(EXAMPLES)}}).execute()
    except CellExecutionError as exc:
        raise RuntimeError(f"{path.relative_to(ROOT)}: a cell failed while building the docs:\n{exc}") from None
    nbformat.write(nb, EXECUTED / "examples" / path.name)


def on_pre_build(config, **kwargs):
    shutil.rmtree(EXECUTED, ignore_errors=True)
    (EXECUTED / "examples").mkdir(parents=True)
    if os.environ.get("PKMSENS_DOCS_EXECUTE", "true").lower() in ("0", "false", "no"):
        for nb in notebooks():
            shutil.copy(nb, EXECUTED / "examples" / nb.name)
        return
    os.environ.setdefault("MPLBACKEND", "Agg")
    os.environ.setdefault("JUPYTER_PLATFORM_DIRS", "1")  # jupyter_core's own fix for its deprecation warning
    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(_execute, notebooks()))
    log.info("executed %d notebooks in %.1f s", len(notebooks()), time.perf_counter() - start)


def _figure_svg(script: pathlib.Path) -> bytes | None:
    spec = importlib.util.spec_from_file_location(f"pkmsens_docs_figure_{script.stem}", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    draw = getattr(module, "svg", None)
    return draw() if callable(draw) else None


# Before mkdocs-jupyter's on_files (default priority 0), which turns the notebooks into pages.
@event_priority(100)
def on_files(files, config, **kwargs):
    for script in sorted(FIGURES.glob("*.py")):
        content = _figure_svg(script)
        if content is not None:
            files.append(File.generated(config, f"figures/{script.stem}.svg", content=content))
    for nb in notebooks():
        # A real file (not File.generated): mkdocs-jupyter reads abs_src_path, which a generated
        # file wrapped by its NotebookFile loses. Its page is examples/<name> on the site too.
        files.append(
            File(
                f"examples/{nb.name}",
                src_dir=str(EXECUTED),
                dest_dir=config.site_dir,
                use_directory_urls=config.use_directory_urls,
            )
        )
    return files


# ---- the reference: constants by value ------------------------------------------------------------
CONSTANTS_MARK = "<!-- pkmsens-constants -->"


def constants_markdown() -> str:
    """The constants of ``pkmsens.__all__`` with their values (the package imported: the values come
    from the compiled core, which static analysis cannot show), one ``### name`` each."""
    import inspect
    import types

    import numpy as np

    import pkmsens

    docs = {
        "LINKAGE_PARAMETERS": "The 18 parameters of the linkage method (columns of ``m.linkage_sensitivity(p)``).",
        "RAW_PARAMETERS": "The 60 raw errors, 20 per leg (mm and rad; the order of every raw-error vector).",
        "POSITION_PARAMETERS": "The 33 parameters of J, 11 per leg (the columns of ``DvmResult.J``).",
        "ORIENTATION_PARAMETERS": "The 18 orientation parameters, 6 per leg (the columns of ``DvmResult.J_theta``).",
        "M33": "(33, 60) read-only: the 33 parameters of J as combinations of the 60 raw errors.",
        "M18": "(18, 60) read-only: the 18 orientation parameters as combinations of the 60 raw errors.",
        "MU_LABELS": "Labels of the position sensitivity indices mu_k (``m.mu(p)``).",
        "NU_LABELS": "Labels of the orientation sensitivity indices nu_r (``m.nu(p)``).",
        "NUISANCE_PARAMETERS": "The 9 nuisance parameters of a calibration (instrument frame, bed plane).",
    }
    out = ["## Constants", ""]
    for name in pkmsens.__all__:
        value = getattr(pkmsens, name)
        if inspect.isclass(value) or callable(value) or isinstance(value, types.ModuleType):
            continue
        if isinstance(value, np.ndarray):
            shown = np.array2string(value, max_line_width=100, threshold=60, precision=4)
            head = f"`{type(value).__name__}` of shape {value.shape}, dtype {value.dtype}"
        else:
            shown = repr(value)
            head = f"`{type(value).__name__}`" + (f" of {len(value)}" if hasattr(value, "__len__") else "")
        out += [f"### `pkmsens.{name}`", "", docs.get(name, ""), "", head + ":", "", "```python", shown, "```", ""]
    return "\n".join(out)


def on_page_markdown(markdown, page, config, files, **kwargs):
    if page.file.src_uri == "api/reference.md" and CONSTANTS_MARK in markdown:
        return markdown.replace(CONSTANTS_MARK, constants_markdown())
    return markdown
