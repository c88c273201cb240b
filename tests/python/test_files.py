"""The file policy (pkmsens._files, docs/cli.md#output-folders): output folders that never write
through a link, outside their folder, into home, the current folder or a system folder, never
delete or overwrite what pkmsens did not write; file inputs that never block or read unbounded;
the measurements CSV in linear time with plain decimals only. Regression tests of issue 26
(C2, H1, H3, H4, L1 and the unclear errors). Every folder is under tmp_path; HOME is a fake one."""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import signal
import stat
import subprocess
import sys
import time

import numpy as np
import pytest

import pkmsens
from pkmsens import _files, cli
from pkmsens._files import MANIFEST, OutputError, OutputFolder, check_output_folder, write_files


@pytest.fixture
def home(tmp_path, monkeypatch):
    """A fake home folder (tmp_path/people/me) with a file that must survive; the current folder
    is tmp_path/work."""
    h = tmp_path / "people" / "me"
    (h / "docs").mkdir(parents=True)
    (h / "docs" / "precious.txt").write_text("precious")
    monkeypatch.setenv("HOME", str(h))
    # matplotlib's own config and cache folders (created at its first import in a process, under
    # HOME) are not pkmsens' writes: they go elsewhere, so the home folder's listing is pkmsens'.
    monkeypatch.setenv("MPLCONFIGDIR", str(tmp_path / "mplconfig"))
    monkeypatch.setattr(_files, "_protected", _fake_protected)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    return h


def _fake_protected():
    """_protected without the real user's home from the password database (the fake HOME
    only), so that tests under /tmp do not depend on where the real home is."""
    h, cwd = os.environ["HOME"], os.getcwd()
    return [(pathlib.Path(h), "the home folder"), (pathlib.Path(cwd), "the current folder")]


@pytest.fixture
def deadline():
    """Fail (instead of hanging) if the test takes more than 20 s: a blocking open or an
    unbounded read is interrupted by SIGALRM."""

    def boom(signum, frame):
        raise TimeoutError("the call blocked")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def sha(path) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


# ---- where an output may go ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "out, words",
    [
        ("", "empty"),
        ("   ", "empty"),
        ("/", "top-level"),
        ("/tmp", "top-level"),
        ("/home", "top-level"),
        ("/root", "top-level"),
        ("/usr/share/pkmsens-test", "system folder /usr"),
        ("/etc/pkmsens", "system folder /etc"),
        ("/dev/null", "system folder /dev"),
        ("/proc/self", "system folder /proc"),
        ("/sys/kernel", "system folder /sys"),
        ("/var/lib/pkmsens", "system folder /var"),
        ("/boot/x", "system folder /boot"),
        ("/lib/x", "system folder /lib"),
        ("/opt/x", "system folder /opt"),
    ],
)
def test_refused_locations(home, out, words):
    with pytest.raises(OutputError, match=words):
        check_output_folder(out)


def test_home_cwd_and_their_parents_are_refused(home, tmp_path):
    for out, words in [
        (home, "is the home folder"),
        (home.parent, "contains the home folder"),  # H1: a parent of $HOME
        (tmp_path, "contains the home folder"),
        ("~", "is the home folder"),
        (".", "is the current folder"),
        ("..", "contains the (home|current) folder"),
        (os.getcwd() + "/sub/..", "is the current folder"),
    ]:
        with pytest.raises(OutputError, match=words):
            check_output_folder(out)
    # inside them is fine (not created by the check)
    assert check_output_folder("~/reports/r") == home / "reports" / "r"
    assert check_output_folder("r") == pathlib.Path(os.getcwd()) / "r"
    assert check_output_folder("/var/tmp/pkmsens-never-created") == pathlib.Path("/var/tmp/pkmsens-never-created")
    assert not (home / "reports").exists() and not pathlib.Path("r").exists()


