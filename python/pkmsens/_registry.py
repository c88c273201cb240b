"""The machines loaded at run time (``pkmsens.load_machine``): their machine files' bytes and names,
by machine name, for the features that read a file's optional tables (drawing, elastic) and for
pickling. Filled by ``_plugin``; it imports nothing of pkmsens."""

from __future__ import annotations

RUNTIME_FILES: dict[str, tuple[bytes, str]] = {}  # machine name -> (file bytes, file name)
