"""Conventions of the CLI and the package: --version, quiet closed pipes, --json for every
command that prints tables, progress bars only on a terminal (TQDM_DISABLE honoured, one bar
for a batch), and an import of pkmsens that changes no global state."""

import json
import os
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import pkmsens
from pkmsens import _progress, cli

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "pkmsens", *args], capture_output=True, text=True, timeout=300, **kw)


def test_version_matches_the_project_version():
    with open(os.path.join(ROOT, "CMakeLists.txt")) as f:
        version = re.search(r"project\(pkmsens VERSION ([0-9.]+)", f.read()).group(1)
    out = run("--version")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"pkmsens {version}"
    assert pkmsens.__version__ == version


@pytest.mark.parametrize("args", [["machines"], ["sensitivity", "--pose", "Q2"], ["--help"]])
def test_closed_pipe_ends_quietly(args):
    # The reader is gone before the first write: every write raises EPIPE.
    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "pkmsens", *args], stdout=w, stderr=subprocess.PIPE, text=True, timeout=300
        )
    finally:
        os.close(w)
    assert "Traceback" not in proc.stderr and "BrokenPipeError" not in proc.stderr, proc.stderr
    assert proc.stderr.strip() == ""
    if args != ["--help"]:  # (argparse itself ignores a failed write of the help)
        assert proc.returncode != 0  # the output was not delivered


def table_commands():
    """Every CLI command except those that write files instead of printing tables."""
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    # (completion prints a shell script, not a table)
    writes_files = {"reproduce", "design-report", "calibration-study", "completion"}
    return {name: p for name, p in sub.choices.items() if name not in writes_files}


def test_every_table_command_has_json():
    commands = table_commands()
    assert {"sensitivity", "machines"} <= set(commands)
    for name, p in commands.items():
        assert any("--json" in a.option_strings for a in p._actions), f"pkmsens {name} has no --json"