def test_links_fifos_and_linked_system_folders_are_refused(home, tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    link = tmp_path / "work" / "linked"
    link.symlink_to(outside)
    with pytest.raises(OutputError, match="symbolic link"):
        check_output_folder(link)
    etc = tmp_path / "work" / "etc-link"
    etc.symlink_to("/etc")
    with pytest.raises(OutputError, match="system folder /etc"):
        check_output_folder(etc / "pkmsens")  # resolved through the link
    up = tmp_path / "work" / "home-link"
    up.symlink_to(home.parent)
    with pytest.raises(OutputError, match="home folder"):
        check_output_folder(up)
    fifo = tmp_path / "work" / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="FIFO"):
        check_output_folder(fifo)


# ---- H1: reproduce --force --out ----------------------------------------------------------------
def _no_build(monkeypatch):
    from pkmsens.report import reproduce

    monkeypatch.setattr(reproduce, "build", lambda *a, **k: pytest.fail("computed before checking --out"))


@pytest.mark.parametrize("which", ["home_parent", "home", "cwd", "/usr", "/etc", "/dev/null", "/"])
def test_reproduce_force_never_touches_home_cwd_or_system(home, tmp_path, monkeypatch, capsys, which):
    _no_build(monkeypatch)
    out = {"home_parent": str(home.parent), "home": str(home), "cwd": os.getcwd()}.get(which, which)
    devnull = os.stat("/dev/null")
    code = cli.main(["reproduce", "--quick", "--no-progress", "--force", "--out", out])
    err = capsys.readouterr().err
    assert code == 1 and err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    assert (home / "docs" / "precious.txt").read_text() == "precious"
    st = os.stat("/dev/null")
    assert stat.S_ISCHR(st.st_mode) and st.st_rdev == devnull.st_rdev  # as root too: never unlinked
    assert sorted(p.name for p in home.parent.iterdir()) == ["me"]


# ---- C2: no write through links, no overwrite of foreign files ---------------------------------
def _victims(tmp_path, folder):
    outside = tmp_path / "outside"
    outside.mkdir()
    victim = outside / "victim.txt"
    victim.write_text("victim")
    folder.mkdir(parents=True)
    (folder / "design.json").symlink_to(victim)
    (folder / "index.md").symlink_to(outside / "new.md")  # dangling
    return outside, victim


def _fake_reports(monkeypatch):
    """design-report and calibration-study with their computations replaced by a writer of
    the same files (the folder handling is the real one)."""
    import types

    from pkmsens.cli import tolerance as cli_tolerance
    from pkmsens.report import calibration, design

    def write(m, a, root, map_n):
        (root / "design.json").write_text("{}")
        (root / "index.md").write_text("# design")
        return {}

    def study(out, quick, seed):
        pathlib.Path(out, "calibration.md").write_text("# study")
        return {"printer_ratio": 0.5}

    monkeypatch.setattr(cli_tolerance, "_allocate", lambda *a, **k: types.SimpleNamespace(cost_ratio=0.5))
    monkeypatch.setattr(design, "_write", write)
    monkeypatch.setattr(calibration, "_write", study)


@pytest.mark.parametrize("command", ["design-report", "calibration-study"])
def test_report_commands_never_write_through_links(home, tmp_path, monkeypatch, capsys, command):
    """C2: design.json -> outside/victim.txt and index.md -> outside/new.md (dangling) in --out."""
    import argparse

    from pkmsens.report import calibration

    _fake_reports(monkeypatch)
    folder = tmp_path / "work" / "rep"
    outside, victim = _victims(tmp_path, folder)

    def run(force):
        if command == "design-report":
            argv = ["design-report", "--position-mm", "0.05", "--quick", "--out", str(folder)]
            try:
                return cli.main(argv + (["--force"] if force else []))
            except SystemExit as exc:
                return exc.code
        # calibration-study's parser (cli/calibrate.py) has no --force yet: its main() reads it
        return calibration.main(argparse.Namespace(out=str(folder), quick=True, seed=0, force=force))

    code = run(force=False)
    assert code not in (0, None) and "pkmsens did not write" in f"{code}{capsys.readouterr().err}"
    assert victim.read_text() == "victim" and sorted(p.name for p in outside.iterdir()) == ["victim.txt"]
    assert run(force=True) == 0  # moved aside, never followed
    assert victim.read_text() == "victim" and sorted(p.name for p in outside.iterdir()) == ["victim.txt"]
    (aside,) = tmp_path.joinpath("work").glob("rep.old-*")
    assert (aside / "design.json").is_symlink() and (aside / "index.md").is_symlink()
    assert not folder.is_symlink() and not any(p.is_symlink() for p in folder.iterdir())
    assert "moved to" in capsys.readouterr().out
    assert run(force=False) == 0  # now its own folder: replaced without --force
    assert sorted(p.name for p in tmp_path.joinpath("work").iterdir()) == ["rep", aside.name]


