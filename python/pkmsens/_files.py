"""The file policy of pkmsens: one safe reader for every file input and one output-folder policy
for every command that writes (docs/cli.md#output-folders).

Reading (:func:`read_bytes`, :func:`read_text`): regular files only, opened without blocking
(``O_NONBLOCK``, then ``fstat``: a FIFO, a device such as ``/dev/zero`` or a link to one is refused
at once) and read to at most ``limit + 1`` bytes, so a file larger than the limit is refused
without reading it whole.

Writing: every output lands in a folder (``--out DIR``) checked by :func:`check_output_folder`:
never ``/``, a top-level folder (``/tmp``, ``/home``), a system folder (``/usr``, ``/etc``,
``/dev``, ``/proc``, ...), nor a folder that is or contains the home folder or the current
folder; never a symbolic link (pkmsens writes through no link) or a non-folder. pkmsens records
what it wrote in a manifest ``.pkmsens-manifest.json`` (file names and SHA-256 of their
content) and replaces only files that the manifest lists with their content unchanged; anything
else is refused, or with ``force`` moved aside (``NAME.old-YYYYMMDDTHHMMSS``), never deleted.
Two ways to write:

* :class:`OutputFolder` (``reproduce``, ``design-report``, ``calibration-study``): the command owns
  the folder; it is built in a temporary sibling ``.NAME.pkmsens-tmp-PID`` and renamed into place
  when complete, so a failed or killed run leaves the previous folder whole.
* :func:`write_files` (``calibrate --out`` and the firmware writers): a few named files put into a
  folder that may hold other files (a printer's configuration folder); each file is written to a
  temporary file in the folder and moved into place with ``os.replace``.

Every refusal or I/O error raises :class:`OutputError` (a file input: ``ValueError`` or
``OSError``) with a message naming the path; the commands print it as ``error: ...`` and exit 1.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import pathlib
import pwd
import re
import shutil
import stat
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

from ._core import __version__

MANIFEST = ".pkmsens-manifest.json"
LEGACY_MARKER = ".pkmsens-report"  # reports of pkmsens 0.x before the manifest

# Folders (and everything below them) no command writes into. /var is one, except its
# temporary folders (/var/tmp; /var/folders holds macOS's per-user temporary folders).
SYSTEM_FOLDERS = (
    "/bin",
    "/boot",
    "/dev",
    "/etc",
    "/lib",
    "/lib32",
    "/lib64",
    "/libx32",
    "/opt",
    "/proc",
    "/run",
    "/sbin",
    "/sys",
    "/usr",
    "/var",
    "/System",
    "/Library",
    "/Applications",
    "/private/etc",
    "/private/var",
)
SYSTEM_EXCEPTIONS = ("/var/tmp", "/var/folders", "/private/var/tmp", "/private/var/folders")

_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._+-]{0,199}")
_STALE_RE = re.compile(r"^\.(?P<name>.+)\.pkmsens-(?:tmp|old)-(?P<pid>\d+)$")
_MAX_ENTRIES = 20000  # a folder with more entries than this is not taken for a pkmsens output
_MAX_MANIFEST = 4 << 20
_MAX_OUTPUT = 1 << 30  # bytes of one output file that pkmsens hashes to recognise it


class OutputError(ValueError):
    """An output cannot be written (a refused folder or file, an I/O error); the message says
    which path, why, and what is allowed. A ValueError, as every bad argument of the library."""


# ---- reading -----------------------------------------------------------------------------------
_KIND_NAMES = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def _what(mode: int) -> str:
    return "a symbolic link" if stat.S_ISLNK(mode) else _kind(mode)


def _kind(mode: int) -> str:
    for test, name in _KIND_NAMES:
        if test(mode):
            return name
    return "not a regular file"


def read_bytes(path, *, limit: int, what: str = "file") -> bytes:
    """The content of the regular file ``path``, at most ``limit`` bytes.

    Opens without blocking and refuses anything but a regular file (a FIFO, ``/dev/zero``, a
    link to a device, a folder) with a ``ValueError`` before reading; reads at most ``limit + 1``
    bytes and refuses a larger file with a ``ValueError`` naming the limit. ``what`` names the
    input in the messages (e.g. ``"--cost"``). A file that cannot be opened raises the
    ``OSError`` of the system (``FileNotFoundError``, ``PermissionError``) with its name."""
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise TypeError(f"{what} must be a file name, got {type(path).__name__}")
    name = os.fspath(path)
    if not isinstance(name, str) or not name or "\0" in name:
        raise ValueError(f"{what} must be a file name, got {name!r}")
    # stat first: a device is not even opened (opening some has effects: a tape rewinds, a
    # watchdog arms); then fstat of what was opened, should the name have changed meanwhile.
    st = os.stat(name)
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{what} {name} is {_kind(st.st_mode)}; only a regular file is read")
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    fd = os.open(name, flags)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{what} {name} is {_kind(st.st_mode)}; only a regular file is read")
        if st.st_size > limit:
            raise ValueError(f"{what} {name} has {st.st_size} bytes, more than the limit of {limit} bytes")
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise ValueError(f"{what} {name} is larger than the limit of {limit} bytes")
        return b"".join(chunks)
    finally:
        os.close(fd)


def read_text(path, *, limit: int, what: str = "file") -> str:
    """:func:`read_bytes` decoded as UTF-8; a byte-order mark (Excel's "CSV UTF-8") is dropped.
    Text that is not UTF-8 raises a ``ValueError`` naming the offset of the first bad byte."""
    data = read_bytes(path, limit=limit, what=what)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{what} {os.fspath(path)} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None


# ---- where an output may go --------------------------------------------------------------------
def _is_within(p: pathlib.PurePath, top: pathlib.PurePath) -> bool:
    return p == top or top in p.parents


def _protected() -> list[tuple[pathlib.Path, str]]:
    """Folders that an output folder may not be or contain: the home folder (``$HOME`` and the
    user's entry in the password database) and the current folder, as given and resolved."""
    out = []
    homes = [os.environ.get("HOME", "")]
    try:
        homes.append(pwd.getpwuid(os.getuid()).pw_dir)
    except (KeyError, OSError):
        pass
    for h in homes:
        if h and os.path.isabs(h):
            out += [(pathlib.Path(os.path.normpath(h)), "the home folder")]
            out += [(pathlib.Path(os.path.realpath(h)), "the home folder")]
    try:
        cwd = os.getcwd()
        out += [(pathlib.Path(cwd), "the current folder"), (pathlib.Path(os.path.realpath(cwd)), "the current folder")]
    except OSError:
        pass
    return out


def _refuse_location(p: pathlib.Path, text: str, option: str) -> None:
    if p == p.parent or p.parent == p.parent.parent:
        raise OutputError(
            f"{option} {text}: {p} is the root or a top-level folder; choose a folder of its own below it "
            "(e.g. ./report)"
        )
    for top, what in _protected():
        if _is_within(top, p):
            which = "is" if top == p else "contains"
            raise OutputError(f"{option} {text}: {p} {which} {what}; choose a folder of its own (e.g. ./report)")
    for s in SYSTEM_FOLDERS:
        if _is_within(p, pathlib.Path(s)) and not any(_is_within(p, pathlib.Path(e)) for e in SYSTEM_EXCEPTIONS):
            raise OutputError(f"{option} {text}: {p} is in the system folder {s}; pkmsens does not write there")


def check_output_folder(out, *, option: str = "--out") -> pathlib.Path:
    """Check that ``out`` may be an output folder; returns its absolute path (not resolved).

    Refused with :class:`OutputError`: an empty name; ``/`` or a top-level folder; a folder that
    is or contains the home folder or the current folder; a folder in a system folder
    (:data:`SYSTEM_FOLDERS`), where ``out`` is taken both as written and with every symbolic
    link resolved; ``out`` itself a symbolic link; ``out`` a FIFO, device or socket. Whether an
    existing folder or file may be replaced is decided by the writers (:class:`OutputFolder`,
    :func:`write_files`)."""
    if isinstance(out, bytes) or not isinstance(out, (str, os.PathLike)):
        raise OutputError(f"{option} must name a folder, got {type(out).__name__}")
    text = os.fspath(out)
    if not isinstance(text, str) or not text.strip():
        raise OutputError(f"{option} must name a folder, got an empty string")
    if "\0" in text:
        raise OutputError(f"{option} must name a folder, got a name with a NUL character")
    dest = pathlib.Path(os.path.normpath(os.path.abspath(os.path.expanduser(text))))
    _refuse_location(dest, text, option)
    _refuse_location(pathlib.Path(os.path.realpath(dest)), text, option)
    try:
        st = os.lstat(dest)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(f"{option} {text}: {_describe(exc)}") from exc
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise OutputError(
                f"{option} {text} is a symbolic link; pkmsens writes through no link: remove it or choose "
                "another folder"
            )
        if not (stat.S_ISDIR(st.st_mode) or stat.S_ISREG(st.st_mode)):
            raise OutputError(f"{option} {text} is {_kind(st.st_mode)}, not a folder")
    parent = pathlib.Path(os.path.realpath(dest.parent))
    if parent.exists() and not parent.is_dir():
        raise OutputError(f"{option} {text}: {dest.parent} is not a folder")
    return dest


def _describe(exc: OSError) -> str:
    where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
    return f"{exc.strerror or exc}{where}"


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _aside_name(name: str, exists) -> str:
    stamp = time.strftime("%Y%m%dT%H%M%S")
    cand, i = f"{name}.old-{stamp}", 1
    while exists(cand):
        cand, i = f"{name}.old-{stamp}-{i}", i + 1
    return cand


def _manifest_doc(command: str, files: Mapping[str, str], info: Mapping | None) -> bytes:
    doc = {
        "written_by": "pkmsens",
        "pkmsens": __version__,
        "command": command,
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        **(dict(info) if info else {}),
        "files": dict(sorted(files.items())),
    }
    return (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode()


def _parse_manifest(data: bytes) -> dict | None:
    try:
        doc = json.loads(data.decode("utf-8"))
    except (ValueError, UnicodeDecodeError):
        return None
    if not isinstance(doc, dict) or doc.get("written_by") != "pkmsens" or not isinstance(doc.get("files"), dict):
        return None
    files = doc["files"]
    if not all(isinstance(k, str) and isinstance(v, str) for k, v in files.items()):
        return None
    return doc


def read_manifest(folder) -> dict | None:
    """The manifest of an output folder (a dict with ``files``: name -> SHA-256), or None if the
    folder has no valid one (a missing, linked, oversized or malformed manifest)."""
    try:
        data = read_bytes(_no_link(pathlib.Path(folder) / MANIFEST), limit=_MAX_MANIFEST, what="manifest")
    except (OSError, ValueError):
        return None
    return _parse_manifest(data)


def _no_link(p: pathlib.Path) -> pathlib.Path:
    if p.is_symlink():
        raise ValueError(f"{p} is a symbolic link")
    return p


# ---- a folder owned by one command -------------------------------------------------------------
def _survey(dest: pathlib.Path) -> tuple[str, str]:
    """What dest holds: (state, detail). States: missing, empty, ours, legacy, foreign, file."""
    try:
        st = os.lstat(dest)
    except FileNotFoundError:
        return "missing", ""
    if stat.S_ISLNK(st.st_mode):
        return "link", ""
    if stat.S_ISREG(st.st_mode):
        return "file", ""
    if not stat.S_ISDIR(st.st_mode):
        return "special", _kind(st.st_mode)
    with os.scandir(dest) as it:
        if next(it, None) is None:
            return "empty", ""
    man = read_manifest(dest)
    if man is None:
        return ("legacy", "") if _is_legacy_report(dest) else ("foreign", "it has no pkmsens manifest")
    files, dirs = man["files"], set()
    for rel in files:
        parts = pathlib.PurePosixPath(rel).parts
        dirs.update("/".join(parts[:i]) for i in range(1, len(parts)))
    count = 0
    stack = [""]
    while stack:
        sub = stack.pop()
        with os.scandir(dest / sub if sub else dest) as it:
            for e in it:
                count += 1
                if count > _MAX_ENTRIES:
                    return "foreign", f"it has more than {_MAX_ENTRIES} entries"
                rel = f"{sub}/{e.name}" if sub else e.name
                if e.is_symlink():
                    return "foreign", f"{rel} is a symbolic link"
                if e.is_dir(follow_symlinks=False):
                    if rel not in dirs:
                        return "foreign", f"{rel}/ was not written by pkmsens"
                    stack.append(rel)
                elif e.is_file(follow_symlinks=False):
                    if rel == MANIFEST:
                        continue
                    if rel not in files:
                        return "foreign", f"{rel} was not written by pkmsens"
                    try:
                        data = read_bytes(e.path, limit=_MAX_OUTPUT, what=rel)
                    except (OSError, ValueError):
                        return "foreign", f"{rel} cannot be read"
                    if _sha256(data) != files[rel]:
                        return "foreign", f"{rel} was changed after pkmsens wrote it"
                else:
                    return "foreign", f"{rel} is {_kind(e.stat(follow_symlinks=False).st_mode)}"
    return "ours", ""


def _is_legacy_report(path: pathlib.Path) -> bool:
    """A report of ``pkmsens reproduce`` written before the manifest (its marker, or its layout)."""
    if (path / LEGACY_MARKER).is_file() and not (path / LEGACY_MARKER).is_symlink():
        return True
    res = path / "data" / "results.json"
    if (path / "index.html").is_file() and (path / "report.md").is_file() and res.is_file():
        try:
            return "settings" in json.loads(read_bytes(_no_link(res), limit=64 << 20).decode("utf-8"))
        except (OSError, ValueError):
            return False
    return False


def is_output_folder(path) -> bool:
    """True if ``path`` is a folder that pkmsens wrote and nobody changed since (its manifest
    lists every file in it, with the same content), or a report of an older pkmsens."""
    return _survey(pathlib.Path(path))[0] in ("ours", "legacy")


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


@dataclass
class OutputFolder:
    """A folder owned by one command (``reproduce``, ``design-report``, ``calibration-study``).

    ``OutputFolder(out, command=..., force=False)`` checks ``out`` at once (before any
    computation: :func:`check_output_folder`, and whether an existing ``out`` may be replaced);
    ``open()`` creates the temporary sibling folder ``tmp`` to write into; ``commit(info)`` writes
    the manifest (every file in ``tmp`` with its SHA-256, plus ``info``) and moves the folder into
    place; ``discard()`` removes it. An existing ``out`` is replaced only if it is empty or a
    pkmsens output nobody changed (its old files are then deleted, file by file as listed);
    a report of an older pkmsens (no manifest) is moved aside; anything else is refused, or
    with ``force`` moved aside to ``NAME.old-TIMESTAMP`` (``moved_aside`` says where), never
    deleted. Symbolic links, devices and FIFOs are refused even with ``force``."""

    out: str | os.PathLike
    command: str
    force: bool = False
    option: str = "--out"
    dest: pathlib.Path = field(init=False)
    tmp: pathlib.Path = field(init=False)
    moved_aside: pathlib.Path | None = field(init=False, default=None)

    def __post_init__(self):
        self.dest = check_output_folder(self.out, option=self.option)
        self.tmp = self.dest.parent / f".{self.dest.name}.pkmsens-tmp-{os.getpid()}"
        self._check_replace(self._survey())

    def _survey(self) -> tuple[str, str]:
        try:
            return _survey(self.dest)
        except OSError as exc:
            raise OutputError(f"{self.option} {self.out}: {_describe(exc)}") from exc

    def _check_replace(self, survey, during=False) -> None:
        state, detail = survey
        text = f"{self.option} {os.fspath(self.out)}"
        if during and state in ("file", "foreign") and not self.force:
            raise OutputError(f"{self.dest} changed during the run ({detail or 'now a file'}); nothing was replaced")
        if state == "link":
            raise OutputError(f"{text} is a symbolic link; pkmsens writes through no link")
        if state == "special":
            raise OutputError(f"{text} is {detail}, not a folder")
        if state == "file" and not self.force:
            raise OutputError(
                f"{text} exists and is a file; pass --force to move it aside (to {self.dest.name}.old-TIMESTAMP)"
            )
        if state == "foreign" and not self.force:
            raise OutputError(
                f"{text} is a folder that pkmsens did not write ({detail}); choose another folder, or pass "
                f"--force to move it aside (to {self.dest.name}.old-TIMESTAMP)"
            )

    def open(self) -> pathlib.Path:
        """Create the temporary folder (and the missing parents of dest); removes the temporary
        folders of dead runs. Returns the folder to write into."""
        try:
            os.makedirs(self.dest.parent, exist_ok=True)
            self._remove_stale()
            if os.path.lexists(self.tmp):
                shutil.rmtree(self.tmp)
            os.mkdir(self.tmp, 0o777)
        except OSError as exc:
            raise OutputError(f"cannot create the output folder next to {self.dest}: {_describe(exc)}") from exc
        return self.tmp

    def _remove_stale(self) -> None:
        for p in self.dest.parent.iterdir():
            m = _STALE_RE.match(p.name)
            if m and m.group("name") == self.dest.name and not _pid_alive(int(m.group("pid"))):
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p, ignore_errors=True)

    def _files(self) -> dict[str, str]:
        files = {}
        for root, dirs, names in os.walk(self.tmp):
            for n in names + [d for d in dirs if os.path.islink(os.path.join(root, d))]:
                p = os.path.join(root, n)
                rel = os.path.relpath(p, self.tmp).replace(os.sep, "/")
                if rel == MANIFEST:
                    continue
                files[rel] = _sha256(read_bytes(p, limit=_MAX_OUTPUT, what=rel))
        return files

    def commit(self, info: Mapping | None = None) -> pathlib.Path:
        """Write the manifest last, then move the finished folder to dest; returns dest."""
        old = self.dest.parent / f".{self.dest.name}.pkmsens-old-{os.getpid()}"
        try:
            files = self._files()
            _write_atomic(self.tmp, MANIFEST, _manifest_doc(self.command, files, info))
            survey = self._survey()
            self._check_replace(survey, during=True)
            state = survey[0]
            previous = None
            if state in ("ours",):
                previous = read_manifest(self.dest)
                os.rename(self.dest, old)
            elif state in ("legacy", "file", "foreign"):
                aside = self.dest.parent / _aside_name(self.dest.name, lambda n: os.path.lexists(self.dest.parent / n))
                os.rename(self.dest, aside)
                self.moved_aside = aside
            try:
                os.rename(self.tmp, self.dest)  # onto nothing, or an empty folder
            except OSError:
                if previous is not None:
                    os.rename(old, self.dest)
                elif self.moved_aside is not None:
                    os.rename(self.moved_aside, self.dest)
                    self.moved_aside = None
                raise
            if previous is not None:
                _remove_listed(old, previous["files"])
        except OSError as exc:
            raise OutputError(f"cannot move the output into {self.dest}: {_describe(exc)}") from exc
        return self.dest

    def discard(self) -> None:
        """Remove the temporary folder (after a failure or an interrupt)."""
        if self.tmp.is_dir() and not self.tmp.is_symlink():
            shutil.rmtree(self.tmp, ignore_errors=True)


def _remove_listed(folder: pathlib.Path, files: Mapping[str, str]) -> None:
    """Delete the files a manifest lists (regular files only), then the emptied folders; anything
    that is not listed (it appeared meanwhile) stays, and so does its folder."""
    for rel in [*files, MANIFEST]:
        p = folder / rel
        try:
            if stat.S_ISREG(os.lstat(p).st_mode):
                os.unlink(p)
        except OSError:
            pass
    dirs = sorted({str(pathlib.PurePosixPath(r).parent) for r in files} - {"."}, key=len, reverse=True)
    for d in [*dirs, ""]:
        try:
            os.rmdir(folder / d if d else folder)
        except OSError:
            pass


# ---- named files in a shared folder -----------------------------------------------------------
def _write_atomic(folder, name: str, data: bytes, dir_fd: int | None = None) -> None:
    """Write data to folder/name: a temporary file in the same folder, fsync, os.replace."""
    tmp = f".{name}.pkmsens-tmp-{os.getpid()}"
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    kw = {"dir_fd": dir_fd} if dir_fd is not None else {}
    base = "" if dir_fd is not None else os.fspath(folder)
    tpath, npath = os.path.join(base, tmp), os.path.join(base, name)
    try:
        os.unlink(tpath, **kw)  # our own leftover (a dead run with the same pid)
    except FileNotFoundError:
        pass
    fd = os.open(tpath, flags, 0o666, **kw)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        rkw = {"src_dir_fd": dir_fd, "dst_dir_fd": dir_fd} if dir_fd is not None else {}
        os.replace(tpath, npath, **rkw)
    except BaseException:
        try:
            os.unlink(tpath, **kw)
        except OSError:
            pass
        raise


@dataclass
class WriteResult:
    """What :func:`write_files` did: ``folder``, the ``written`` paths and the files it
    ``moved_aside`` (original -> new path; only with ``force``)."""

    folder: pathlib.Path
    written: list[pathlib.Path]
    moved_aside: dict[pathlib.Path, pathlib.Path]


def _open_folder(dest: pathlib.Path, create: bool) -> int:
    if create:
        os.makedirs(dest, exist_ok=True)
    flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    return os.open(dest, flags)


def _plan(fd: int, names, force: bool, where: str) -> tuple[dict | None, list[str]]:
    """The manifest of the folder and the existing files to move aside; refuses what may not
    be replaced."""
    try:
        st = os.lstat(MANIFEST, dir_fd=fd)
    except FileNotFoundError:
        st = None
    manifest, aside = None, []
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(f"{where}/{MANIFEST} is {_what(st.st_mode)}; nothing was written")
        mfd = os.open(MANIFEST, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0), dir_fd=fd)
        with os.fdopen(mfd, "rb") as f:
            manifest = _parse_manifest(f.read(_MAX_MANIFEST + 1))
        if manifest is None:
            if not force:
                raise OutputError(
                    f"{where}/{MANIFEST} is not a pkmsens manifest; remove it, or pass --force to move it aside"
                )
            aside.append(MANIFEST)
    listed = manifest["files"] if manifest else {}
    for name in names:
        try:
            st = os.lstat(name, dir_fd=fd)
        except FileNotFoundError:
            continue
        if stat.S_ISLNK(st.st_mode):
            raise OutputError(f"{where}/{name} is a symbolic link; pkmsens writes through no link; nothing was written")
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(f"{where}/{name} is {_kind(st.st_mode)}; nothing was written")
        ours = False
        if name in listed:
            nfd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0), dir_fd=fd)
            with os.fdopen(nfd, "rb") as f:
                ours = _sha256(f.read(_MAX_OUTPUT + 1)) == listed[name]
        if not ours:
            if not force:
                why = "was changed after pkmsens wrote it" if name in listed else "was not written by pkmsens"
                raise OutputError(
                    f"{where}/{name} exists and {why}; nothing was written: choose another folder, or pass "
                    f"--force to move it aside (to {name}.old-TIMESTAMP)"
                )
            aside.append(name)
    return manifest, aside


