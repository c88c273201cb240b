"""Executes examples/orthoglide.ipynb with nbclient on the current interpreter.

The kernel is the interpreter running pytest (a kernelspec written into a temporary JUPYTER_PATH,
pointing at sys.executable), so the notebook sees the installed pkmsens. Any cell error fails the
test, and so does a cell that writes to stderr (a warning shown to the reader). The notebook is
committed without outputs; this test checks that too.

Needs nbclient, nbformat and ipykernel (requirements-dev.txt): without them the test fails with a
message, it does not skip, since CI installs them.
"""

from __future__ import annotations

import json
import pathlib
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "examples" / "orthoglide.ipynb"
KERNEL = "pkmsens-test-current-python"
MIN_FIGURES = 10  # the notebook draws 10 figures
MAX_SECONDS = 60  # the notebook runs in 4-6 s on 2 cores (limit of the brief: 30 s); generous for CI


def _modules():
    missing = []
    for name in ("nbclient", "nbformat", "ipykernel"):  # the kernel process imports ipykernel
        try:
            __import__(name)
        except ImportError as exc:
            missing.append(f"{name} ({exc})")
    if missing:
        pytest.fail(
            "test_notebook needs nbclient, nbformat and ipykernel (pip install -r requirements-dev.txt); "
            "missing: " + ", ".join(missing),
            pytrace=False,
        )
    import nbclient
    import nbformat

    return nbclient, nbformat


@pytest.fixture
def kernel_env(tmp_path, monkeypatch):
    """A kernelspec for sys.executable in a temporary JUPYTER_PATH, and Jupyter/IPython directories
    isolated from the user's (no config read, nothing written to the home directory)."""
    jupyter = tmp_path / "jupyter"
    spec = jupyter / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": "pkmsens tests (current interpreter)",
                "language": "python",
            }
        )
    )
    monkeypatch.setenv("JUPYTER_PATH", str(jupyter))
    # jupyter_core's own fix for its DeprecationWarning about the platformdirs migration
    monkeypatch.setenv("JUPYTER_PLATFORM_DIRS", "1")
    for var, sub in (
        ("JUPYTER_CONFIG_DIR", "config"),
        ("JUPYTER_DATA_DIR", "data"),
        ("JUPYTER_RUNTIME_DIR", "runtime"),
        ("IPYTHONDIR", "ipython"),
    ):
        (tmp_path / sub).mkdir()
        monkeypatch.setenv(var, str(tmp_path / sub))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the notebook selects the inline backend
    work = tmp_path / "work"
    work.mkdir()
    return work


def assert_committed_clean(path: pathlib.Path) -> None:
    """The notebook at path is valid and committed without outputs."""
    _, nbformat = _modules()
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    for k, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, (
                f"cell {k} has outputs: commit the notebook without outputs (clear them)"
            )


def execute(path: pathlib.Path, kernel_env: pathlib.Path, timeout: int) -> tuple[float, int, str]:
    """Runs the notebook at path in kernel_env (the kernel_env fixture's folder) and checks that no
    cell failed or wrote to stderr and that it wrote no files; returns (seconds, figures drawn,
    the text printed to stdout)."""
    nbclient, nbformat = _modules()
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, kernel_name=KERNEL, timeout=timeout, startup_timeout=60, resources={"metadata": {"path": str(kernel_env)}}
    )
    start = time.perf_counter()
    client.execute()  # raises CellExecutionError, naming the cell, if any cell fails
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
    assert not list(kernel_env.iterdir()), "the notebook wrote files"
    return elapsed, figures, "".join(text)


def test_notebook_is_committed_clean():
    assert_committed_clean(NOTEBOOK)


def test_notebook_runs(kernel_env):
    elapsed, figures, _ = execute(NOTEBOOK, kernel_env, timeout=120)
    assert figures >= MIN_FIGURES, f"only {figures} figures were drawn"
    assert elapsed < MAX_SECONDS, f"the notebook took {elapsed:.1f} s"
    print(f"\nnotebook: {elapsed:.1f} s, {figures} figures")