def test_current_folder_is_refused_by_every_writer(home, monkeypatch, capsys):
    _no_build(monkeypatch)
    from pkmsens.cli import tolerance as cli_tolerance

    monkeypatch.setattr(cli_tolerance, "_allocate", lambda *a, **k: pytest.fail("computed before checking --out"))
    pathlib.Path("mine.txt").write_text("mine")
    for argv in (
        ["reproduce", "--out", ".", "--no-progress"],
        ["design-report", "--position-mm", "0.05", "--out", "."],
        ["calibration-study", "--out", "."],
    ):
        try:
            code = cli.main(argv)
        except SystemExit as exc:
            code = exc.code
        assert code not in (0, None) and "current folder" in str(code) + capsys.readouterr().err
    with pytest.raises(OutputError, match="current folder"):
        write_files(".", {"calibration.json": "{}"}, command="calibrate")
    with pytest.raises(OutputError, match="home folder"):
        write_files("~", {"calibration.json": "{}"}, command="calibrate")
    assert sorted(os.listdir(".")) == ["mine.txt"] and sorted(os.listdir(home)) == ["docs"]


# ---- a folder owned by a command ---------------------------------------------------------------
def _make(out, files: dict, force=False, fail=False, info=None):
    f = OutputFolder(out, command="test", force=force)
    root = f.open()
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    if fail:
        f.discard()
        return f
    f.commit(info or {"n": len(files)})
    return f


def test_output_folder_manifest_replace_and_move_aside(home, tmp_path):
    out = tmp_path / "work" / "r"
    _make(out, {"index.html": "one", "figures/a.png": "A"})
    man = json.loads((out / MANIFEST).read_text())
    assert man["command"] == "test" and man["n"] == 2 and man["written_by"] == "pkmsens"
    assert man["files"] == {"index.html": sha(out / "index.html"), "figures/a.png": sha(out / "figures/a.png")}
    # a second run replaces its own folder (old files gone, no leftovers beside it)
    _make(out, {"index.html": "two"})
    assert (out / "index.html").read_text() == "two" and not (out / "figures").exists()
    assert sorted(p.name for p in out.parent.iterdir()) == ["r"]
    # a failed run leaves the previous folder whole
    _make(out, {"index.html": "three"}, fail=True)
    assert (out / "index.html").read_text() == "two" and sorted(p.name for p in out.parent.iterdir()) == ["r"]
    # a file the user added (or changed) makes it foreign: refused, or with force moved aside
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="notes.txt was not written by pkmsens"):
        OutputFolder(out, command="test")
    f = _make(out, {"index.html": "four"}, force=True)
    assert f.moved_aside is not None and f.moved_aside.name.startswith("r.old-")
    assert (f.moved_aside / "notes.txt").read_text() == "mine" and (f.moved_aside / "index.html").read_text() == "two"
    assert (out / "index.html").read_text() == "four"
    (out / "index.html").write_text("edited")
    with pytest.raises(OutputError, match="index.html was changed after pkmsens wrote it"):
        OutputFolder(out, command="test")


def test_output_folder_foreign_file_folder_and_legacy_report(home, tmp_path):
    work = tmp_path / "work"
    f = work / "afile"
    f.write_text("keep")
    with pytest.raises(OutputError, match="is a file; pass --force"):
        OutputFolder(f, command="test")
    g = _make(f, {"x": "1"}, force=True)
    assert g.moved_aside.read_text() == "keep" and (f / "x").read_text() == "1"
    d = work / "theirs"
    (d / "sub").mkdir(parents=True)
    (d / "sub" / "a.txt").write_text("a")
    with pytest.raises(OutputError, match="did not write"):
        OutputFolder(d, command="test")
    assert (d / "sub" / "a.txt").read_text() == "a"
    empty = work / "empty"
    empty.mkdir()
    _make(empty, {"x": "1"})
    assert (empty / "x").read_text() == "1"
    legacy = work / "old-report"  # a report of an older pkmsens: its marker, no manifest
    legacy.mkdir()
    (legacy / ".pkmsens-report").write_text("{}")
    (legacy / "index.html").write_text("old")
    h = _make(legacy, {"index.html": "new"})
    assert h.moved_aside is not None and (h.moved_aside / "index.html").read_text() == "old"


