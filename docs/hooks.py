"""MkDocs hooks of the pkmsens documentation (mkdocs.yml: ``hooks``).

- Figures drawn at build time: every ``docs/figures/*.py`` that defines ``svg() -> bytes`` becomes
  ``figures/<name>.svg`` on the site (nothing generated is committed).
- Notebooks: every ``examples/*.ipynb`` becomes the page ``examples/<name>.ipynb`` (executed by
  mkdocs-jupyter during the build, so the figures are the current code's) and gets an entry in
  the "Notebooks" section of the navigation, titled by its first heading. A new notebook in
  examples/ needs no edit here.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import pathlib

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
EXAMPLES = ROOT / "examples"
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
                src_dir=str(ROOT),
                dest_dir=config.site_dir,
                use_directory_urls=config.use_directory_urls,
            )
        )
    return files
