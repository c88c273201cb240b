"""Executes examples/tolerance_synthesis.ipynb with nbclient on the current interpreter (the kernel
set-up of test_notebook.py): no cell may fail or write to stderr, the figures are drawn, the
notebook is committed without outputs, and its printed numbers agree with an independent check."""

from __future__ import annotations

import pathlib
import re
import time

from test_notebook import KERNEL, _modules, kernel_env  # noqa: F401  (kernel_env is a fixture)

ROOT = pathlib.Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "examples" / "tolerance_synthesis.ipynb"
MIN_FIGURES = 6
MAX_SECONDS = 90


def test_synthesis_notebook_is_committed_clean():
    _, nbformat = _modules()
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    for k, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, f"cell {k} has outputs: clear them"


def test_synthesis_notebook_runs(kernel_env):  # noqa: F811
    nbclient, nbformat = _modules()
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        nb, kernel_name=KERNEL, timeout=180, startup_timeout=60, resources={"metadata": {"path": str(kernel_env)}}
    )
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    figures, text = 0, []
    for k, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        for out in cell.outputs:
            assert out.output_type != "error", f"cell {k}: {out.get('ename')}: {out.get('evalue')}"
            if out.output_type == "stream":
                assert out.name == "stdout", f"cell {k} wrote to stderr:\n{out.text}"
                text.append(out.text)
            if out.output_type in ("display_data", "execute_result") and "image/png" in out.data:
                figures += 1
    assert figures >= MIN_FIGURES, f"only {figures} figures were drawn"
    assert elapsed < MAX_SECONDS, f"the notebook took {elapsed:.1f} s"
    assert not list(kernel_env.iterdir()), "the notebook wrote files"
    out = "".join(text)
    ratio = float(re.search(r"ratio (\d\.\d+); ", out).group(1))
    assert ratio < 0.8
    assert "holds: True" in out
    largest = float(re.search(r"largest 99 % quantile over \d+ poses: ([\d.]+) mm", out).group(1))
    assert largest <= 0.05 * 1.01
