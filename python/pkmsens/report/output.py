"""The report folder, written atomically.

A report is built in a temporary sibling folder ``.NAME.pkmsens-tmp-PID`` next to the requested
``--out NAME`` and renamed into place only when everything (page, figures, data and, last, the
marker file ``.pkmsens-report``) has been written. A run that is killed or fails leaves the old
report (or nothing) at NAME, never a mix of two runs; the next run removes the temporary folders
of dead runs. An existing NAME is replaced only if it is a previous pkmsens report (it holds the
marker, or the layout of reports written before the marker existed), unless ``force``.

Every file operation that fails raises :class:`ReportError` with a message naming the path; the
command prints it as ``error: ...`` and exits with status 1.
"""

from __future__ import annotations

import csv
import json
import os
import pathlib
import re
import shutil
from dataclasses import dataclass, field

import numpy as np

MARKER = ".pkmsens-report"
FORMATS = ("png", "svg", "both")
_TMP_RE = re.compile(r"^\.(?P<name>.+)\.pkmsens-(?:tmp|old)-(?P<pid>\d+)$")


class ReportError(Exception):
    """A report cannot be written (bad --out, refused overwrite, I/O error); the message says why."""


def _describe(exc: OSError) -> str:
    where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
    return f"{exc.strerror or exc}{where}"