def test_a_link_inside_an_own_folder_makes_it_foreign(home, tmp_path):
    out = tmp_path / "work" / "r"
    _make(out, {"index.html": "one"})
    victim = tmp_path / "victim.txt"
    victim.write_text("victim")
    (out / "index.html").unlink()
    (out / "index.html").symlink_to(victim)
    with pytest.raises(OutputError, match="symbolic link"):
        OutputFolder(out, command="test")
    g = _make(out, {"index.html": "two"}, force=True)
    assert victim.read_text() == "victim" and (g.moved_aside / "index.html").is_symlink()


# ---- named files in a shared folder (calibrate --out, firmware writers) -----------------------
def test_write_files_policy(home, tmp_path):
    out = tmp_path / "work" / "cfg"
    out.mkdir()
    (out / "printer.cfg").write_text("user's config")
    r = write_files(out, {"pkmsens.cfg": "[delta]\n", "errors.csv": b"1,2\n"}, command="test")
    assert (out / "pkmsens.cfg").read_text() == "[delta]\n" and (out / "printer.cfg").read_text() == "user's config"
    man = json.loads((out / MANIFEST).read_text())
    assert man["files"] == {"pkmsens.cfg": sha(out / "pkmsens.cfg"), "errors.csv": sha(out / "errors.csv")}
    assert r.written == [out / "pkmsens.cfg", out / "errors.csv"] and not r.moved_aside
    # its own files are replaced; the manifest keeps the others
    write_files(out, {"pkmsens.cfg": "[delta]\nx = 1\n"}, command="test")
    man = json.loads((out / MANIFEST).read_text())
    assert set(man["files"]) == {"pkmsens.cfg", "errors.csv"} and man["files"]["pkmsens.cfg"] == sha(
        out / "pkmsens.cfg"
    )
    # a file the user wrote or edited: refused (nothing written), or with force moved aside
    (out / "pkmsens.cfg").write_text("edited by hand")
    with pytest.raises(OutputError, match="changed after pkmsens wrote it"):
        write_files(out, {"errors.csv": "3\n", "pkmsens.cfg": "new"}, command="test")
    assert (out / "errors.csv").read_text() == "1,2\n"  # checked all before writing any
    with pytest.raises(OutputError, match="printer.cfg exists and was not written by pkmsens"):
        write_files(out, {"printer.cfg": "x"}, command="test")
    r = write_files(out, {"printer.cfg": "ours"}, command="test", force=True)
    (aside,) = r.moved_aside.values()
    assert aside.name.startswith("printer.cfg.old-") and aside.read_text() == "user's config"
    # a link or a FIFO in place of an output: refused even with force, the target untouched
    victim = tmp_path / "victim.txt"
    victim.write_text("victim")
    (out / "link.cfg").symlink_to(victim)
    (out / "new.cfg").symlink_to(tmp_path / "created.txt")  # dangling
    os.mkfifo(out / "fifo.cfg")
    for name in ("link.cfg", "new.cfg", "fifo.cfg"):
        with pytest.raises(OutputError, match="symbolic link|FIFO"):
            write_files(out, {name: "x"}, command="test", force=True)
    assert victim.read_text() == "victim" and not (tmp_path / "created.txt").exists()
    with pytest.raises(ValueError, match="plain file name"):
        write_files(out, {"../escape.cfg": "x"}, command="test")
    assert not [p for p in out.iterdir() if ".pkmsens-tmp-" in p.name]  # no temporary file left


