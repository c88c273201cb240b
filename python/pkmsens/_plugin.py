"""Machines loaded at runtime: ``pkmsens.load_machine("my.toml")``.

The machine file is derived and compiled into a plugin by derive (``derive/plugin.py``, shipped
with the package), cached by the hash of the file, derive, the plugin kit and the compiler, and
loaded into the core (``_core.load_plugin``): from then on it is one of ``pkmsens.machines()``,
built by ``pkmsens.machine(name)`` like a built-in machine, and pickled by its file's content.
"""

from __future__ import annotations

import hashlib
import os
import stat
import tempfile
import threading
from pathlib import Path

from . import _core, _registry
from . import _machine as mach

__all__ = ["load_machine", "plugin_cache_dir"]

MAX_FILE_BYTES = 1 << 20  # derive's own limit on a machine file
_LOCK = threading.Lock()


def plugin_cache_dir() -> Path:
    """The folder of compiled machine plugins: ``$PKMSENS_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/pkmsens/plugins`` (``~/.cache/pkmsens/plugins``).

    Returns
    -------
    pathlib.Path
        The folder (not created).

    Examples
    --------
    >>> import pathlib, pkmsens
    >>> isinstance(pkmsens.plugin_cache_dir(), pathlib.Path)
    True
    """
    env = os.environ.get("PKMSENS_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "pkmsens" / "plugins"


def _private_folder(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    st = os.lstat(folder)
    if not stat.S_ISDIR(st.st_mode):
        raise ValueError(f"the plugin cache {folder} is not a folder")
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise ValueError(
            f"the plugin cache {folder} belongs to another user: set PKMSENS_CACHE_DIR to a folder of yours"
        )
    if st.st_mode & 0o022:
        raise ValueError(
            f"the plugin cache {folder} is writable by others (mode {stat.S_IMODE(st.st_mode):o}): "
            "plugins are native code; chmod go-w it or set PKMSENS_CACHE_DIR"
        )
    return folder


def _read_file(path) -> tuple[bytes, str]:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"load_machine takes the path of a machine file (.toml), got {type(path).__name__}")
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise ValueError(f"cannot read machine file {p}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"machine file {p} is not a regular file")
    if st.st_size > MAX_FILE_BYTES:
        raise ValueError(f"machine file {p} is {st.st_size} bytes; at most {MAX_FILE_BYTES} are allowed")
    with open(p, "rb") as f:
        data = f.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(f"machine file {p} is larger than {MAX_FILE_BYTES} bytes")
    name = p.name if p.suffix == ".toml" else "machine.toml"
    return data, name


_NEEDS_DERIVE = (
    "loading a machine file needs derive and sympy: pip install 'pkmsens[derive]' "
    "(in a source checkout, run from its root or put it on PYTHONPATH)"
)


def _derive_plugin():
    """derive's plugin builder (no sympy until it derives): the package's own copy (in a wheel),
    or the source tree's."""
    try:
        from derive import plugin
    except ImportError as exc:
        raise ImportError(f"{_NEEDS_DERIVE} [{exc}]") from None
    return plugin


def _derive_machine():
    try:
        from derive import machine as derive_machine
    except ImportError as exc:
        raise ImportError(f"{_NEEDS_DERIVE} [{exc}]") from None
    return derive_machine


def _load_bytes(data: bytes, filename: str, jobs: int | None = None) -> tuple[str, object]:
    """Builds (or finds in the cache) and loads the plugin of a machine file's bytes; returns the
    machine's name and derive's Built record."""
    if not _core.plugins_supported():
        raise OSError("this build of pkmsens cannot load machine plugins (no dlopen on this platform)")
    plugin = _derive_plugin()
    cache = _private_folder(plugin_cache_dir())
    with _LOCK:
        try:
            built = plugin.lookup(data, cache)  # a cached plugin: no sympy, a few milliseconds
        except plugin.PluginError as exc:
            raise OSError(f"cannot build the plugin of {filename}: {exc}") from None
        loaded = set(_core.loaded_machines())
        builtin = tuple(i["name"] for i in _core.machines() if i["name"] not in loaded)
        if built is None:
            built = _build(plugin, data, filename, cache, jobs, builtin)
        elif built.name in builtin:
            raise ValueError(
                f"{filename}: [machine] name = {built.name!r} is a built-in machine's; "
                "rename it (a lower-case identifier of your own)"
            )
        return _register(built, data, filename)


def _build(plugin, data: bytes, filename: str, cache: Path, jobs: int | None, builtin: tuple[str, ...]):
    derive_machine = _derive_machine()
    # derive reads the file from a private copy (the bytes the cache key is computed from).
    digest = hashlib.sha256(data).hexdigest()[:16]
    with tempfile.TemporaryDirectory(prefix=".src-", dir=cache) as tmp:
        src = Path(tmp) / filename
        src.write_bytes(data)
        try:
            built = plugin.build(src, cache, jobs=jobs, reserved=builtin)
        except derive_machine.MachineFileError as exc:
            raise ValueError(str(exc).replace(str(src), filename)) from None
        except plugin.PluginError as exc:
            raise OSError(f"cannot build the plugin of {filename} ({digest}): {exc}") from None
    return built


def _register(built, data: bytes, filename: str) -> tuple[str, object]:
    previous = _registry.RUNTIME_FILES.get(built.name)  # (bytes, file name) of a machine loaded before
    if previous is not None and previous[0] != data:
        raise ValueError(
            f"a machine named {built.name!r} is already loaded from another file; rename one of them ([machine] name)"
        )
    name = _core.load_plugin(str(built.path))
    _registry.RUNTIME_FILES[name] = (data, filename)
    return name, built


def load_machine(path: str | os.PathLike, **dims: float | None) -> mach.Machine:
    """A machine from a machine file, loaded at runtime (no rebuild of pkmsens).

    The file is checked and derived as ``python -m derive`` would for a built-in machine,
    compiled into a plugin (the generated code for every number type pkmsens uses) and loaded;
    plugins are cached by the hash of the file, derive, the plugin kit and the compiler in
    :func:`plugin_cache_dir`, so a second call loads in well under a second. The machine then
    behaves like a built-in one: every analysis, ``pkmsens.machine(name)``, pickling (by the
    file's content).

    Parameters
    ----------
    path : str or os.PathLike
        The machine file (.toml; docs/machine-files.md).
    **dims : float or None
        Dimensions by name (mm); the file's defaults for the others.

    Returns
    -------
    Machine
        An instance of a Machine subclass named after the file's class_name.

    Raises
    ------
    ValueError
        A machine file derive refuses (the message says what is wrong and what is allowed), or a
        machine name already loaded from another file or built in.
    ImportError
        derive or sympy is missing (``pip install 'pkmsens[derive]'``).
    OSError
        No C++ compiler, or the plugin cannot be built or loaded.

    Examples
    --------
    >>> import pkmsens  # doctest: +SKIP
    >>> m = pkmsens.load_machine("machines/my_delta.toml", L=250.0)  # doctest: +SKIP
    """
    data, filename = _read_file(path)
    name, _ = _load_bytes(data, filename)
    return mach.machine(name, **dims)


def _rebuild_loaded_machine(data: bytes, filename: str, dims: dict, errors=None) -> mach.Machine:
    """Unpickles a machine loaded at runtime: loads its file's bytes (from the cache when built)."""
    name, _ = _load_bytes(bytes(data), filename)
    m = mach.machine(name, **dims)
    if errors is not None:
        m = m.with_errors(errors)
    return m


mach._RUNTIME_REBUILD = _rebuild_loaded_machine
