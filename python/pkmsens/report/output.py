"""The report folder of ``pkmsens reproduce``, written under the package's output policy.

The folder is an :class:`pkmsens._files.OutputFolder` (docs/cli.md#output-folders): built in a
temporary sibling ``.NAME.pkmsens-tmp-PID`` next to the requested ``--out NAME`` and renamed into
place only when everything (page, figures, data and, last, the manifest ``.pkmsens-manifest.json``)
has been written. A run that is killed or fails leaves the old report (or nothing) at NAME, never
a mix of two runs; the next run removes the temporary folders of dead runs. An existing NAME is
replaced only if it is a pkmsens output nobody changed (its manifest lists every file in it); a
report of an older pkmsens is moved aside; anything else is refused, or with ``force`` moved aside
to ``NAME.old-TIMESTAMP``: never deleted.

Every file operation that fails raises :class:`ReportError` with a message naming the path; the
command prints it as ``error: ...`` and exits with status 1.
"""

from __future__ import annotations

import csv
import json
import pathlib

import numpy as np

from .._files import MANIFEST, OutputError, OutputFolder, is_output_folder

FORMATS = ("png", "svg", "both")
ReportError = OutputError  # the name the report modules have always used
__all__ = ["MANIFEST", "FORMATS", "Output", "ReportError", "ReportFolder", "check_destination", "is_report", "jsonable"]


def _describe(exc: OSError) -> str:
    where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
    return f"{exc.strerror or exc}{where}"


def is_report(path: pathlib.Path) -> bool:
    """True if path is a folder written by pkmsens (its manifest lists every file in it, unchanged)
    or a report of an older pkmsens reproduce (its marker, or its layout)."""
    return is_output_folder(path)


class ReportFolder(OutputFolder):
    """The report folder of one reproduce run: an OutputFolder with figures/ and data/."""

    def open(self) -> pathlib.Path:
        root = super().open()
        try:
            for sub in ("figures", "data"):
                (root / sub).mkdir()
        except OSError as exc:
            raise ReportError(f"cannot create the report folder next to {self.dest}: {_describe(exc)}") from exc
        return root


def check_destination(out, force: bool = False, command: str = "reproduce") -> ReportFolder:
    """Check --out before any computation (the output policy: pkmsens._files); returns the
    ReportFolder to open, write and commit."""
    return ReportFolder(out, command=command, force=force)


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