def test_sensitivity_json_matches_the_paper_and_the_api(og):
    out = run("sensitivity", "--pose", "Q2", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    C = np.array(d["linkage_sensitivity"]["values"])
    cols = d["linkage_sensitivity"]["columns"]
    assert cols == list(pkmsens.LINKAGE_PARAMETERS) and C.shape == (3, 18)
    j = cols.index("L1")
    # The paper's values at Q2: dp_x/dL1 = 1.837, |dp/dL1| = 2.031.
    assert round(C[0, j], 3) == 1.837 and round(float(np.linalg.norm(C[:, j])), 3) == 2.031
    np.testing.assert_allclose(C, og.linkage_sensitivity(og.Q2), rtol=1e-12)
    np.testing.assert_allclose(d["mu"]["values"], og.mu(og.Q2), rtol=1e-12)
    np.testing.assert_allclose(d["nu"]["values"], og.nu(og.Q2), rtol=1e-12)
    assert len(d["mu"]["labels"]) == 11 and len(d["nu"]["labels"]) == 6
    np.testing.assert_allclose(d["pose"], og.Q2)


def test_tolerance_json_matches_the_api(og):
    out = run("tolerance", "--machine", "orthoglide", "--pose", "Q2", "--position-mm", "0.3", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    tol = pkmsens.Tolerances(length=0.05, angle=np.deg2rad(0.03))
    wc = og.worst_case(og.Q2, tol)
    assert d["worst_case"]["position"] == wc.position and d["worst_case"]["orientation"] == wc.orientation
    assert d["probability"]["position"] == og.probability(og.Q2, tol, position=0.3)[0]
    c = og.contributions(og.Q2, tol)
    first = d["contributions"][0]
    k = list(c.labels).index(first["parameter"])
    assert first["variance_position"] == c.variance_position.max() == c.variance_position[k]


def test_machines_json_lists_every_machine():
    out = run("machines", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert [m["name"] for m in d] == [m["name"] for m in pkmsens.machines()]
    og = next(m for m in d if m["name"] == "orthoglide")
    assert {x["name"] for x in og["dimensions"]} == {"L", "d", "r", "a"}


class FakeTTY:
    def __init__(self, tty):
        self.tty = tty

    def isatty(self):
        return self.tty


def test_progress_only_on_a_terminal_and_without_tqdm_disable(monkeypatch):
    monkeypatch.delenv("TQDM_DISABLE", raising=False)
    assert _progress.enabled(True, FakeTTY(True))
    assert not _progress.enabled(True, FakeTTY(False))
    assert not _progress.enabled(False, FakeTTY(True))
    for value, on in [("1", False), ("true", False), ("yes", False), ("0", True), ("false", True), ("", True)]:
        monkeypatch.setenv("TQDM_DISABLE", value)
        assert _progress.enabled(True, FakeTTY(True)) is on, value


def test_no_bar_when_stderr_is_not_a_terminal(og, capfd):
    tol = pkmsens.Tolerances()
    og.monte_carlo(np.array([og.O, og.Q2]), tol, n=20_000, progress=True, threads=1)
    assert capfd.readouterr().err == ""


def test_one_bar_for_a_batch(og, monkeypatch):
    tqdm_auto = pytest.importorskip("tqdm.auto")
    bars = []

    class Recorder(tqdm_auto.tqdm):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            bars.append(self)

    monkeypatch.setattr(tqdm_auto, "tqdm", Recorder)
    monkeypatch.setattr(_progress, "enabled", lambda progress, stream=None: progress)
    P = np.array([og.Q1, og.O, og.Q2])
    res = og.monte_carlo(P, pkmsens.Tolerances(), n=30_000, progress=True, threads=1)
    assert len(res) == 3
    assert len(bars) == 1
    assert bars[0].total == 3 * 30_000 and bars[0].n == 3 * 30_000


def test_import_changes_no_global_state():
    code = textwrap.dedent("""
        import logging, sys, warnings
        import numpy as np
        import matplotlib
        rc = dict(matplotlib.rcParams)
        backend = matplotlib.get_backend()
        filters = list(warnings.filters)
        err, printopts = np.geterr(), np.get_printoptions()
        root = (list(logging.getLogger().handlers), logging.getLogger().level)
        path = list(sys.path)
        import importlib, pkgutil
        import pkmsens
        # every module of the package (the report's sections, the CLI, pkmsens.distributed)
        names = [m.name for m in pkgutil.walk_packages(pkmsens.__path__, "pkmsens.") if m.name != "pkmsens.__main__"]
        for name in names:
            importlib.import_module(name)
        assert "pkmsens.report.reproduce" in names and "pkmsens.distributed" in names, names
        changed = [k for k, v in dict(matplotlib.rcParams).items() if str(rc.get(k)) != str(v)]
        assert not changed, f"rcParams changed: {changed}"
        assert matplotlib.get_backend() == backend, (backend, matplotlib.get_backend())
        assert list(warnings.filters) == filters, "warning filters changed"
        assert np.geterr() == err and np.get_printoptions() == printopts, "numpy settings changed"
        assert (list(logging.getLogger().handlers), logging.getLogger().level) == root, "root logger changed"
        assert sys.path == path, "sys.path changed"
        print("unchanged")
    """)
    env = dict(os.environ, MPLBACKEND="svg")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "unchanged"


def test_library_logs_instead_of_printing():
    # The library (everything but the CLI entry points) has no print() call.
    pkg = os.path.dirname(pkmsens.__file__)
    offenders = []
    for dirpath, _, files in os.walk(pkg):
        if os.path.relpath(dirpath, pkg).split(os.sep)[0] == "cli":  # the command line's package: its output
            continue
        for f in files:
            if not f.endswith(".py") or f == "__main__.py":
                continue
            path = os.path.join(dirpath, f)
            with open(path) as fh:
                src = fh.read()
            # A report's main() is a CLI command (`pkmsens reproduce`, `design-report`): its prints are output.
            if os.path.basename(dirpath) == "report":
                src = src.split("\ndef main(", 1)[0]
            if re.search(r"(?<![\w.])print\(", src):
                offenders.append(os.path.relpath(path, pkg))
    assert not offenders, f"print() in the library: {offenders}"
    assert any(
        isinstance(h, __import__("logging").NullHandler) for h in __import__("logging").getLogger("pkmsens").handlers
    )