def check_files(out, names, *, force: bool = False, option: str = "--out") -> pathlib.Path:
    """Check, before any computation, that :func:`write_files` may write ``names`` into ``out``
    (the same rules; creates nothing). Returns the absolute folder path; raises OutputError."""
    dest = check_output_folder(out, option=option)
    _check_names(names)
    st = _lstat(dest)
    if st is None:
        return dest
    if not stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{option} {os.fspath(out)} exists and is not a folder")
    try:
        fd = _open_folder(dest, create=False)
    except OSError as exc:
        raise OutputError(f"{option} {os.fspath(out)}: {_describe(exc)}") from exc
    try:
        _plan(fd, names, force, os.fspath(dest))
    except OSError as exc:
        raise OutputError(f"{option} {os.fspath(out)}: {_describe(exc)}") from exc
    finally:
        os.close(fd)
    return dest


def _lstat(p):
    try:
        return os.lstat(p)
    except FileNotFoundError:
        return None


def _check_names(names) -> None:
    for name in names:
        if not isinstance(name, str) or not _NAME_RE.fullmatch(name) or name == MANIFEST or ".pkmsens-" in name:
            raise ValueError(
                f"output file name {name!r}: a plain file name (letters, digits, . _ + -) is required, no folder"
            )


def write_files(
    out,
    files: Mapping[str, bytes | str],
    *,
    command: str,
    force: bool = False,
    option: str = "--out",
    info: Mapping | None = None,
) -> WriteResult:
    """Write named files into the folder ``out`` (created if missing) under the output policy.

    ``files``: plain file name -> content (``str`` is written as UTF-8). Everything is checked
    before anything is written: ``out`` (:func:`check_output_folder`), then each name: a missing
    file is created; an existing one is replaced only if the folder's manifest lists it with its
    current content (pkmsens wrote it and nobody changed it); otherwise the call is refused
    with :class:`OutputError`, or with ``force`` the file is moved aside to
    ``NAME.old-TIMESTAMP``. Symbolic links, FIFOs and devices are refused even with ``force``.
    Each file goes to a temporary file in the folder, then ``os.replace``; the manifest
    ``.pkmsens-manifest.json`` is updated last (other files it lists are kept in it). This is
    the writer for ``calibrate --out`` and the firmware configuration writers."""
    names = list(files)
    _check_names(names)
    dest = check_output_folder(out, option=option)
    text = os.fspath(out)
    st = _lstat(dest)
    if st is not None and not stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{option} {text} exists and is not a folder")
    blobs = {n: (c.encode("utf-8") if isinstance(c, str) else bytes(c)) for n, c in files.items()}
    try:
        fd = _open_folder(dest, create=True)
    except OSError as exc:
        raise OutputError(f"{option} {text}: cannot create or open the folder: {_describe(exc)}") from exc
    written, moved = [], {}
    try:
        manifest, aside = _plan(fd, names, force, os.fspath(dest))
        for name in aside:
            new = _aside_name(name, lambda n: _exists_at(n, fd))
            os.rename(name, new, src_dir_fd=fd, dst_dir_fd=fd)
            moved[dest / name] = dest / new
        for name, data in blobs.items():
            _write_atomic(dest, name, data, dir_fd=fd)
            written.append(dest / name)
        listed = dict(manifest["files"]) if manifest else {}
        keep = {k: v for k, v in listed.items() if _exists_at(k, fd) if "/" not in k}
        keep.update({n: _sha256(d) for n, d in blobs.items()})
        _write_atomic(dest, MANIFEST, _manifest_doc(command, keep, info), dir_fd=fd)
    except OSError as exc:
        raise OutputError(f"cannot write into {dest}: {_describe(exc)}") from exc
    finally:
        os.close(fd)
    return WriteResult(dest, written, moved)