def is_report(path: pathlib.Path) -> bool:
    """True if path is a folder written by pkmsens reproduce (marker, or the pre-marker layout)."""
    if (path / MARKER).is_file():
        return True
    res = path / "data" / "results.json"
    if (path / "index.html").is_file() and (path / "report.md").is_file() and res.is_file():
        try:
            return "settings" in json.loads(res.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return False
    return False


def check_destination(out: str | os.PathLike, force: bool = False) -> pathlib.Path:
    """Validate --out before any computation; returns the absolute destination path."""
    text = os.fspath(out)
    if not text.strip():
        raise ReportError("--out must name a folder, got an empty string")
    dest = pathlib.Path(text).expanduser().absolute()
    dest = pathlib.Path(os.path.normpath(dest))
    cwd, home = pathlib.Path.cwd().absolute(), pathlib.Path.home().absolute()
    if dest.name in ("", ".", "..") or dest == dest.parent or dest == cwd or dest in cwd.parents or dest == home:
        raise ReportError(
            f"--out must name a folder of its own (not the current folder, one of its parents or "
            f"the home folder), got {text!r}"
        )
    if dest.is_symlink() and not force:
        raise ReportError(f"--out {text} is a symbolic link; pass --force to replace it")
    if dest.exists() or dest.is_symlink():
        if not dest.is_dir() or dest.is_symlink():
            if not force:
                raise ReportError(f"--out {text} exists and is not a folder; pass --force to replace it")
        elif any(dest.iterdir()) and not is_report(dest) and not force:
            raise ReportError(
                f"--out {text} is a folder that is not a pkmsens report (no {MARKER}); "
                "pass --force to replace it, or choose another folder"
            )
    parent = dest.parent
    if parent.exists() and not parent.is_dir():
        raise ReportError(f"--out {text}: {parent} is not a folder")
    return dest


@dataclass
class ReportFolder:
    """A report under construction in ``tmp``; ``commit()`` renames it to ``dest``."""

    dest: pathlib.Path
    force: bool = False
    tmp: pathlib.Path = field(init=False)

    def __post_init__(self):
        self.tmp = self.dest.parent / f".{self.dest.name}.pkmsens-tmp-{os.getpid()}"

    def open(self) -> pathlib.Path:
        """Create the temporary folder (and the parents of dest); removes leftovers of dead runs."""
        try:
            self.dest.parent.mkdir(parents=True, exist_ok=True)
            _remove_stale(self.dest)
            if self.tmp.exists():
                shutil.rmtree(self.tmp)
            self.tmp.mkdir()
            for sub in ("figures", "data"):
                (self.tmp / sub).mkdir()
        except OSError as exc:
            raise ReportError(f"cannot create the report folder next to {self.dest}: {_describe(exc)}") from exc
        return self.tmp

    def commit(self, marker: dict) -> None:
        """Write the marker last, then move the finished folder into place."""
        old = self.dest.parent / f".{self.dest.name}.pkmsens-old-{os.getpid()}"
        try:
            with open(self.tmp / MARKER, "w", encoding="utf-8") as f:
                json.dump(marker, f, indent=1)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            moved = False
            if self.dest.is_symlink() or (self.dest.exists() and not self.dest.is_dir()):
                self.dest.unlink()  # --force on a file or a link (checked before)
            elif self.dest.exists():
                if any(self.dest.iterdir()) and not is_report(self.dest) and not self.force:
                    raise ReportError(
                        f"{self.dest} changed during the run and is not a pkmsens report; nothing was replaced"
                    )
                os.rename(self.dest, old)
                moved = True
            try:
                os.rename(self.tmp, self.dest)
            except OSError:
                if moved:
                    os.rename(old, self.dest)  # put the previous report back
                raise
            if moved:
                shutil.rmtree(old, ignore_errors=True)
        except OSError as exc:
            raise ReportError(f"cannot move the report into {self.dest}: {_describe(exc)}") from exc

    def discard(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale(dest: pathlib.Path) -> None:
    for p in dest.parent.iterdir():
        m = _TMP_RE.match(p.name)
        if m and m.group("name") == dest.name and not _pid_alive(int(m.group("pid"))):
            shutil.rmtree(p, ignore_errors=True)


# ---- files of the report --------------------------------------------------------------------
def _cell(v) -> str:
    if isinstance(v, (str, np.str_)):
        return str(v)
    v = float(v)
    return repr(v) if np.isfinite(v) else "nan"


def jsonable(o):
    """numpy arrays and scalars to lists and floats (non-finite -> None), recursively."""
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return jsonable(o.tolist())
    if isinstance(o, (np.floating, float)):
        return float(o) if np.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.bool_):
        return bool(o)
    return o


class Output:
    """Writes figures/, data/ into the report folder ``root`` and keeps a list of what it wrote.

    fmt: "png", "svg" or "both" (figures; the page shows the PNG when there is one)."""

    def __init__(self, root, fmt: str = "png"):
        if fmt not in FORMATS:
            raise ReportError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
        self.root = pathlib.Path(root)
        self.fmt = fmt
        self.figures: list = []
        self.data: list[tuple[str, str]] = []

    @property
    def extensions(self) -> tuple[str, ...]:
        return ("png", "svg") if self.fmt == "both" else (self.fmt,)

    def figure_paths(self, name: str) -> list[tuple[pathlib.Path, str]]:
        """(absolute path, path relative to the page) for each figure format."""
        return [(self.root / f"figures/{name}.{ext}", f"figures/{name}.{ext}") for ext in self.extensions]

    def _guard(self, what: str):
        return _Guard(what)

    def csv(self, name: str, columns: dict, comment: str) -> str:
        """columns: name -> 1-D array (equal lengths); the comment lines start with '#'."""
        rel = f"data/{name}.csv"
        names = list(columns)
        arrs = [np.asarray(columns[k]) for k in names]
        n = len(arrs[0])
        with self._guard(rel), open(self.root / rel, "w", newline="", encoding="utf-8") as f:
            for line in comment.strip().splitlines():
                f.write(f"# {line}\n")
            w = csv.writer(f, lineterminator="\n")
            w.writerow(names)
            for i in range(n):
                w.writerow([_cell(a[i]) for a in arrs])
        self.data.append((rel, comment.strip().splitlines()[0]))
        return rel

    def json(self, name: str, obj, what: str, register: bool = True) -> str:
        rel = f"data/{name}.json"
        self.write_text(rel, json.dumps(jsonable(obj), indent=1) + "\n")
        if register:
            self.data.append((rel, what))
        return rel

    def write_text(self, rel: str, text: str) -> None:
        with self._guard(rel), open(self.root / rel, "w", encoding="utf-8") as f:
            f.write(text)


class _Guard:
    """Turns an OSError inside the block into a ReportError naming the file."""

    def __init__(self, what: str):
        self.what = what

    def __enter__(self):
        return self

    def __exit__(self, typ, exc, tb):
        if exc is not None and isinstance(exc, OSError):
            raise ReportError(f"cannot write {self.what}: {_describe(exc)}") from exc
        return False
