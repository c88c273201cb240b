"""Progress bars of long runs, drawn by ``tqdm.auto`` (``pip install "pkmsens[report]"``): a
widget in Jupyter, a text bar on a terminal. Shown only when asked for (``progress=True``), when
the session is interactive (stderr is a terminal, or the code runs in a Jupyter/IPython kernel)
and when the environment variable TQDM_DISABLE is unset, empty or false-like. Without tqdm the
run goes on without a bar (a note is logged). ``pkmsens.distributed`` shows Dask's own progress
(a widget in Jupyter) under the same rule."""

from __future__ import annotations

import logging
import os
import sys

log = logging.getLogger("pkmsens")

_FALSE = ("", "0", "false", "no", "off")


def in_notebook() -> bool:
    """Whether this code runs in a Jupyter (IPython) kernel, where tqdm.auto draws a widget."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    try:
        shell = ipython.get_ipython()
    except Exception:  # an IPython too old or half-imported
        return False
    return shell is not None and getattr(shell, "kernel", None) is not None


def enabled(progress: bool, stream=None) -> bool:
    """Whether a bar asked for with ``progress`` is shown: TQDM_DISABLE is unset, empty or
    false-like (0, false, no, off), and the session is interactive (the stream, stderr by
    default, is a terminal, or a Jupyter kernel runs the code)."""
    if not progress:
        return False
    if os.environ.get("TQDM_DISABLE", "").strip().lower() not in _FALSE:
        return False
    if in_notebook():
        return True
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


def bar(progress: bool, total: int, desc: str, unit: str = "samples"):
    """A ``tqdm.auto`` bar (a notebook widget, or text on stderr) when ``enabled(progress)``,
    else None."""
    if not enabled(progress):
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        log.info('progress bars need tqdm: pip install "pkmsens[report]"')
        return None
    return tqdm(total=total, unit=unit, unit_scale=True, leave=False, desc=desc, file=sys.stderr)
