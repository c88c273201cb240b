"""Executes examples/calibration.ipynb (same harness as test_notebook: the current interpreter as
kernel, no cell error, nothing on stderr, committed without outputs)."""

from __future__ import annotations

import pathlib

from test_notebook import assert_committed_clean, execute, kernel_env  # noqa: F401  (kernel_env is a fixture)

NOTEBOOK = pathlib.Path(__file__).resolve().parents[2] / "examples" / "calibration.ipynb"
MIN_FIGURES = 4


def test_calibration_notebook_is_committed_clean():
    assert_committed_clean(NOTEBOOK)


def test_calibration_notebook_runs(kernel_env):  # noqa: F811
    elapsed, figures, text = execute(NOTEBOOK, kernel_env, timeout=300)
    assert figures >= MIN_FIGURES, f"only {figures} figures were drawn"
    assert "ratio pkmsens / firmware-9" in text and "[printer]" in text
    print(f"\ncalibration notebook: {elapsed:.1f} s, {figures} figures")
