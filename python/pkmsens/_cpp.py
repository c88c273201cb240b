"""Where an installed pkmsens wheel keeps its C++ library (the public headers, the static library,
the CMake package and the pkg-config file, under ``pkmsens/cpp/``), for C++ programs built against
a pip install (``find_package(pkmsens)``, ``pkg-config pkmsens``), as cmeel packages do."""

from __future__ import annotations

from pathlib import Path

_ROOT = Path(__file__).resolve().parent / "cpp"


def _missing(what: str) -> FileNotFoundError:
    return FileNotFoundError(
        f"this pkmsens has no C++ {what} (expected under {_ROOT}): it comes with a wheel built by "
        "`pip install pkmsens` / `pip install .`; for a CMake install of the C++ library use its prefix"
    )


def get_prefix() -> str:
    """The install prefix of the C++ library inside the package: give it as CMAKE_PREFIX_PATH
    (the folder this function returns).

    Returns
    -------
    str
        The prefix (a folder inside the installed package).

    Raises
    ------
    FileNotFoundError
        When this installation carries no C++ library (not installed from a wheel)."""
    if not (_ROOT / "include" / "pkmsens" / "pkmsens.hpp").is_file():
        raise _missing("library")
    return str(_ROOT)


def get_include() -> str:
    """The folder holding the public headers (``#include <pkmsens/pkmsens.hpp>``); Eigen is a
    separate dependency (``pkg-config --cflags eigen3``, or cmeel-eigen).

    Returns
    -------
    str
        The include folder.
    """
    return str(Path(get_prefix()) / "include")


def get_cmake_dir() -> str:
    """The folder of the CMake package (``pkmsens_DIR`` for ``find_package(pkmsens)``).

    Returns
    -------
    str
        The folder holding pkmsensConfig.cmake.
    """
    found = sorted(Path(get_prefix()).glob("lib*/cmake/pkmsens/pkmsensConfig.cmake"))
    if not found:
        raise _missing("CMake package")
    return str(found[0].parent)
