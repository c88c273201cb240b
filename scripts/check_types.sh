#!/usr/bin/env bash
# The type checks (tools from .venv, requirements-dev.txt):
#  1. python/pkmsens/_core.pyi is what pybind11-stubgen generates from the built module (then
#     ruff-formatted); `bash scripts/check_types.sh --update` rewrites it;
#  2. mypy's stubtest: the stubs agree with the installed module pkmsens._core;
#  3. mypy --strict on the examples' code: examples/*.py and the code cells of examples/*.ipynb
#     (scripts/notebook_code.py), against the installed, annotated package.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="${PKMSENS_TOOLS_BIN:-$ROOT/.venv/bin}"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
status=0

echo "== pybind11-stubgen pkmsens._core"
(cd "$TMP" && "$BIN/pybind11-stubgen" pkmsens._core -o "$TMP/stubs" --numpy-array-use-type-var >/dev/null)
# Sorted imports and formatted as the format gate wants (ruff), so the committed stub passes it.
"$BIN/ruff" check -q --fix --select I --config "$ROOT/pyproject.toml" "$TMP/stubs/pkmsens/_core.pyi"
"$BIN/ruff" format -q --config "$ROOT/pyproject.toml" "$TMP/stubs/pkmsens/_core.pyi"
if [ "${1:-}" = "--update" ]; then
  cp "$TMP/stubs/pkmsens/_core.pyi" "$ROOT/python/pkmsens/_core.pyi"
elif ! diff -u "$ROOT/python/pkmsens/_core.pyi" "$TMP/stubs/pkmsens/_core.pyi"; then
  echo "check_types: python/pkmsens/_core.pyi is out of date: run bash scripts/check_types.sh --update" >&2
  status=1
fi

echo "== stubtest pkmsens._core"
(cd "$TMP" && "$BIN/python" -m mypy.stubtest --allowlist "$ROOT/scripts/stubtest_allowlist.txt" pkmsens._core) || status=1

echo "== mypy --strict on the examples' code"
"$BIN/python" "$ROOT/scripts/notebook_code.py" "$TMP/examples" "$ROOT"/examples/*.ipynb
shopt -s nullglob
examples=("$TMP"/examples/*.py "$ROOT"/examples/*.py)
(cd "$TMP" && "$BIN/python" -m mypy --strict --no-incremental --cache-dir "$TMP/.mypy_cache" "${examples[@]}") || status=1
exit $status