def test_write_files_refuses_a_linked_folder_and_a_file_as_folder(home, tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "work" / "l").symlink_to(real)
    with pytest.raises(OutputError, match="symbolic link"):
        write_files(tmp_path / "work" / "l", {"a.json": "{}"}, command="test")
    (tmp_path / "work" / "f").write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        write_files(tmp_path / "work" / "f", {"a.json": "{}"}, command="test")
    assert list(real.iterdir()) == []


def test_calibrate_writer(home, tmp_path):
    from pkmsens.report import calibration

    out = tmp_path / "work" / "fit"
    errors = np.random.default_rng(0).normal(size=60) * 1e-3
    errors[3] = 5e-324  # the smallest subnormal: repr round-trips it exactly
    summary = {"rms_sigma": float("inf"), "chi2": float("nan"), "dof": 3}
    calibration.check_fit_output(out)
    calibration.write_fit(out, summary, errors, pkmsens.RAW_PARAMETERS)
    doc = json.loads((out / "calibration.json").read_text())  # strict JSON: inf and NaN are null
    assert doc == {"rms_sigma": None, "chi2": None, "dof": 3}
    back = np.loadtxt(out / "errors.csv", delimiter=",")
    assert back.view(np.uint64).tolist() == errors.view(np.uint64).tolist()
    assert (out / "errors.csv").read_text().splitlines()[0] == "# " + ",".join(pkmsens.RAW_PARAMETERS) + "  (mm, rad)"
    calibration.write_fit(out, summary, errors, pkmsens.RAW_PARAMETERS)  # its own files: replaced
    (out / "calibration.json").write_text("hand-edited")
    with pytest.raises(OutputError, match="calibration.json"):
        calibration.check_fit_output(out)  # before the fit
    f = tmp_path / "work" / "a-file"
    f.write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        calibration.check_fit_output(f)  # calibrate --out <existing file>: before the fit


# ---- file inputs --------------------------------------------------------------------------------
def test_read_bytes_refuses_devices_fifos_links_and_big_files(tmp_path, deadline):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)  # no writer: a blocking open would hang
    link = tmp_path / "zero"
    link.symlink_to("/dev/zero")
    t0 = time.perf_counter()
    for p, words in [
        ("/dev/zero", "character device"),
        (fifo, "FIFO"),
        (link, "character device"),
        (tmp_path, "folder"),
    ]:
        with pytest.raises(ValueError, match=words):
            _files.read_bytes(p, limit=1 << 30, what="test")
    assert time.perf_counter() - t0 < 2
    f = tmp_path / "f"
    f.write_bytes(b"x" * 10)
    assert _files.read_bytes(f, limit=10) == b"x" * 10
    with pytest.raises(ValueError, match="limit of 9 bytes"):
        _files.read_bytes(f, limit=9)
    with pytest.raises(FileNotFoundError):
        _files.read_bytes(tmp_path / "missing", limit=10)
    f.write_bytes(b"ok \xff")
    with pytest.raises(ValueError, match=r"not UTF-8 text \(byte 0xff at offset 3\)"):
        _files.read_text(f, limit=10)


