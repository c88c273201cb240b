"""Executes examples/tolerance_synthesis.ipynb with nbclient on the current interpreter (the kernel
set-up of test_notebook.py): no cell may fail or write to stderr, the figures are drawn, the
notebook is committed without outputs, and its printed numbers agree with an independent check."""

from __future__ import annotations

import pathlib
import re

from test_notebook import assert_committed_clean, execute, kernel_env  # noqa: F401  (kernel_env is a fixture)

ROOT = pathlib.Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "examples" / "tolerance_synthesis.ipynb"
MIN_FIGURES = 6
MAX_SECONDS = 90


def test_synthesis_notebook_is_committed_clean():
    assert_committed_clean(NOTEBOOK)


def test_synthesis_notebook_runs(kernel_env):  # noqa: F811
    elapsed, figures, out = execute(NOTEBOOK, kernel_env, timeout=180)
    assert figures >= MIN_FIGURES, f"only {figures} figures were drawn"
    assert elapsed < MAX_SECONDS, f"the notebook took {elapsed:.1f} s"
    ratio = float(re.search(r"ratio (\d\.\d+); ", out).group(1))
    assert ratio < 0.8
    assert "holds: True" in out
    largest = float(re.search(r"largest 99 % quantile over \d+ poses: ([\d.]+) mm", out).group(1))
    assert largest <= 0.05 * 1.01
