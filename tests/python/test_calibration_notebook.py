"""Executes examples/calibration.ipynb (same harness as test_notebook: the current interpreter as
kernel, no cell error, nothing on stderr, committed without outputs)."""

from __future__ import annotations

import pathlib
import time

from test_notebook import KERNEL, _modules, kernel_env  # noqa: F401  (kernel_env is a fixture)

NOTEBOOK = pathlib.Path(__file__).resolve().parents[2] / "examples" / "calibration.ipynb"
MIN_FIGURES = 4


def test_calibration_notebook_is_committed_clean():
    _, nbformat = _modules()
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    for k, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, f"cell {k} has outputs"


def test_calibration_notebook_runs(kernel_env):  # noqa: F811
    nbclient, nbformat = _modules()
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        nb, kernel_name=KERNEL, timeout=300, startup_timeout=60, resources={"metadata": {"path": str(kernel_env)}}
    )
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    figures = 0
    text = ""
    for k, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        for out in cell.outputs:
            assert out.output_type != "error", f"cell {k}: {out.get('ename')}: {out.get('evalue')}"
            if out.output_type == "stream":
                assert out.name == "stdout", f"cell {k} wrote to stderr:\n{out.text}"
                text += out.text
            if out.output_type in ("display_data", "execute_result") and "image/png" in out.data:
                figures += 1
    assert figures >= MIN_FIGURES, f"only {figures} figures were drawn"
    assert "ratio pkmsens / firmware-9" in text and "[printer]" in text
    assert not list(kernel_env.iterdir()), "the notebook wrote files"
    print(f"\ncalibration notebook: {elapsed:.1f} s, {figures} figures")