def test_cli_file_inputs_fail_at_once(tmp_path, deadline):
    """--measurements and --cost on /dev/zero, a FIFO and a link to /dev/zero: one error line
    at once (a regression would hang or exhaust memory: the deadline interrupts it)."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    link = tmp_path / "zero.csv"
    link.symlink_to("/dev/zero")
    t0 = time.perf_counter()
    for src in ("/dev/zero", str(fifo), str(link)):
        for argv in (
            ["calibrate", "--machine", "linear_delta", "--measurements", src],
            ["allocate", "--position-mm", "0.05", "--cost", src],
        ):
            with pytest.raises(SystemExit) as exc:
                cli.main(argv)
            msg = str(exc.value.code)
            assert msg.startswith("error: ") and "only a regular file is read" in msg and "\n" not in msg, msg
    assert time.perf_counter() - t0 < 5


# ---- the measurements CSV ----------------------------------------------------------------------
def _sample(n, rng):
    k = max(1, n // 4)
    rho = rng.uniform(50, 200, (k, 3))
    M = pkmsens.Measurements
    return (
        M.positions(rho, rng.normal(size=(k, 3)) * 10.0 ** rng.integers(-8, 8, (k, 3)), rng.uniform(1e-3, 1, k))
        + M.poses(rho, rng.normal(size=(k, 3)), rng.normal(size=(k, 3)) * 1e-3, 0.01, rng.uniform(1e-6, 1e-3, k))
        + M.heights(rho, rng.normal(size=k), 0.01)
        + M.distances(rho, rho + 1, rng.uniform(0, 2, k), 0.01)
    )


def _same(a, b):
    for x, y in zip(a._arrays(), b._arrays()):
        assert x.dtype == y.dtype and x.shape == y.shape
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64))  # bit for bit (NaN as NaN)
        else:
            assert np.array_equal(x, y)


def test_csv_round_trip_is_bit_exact_and_every_syntax_agrees(tmp_path, rng):
    m = _sample(400, rng)
    path = tmp_path / "m.csv"
    m.save_csv(path)
    _same(m, pkmsens.Measurements.load_csv(path))
    text = path.read_text()
    # the same file with a BOM (Excel's "CSV UTF-8"), CRLF lines, spaces and quoted cells
    variants = {
        "bom": "\ufeff" + text,
        "crlf": text.replace("\n", "\r\n"),
        "spaces": text.replace(",", " , "),
        "quoted": "\n".join(
            line if line.startswith("#") or line.startswith("kind") else ",".join(f'"{c}"' for c in line.split(","))
            for line in text.splitlines()
        ),
    }
    for name, t in variants.items():
        p = tmp_path / f"{name}.csv"
        p.write_bytes(t.encode("utf-8"))
        _same(m, pkmsens.Measurements.load_csv(p))


@pytest.mark.parametrize(
    "cell",
    ["0_01", "\uff11", "nan", "NaN", "inf", "-inf", "Infinity", "0x10", "1e999", "1e", "1.2.3", "--1", "1d-3", " "],
)
def test_csv_only_plain_decimals(tmp_path, cell):
    m = pkmsens.Measurements.positions([[100.0, 110.0, 120.0]], [[1.0, 2.0, 3.0]], 0.01)
    p = tmp_path / "m.csv"
    m.save_csv(p)
    p.write_text(p.read_text().replace(",0.01,", f",{cell},"), encoding="utf-8")
    with pytest.raises(ValueError, match="sigma_mm") as exc:
        pkmsens.Measurements.load_csv(p)
    assert "line 3" in str(exc.value)


def test_csv_header_error_shows_the_difference(tmp_path):
    m = pkmsens.Measurements.heights([[100.0, 110.0, 120.0]], [1.0], 0.01)
    p = tmp_path / "m.csv"
    m.save_csv(p)
    for bad, shown in [("rho2\u200b_mm", r"'rho2\u200b_mm'"), ("\u0445_mm", r"'\u0445_mm'")]:
        col = "rho2_mm" if "rho2" in bad else "x_mm"
        p.write_text(p.read_text(encoding="utf-8").replace(col, bad, 1), encoding="utf-8")
        with pytest.raises(ValueError) as exc:
            pkmsens.Measurements.load_csv(p)
        msg = str(exc.value)
        assert shown in msg and msg.isascii(), msg  # never a header that prints like the expected one
        p.write_text(p.read_text(encoding="utf-8").replace(bad, col, 1), encoding="utf-8")
    # a BOM in the middle of the file (a concatenation) is a bad kind, shown escaped
    p.write_text(p.read_text() + "\ufeffheight,1,2,3,,,,,,,,,,1,,0.01,\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"kind must be one of .*'\\ufeffheight'"):
        pkmsens.Measurements.load_csv(p)


def test_csv_row_errors_name_the_line(tmp_path):
    p = tmp_path / "m.csv"
    pkmsens.Measurements.heights([[1.0, 2.0, 3.0]] * 3, [1.0, 2.0, 3.0], 0.01).save_csv(p)
    lines = p.read_text().splitlines()
    for i, new, words in [
        (3, lines[3].replace(",0.01,", ",-0.01,"), "line 4: sigma_mm must be > 0"),
        (4, lines[4].replace(",,3.0,", ",,,"), "line 5: column height_mm is required"),
        (4, lines[4].replace("0,3.0,", "0,,"), "line 5: column rho3_mm is required"),
        (2, lines[2] + ",", "line 3: expected 17 cells, got 18"),
        (2, lines[2].replace("height", "velocity"), "line 3: kind must be one of"),
    ]:
        p.write_text("\n".join(lines[:i] + [new] + lines[i + 1 :]) + "\n")
        with pytest.raises(ValueError, match=words):
            pkmsens.Measurements.load_csv(p)


def test_csv_is_linear_time(tmp_path, rng):
    """The parse of 20,000 rows takes about 10 times the parse of 2,000 (the quadratic loader
    took 100 times: 0.15 s and 26 s here); the best of three runs, against noise."""
    times = {}
    small = tmp_path / "small.csv"
    _sample(400, rng).save_csv(small)
    head, rows = small.read_text().splitlines()[:2], small.read_text().splitlines()[2:]
    for n in (2000, 20000):
        p = tmp_path / f"m{n}.csv"
        p.write_text("\n".join(head + rows * (n // len(rows))) + "\n")
        best = np.inf
        for _ in range(3 if n < 10000 else 2):
            t0 = time.perf_counter()
            m = pkmsens.Measurements.load_csv(p)
            best = min(best, time.perf_counter() - t0)
        assert len(m) == n
        times[n] = best
    assert times[20000] < 30 * times[2000], times
    assert times[20000] < 2.0, times


def test_save_csv_never_writes_through_a_link(tmp_path):
    m = pkmsens.Measurements.heights([[1.0, 2.0, 3.0]], [1.0], 0.01)
    victim = tmp_path / "victim.txt"
    victim.write_text("victim")
    (tmp_path / "m.csv").symlink_to(victim)
    with pytest.raises(ValueError, match="symbolic link"):
        m.save_csv(tmp_path / "m.csv")
    assert victim.read_text() == "victim"
    m.save_csv(tmp_path / "n.csv")
    m.save_csv(tmp_path / "n.csv")  # a regular file is replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv", "n.csv", "victim.txt"]


# ---- unclear errors of the command line --------------------------------------------------------
def test_stdout_full_or_closed_is_one_error_line():
    for shell in ('exec "$0" -m pkmsens machines >/dev/full', 'exec "$0" -m pkmsens machines >&-'):
        r = subprocess.run(["sh", "-c", shell, sys.executable], capture_output=True, text=True, timeout=120)
        assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and "standard output" in lines[0], r.stderr


def test_tolerance_validates_before_printing():
    r = subprocess.run(
        [sys.executable, "-m", "pkmsens", "tolerance", "--orientation-deg", "inf"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 1 and r.stdout == "", r.stdout
    assert r.stderr.strip() == "error: --orientation-deg must be a finite number in [0, 180] deg, got inf"


def test_large_angle_warning_speaks_of_angle_deg(capsys):
    assert cli.main(["tolerance", "--angle-deg", "10"]) == 0
    out = capsys.readouterr()
    assert "--angle-deg 10 deg" in out.err and "deg2rad" not in out.err and "radians" not in out.err
    assert "worst case" in out.out
    m = pkmsens.Orthoglide()  # the numbers are those of 10 deg, as typed
    with pytest.warns(UserWarning, match="radians"):
        tol = pkmsens.Tolerances(length=0.05, angle=np.radians(10))
    wc = m.worst_case(m.points["Q1"], tol)
    assert f"|dp| <= {wc.position:.5f} mm" in out.out


def test_allocate_loose_requirement_is_a_user_message(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["allocate", "--position-mm", "1e9"])
    msg = str(exc.value.code)
    assert msg == "error: --position-mm must be a finite number in (0, 1000] mm, got 1e+09"
    assert "values[0]" not in msg


def _reference_load(text):
    """A second, plain reader of the measurements CSV (csv module, one regex per cell), written
    from the format's description: the arrays of Measurements, or ValueError."""
    import csv
    import re

    number = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")
    need = {
        "position": (1, 2, 3, 7, 8, 9, 15),
        "pose": (1, 2, 3, 7, 8, 9, 10, 11, 12, 15, 16),
        "height": (1, 2, 3, 13, 15),
        "distance": (1, 2, 3, 4, 5, 6, 14, 15),
    }
    text = text.lstrip("\ufeff")
    lines = [x for x in text.splitlines() if x.strip() and not x.strip().startswith("#")]
    rows = [next(csv.reader([x], strict=True)) for x in lines]
    if tuple(c.strip() for c in rows[0]) != pkmsens.measurements.CSV_COLUMNS or len(rows) < 2:
        raise ValueError("header")
    out = []
    for row in rows[1:]:
        cells = [c.strip() for c in row]
        if len(cells) != 17 or cells[0] not in need:
            raise ValueError("row")
        x = {}
        for j in range(1, 17):
            if cells[j] == "":
                if j in need[cells[0]]:
                    raise ValueError("required")
            elif not number.fullmatch(cells[j]):
                raise ValueError("number")
            elif j in need[cells[0]]:
                x[j] = float(cells[j])
                if not np.isfinite(x[j]):
                    raise ValueError("finite")
        if x[15] <= 0 or (cells[0] == "pose" and x[16] <= 0) or (cells[0] == "distance" and x[14] < 0):
            raise ValueError("range")
        out.append((cells[0], x))
    nan = np.nan
    kind = np.array([pkmsens.measurements.KINDS.index(k) for k, _ in out], dtype=np.int32)
    rho = np.array([[x[1], x[2], x[3]] for _, x in out])
    rho_b = np.array([[x[4], x[5], x[6]] if k == "distance" else [nan] * 3 for k, x in out])
    value = np.array(
        [
            [x[7], x[8], x[9]] + ([x[10], x[11], x[12]] if k == "pose" else [nan] * 3)
            if k in ("position", "pose")
            else [x[13] if k == "height" else x[14]] + [nan] * 5
            for k, x in out
        ]
    )
    sigma = np.array([x[15] for _, x in out])
    sigma_angle = np.array([x[16] if k == "pose" else nan for k, x in out])
    return kind, rho, rho_b, value, sigma, sigma_angle


