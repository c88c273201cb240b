"""Writes the code cells of notebooks as one Python module each (IPython magics and shell lines
dropped), for static checks such as `mypy --strict` (scripts/check_types.sh).

Usage: python scripts/notebook_code.py OUT_DIR NOTEBOOK.ipynb..."""

from __future__ import annotations

import json
import pathlib
import sys


def notebook_code(path: pathlib.Path) -> str:
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    lines: list[str] = []
    for k, cell in enumerate(cells):
        if cell["cell_type"] != "code":
            continue
        lines.append(f"# cell {k}")
        for line in "".join(cell["source"]).splitlines():
            lines.append("" if line.lstrip().startswith(("%", "!")) else line)
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    out = pathlib.Path(argv[0])
    out.mkdir(parents=True, exist_ok=True)
    for name in argv[1:]:
        path = pathlib.Path(name)
        (out / f"{path.stem}.py").write_text(notebook_code(path), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