def _exists_at(name: str, fd: int) -> bool:
    try:
        os.lstat(name, dir_fd=fd)
        return True
    except FileNotFoundError:
        return False
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            return False
        raise


def write_file_atomic(path, data: bytes) -> None:
    """Write one file the caller names (a library call such as ``Measurements.save_csv``):
    a temporary file in the same folder, fsync, then ``os.replace``. An existing regular file is
    replaced; a symbolic link, folder, FIFO or device at ``path`` is refused with ValueError
    (nothing is written through a link); a missing folder raises FileNotFoundError."""
    if isinstance(path, bytes) or not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file name, got {type(path).__name__}")
    name = os.fspath(path)
    if not isinstance(name, str) or not name or "\0" in name:
        raise ValueError(f"path must be a file name, got {name!r}")
    folder, base = os.path.split(os.path.abspath(name))
    if not base:
        raise ValueError(f"path must name a file, got {name!r}")
    st = _lstat(name)
    if st is not None and not stat.S_ISREG(st.st_mode):
        what = "a symbolic link" if stat.S_ISLNK(st.st_mode) else _kind(st.st_mode)
        raise ValueError(f"{name} is {what}; only a regular file is replaced (nothing is written through a link)")
    fd = _open_folder(pathlib.Path(folder), create=False)
    try:
        _write_atomic(folder, base, data, dir_fd=fd)
    finally:
        os.close(fd)