def test_csv_mutations_agree_with_a_second_reader(tmp_path):
    """300 mutated files (a cell replaced, a comma added or removed, quotes): load_csv accepts
    exactly what the reference reader accepts, with bit-identical arrays."""
    rng = np.random.default_rng(7)
    base = tmp_path / "base.csv"
    _sample(8, rng).save_csv(base)
    lines = base.read_text().splitlines()
    tokens = ["", " ", "nan", "1e5", "-0", "1_0", "x", "\uff11", '"2.5"', "+.5", "5.", "1e999", "-1", "0", " 3 "]
    tokens += ["position", "pose", "height", "distance", "0x10", "1e", "--1", "7e-320"]
    accepted = rejected = 0
    p = tmp_path / "m.csv"
    for _ in range(300):
        mutated = list(lines)
        i = int(rng.integers(2, len(lines)))
        cells = mutated[i].split(",")
        what = rng.integers(4)
        if what == 0:
            cells[int(rng.integers(len(cells)))] = tokens[int(rng.integers(len(tokens)))]
        elif what == 1:
            cells.insert(int(rng.integers(len(cells))), tokens[int(rng.integers(len(tokens)))])
        elif what == 2:
            del cells[int(rng.integers(len(cells)))]
        else:
            j = int(rng.integers(1, len(cells)))
            cells[j] = f'"{cells[j]}"'
        mutated[i] = ",".join(cells)
        text = "\n".join(mutated) + "\n"
        p.write_text(text, encoding="utf-8")
        try:
            ref = _reference_load(text)
        except ValueError:
            with pytest.raises(ValueError):
                pkmsens.Measurements.load_csv(p)
            rejected += 1
            continue
        got = pkmsens.Measurements.load_csv(p)._arrays()
        for x, y in zip(got, ref):
            assert x.shape == y.shape and np.array_equal(x.view(np.uint8), np.asarray(y, dtype=x.dtype).view(np.uint8))
        accepted += 1
    assert accepted > 50 and rejected > 50, (accepted, rejected)
