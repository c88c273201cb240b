"""Progress bars of long runs: shown only when asked for, on a terminal, and when TQDM_DISABLE
is not set; tqdm (``pip install pkmsens[report]``) draws them. Without tqdm the run goes on
without a bar (a note is logged)."""

from __future__ import annotations

import logging
import os
import sys

log = logging.getLogger("pkmsens")

_FALSE = ("", "0", "false", "no", "off")


def enabled(progress: bool, stream=None) -> bool:
    """Whether a bar asked for with ``progress`` is shown: the stream (stderr) is a terminal and
    the environment variable TQDM_DISABLE is unset, empty or false-like (0, false, no, off)."""
    if not progress:
        return False
    if os.environ.get("TQDM_DISABLE", "").strip().lower() not in _FALSE:
        return False
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


def bar(progress: bool, total: int, desc: str, unit: str = "samples"):
    """A tqdm bar (to stderr) when ``enabled(progress)``, else None."""
    if not enabled(progress):
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        log.info("progress bars need tqdm: pip install pkmsens[report]")
        return None
    return tqdm(total=total, unit=unit, unit_scale=True, leave=False, desc=desc, file=sys.stderr)
