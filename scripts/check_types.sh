#!/usr/bin/env bash
# The type checks (tools from .venv, requirements-dev.txt):
#  1. python/pkmsens/_core.pyi is what pybind11-stubgen generates from the built module (then
#     ruff-formatted); `bash scripts/check_types.sh --update` rewrites it;
#  2. mypy's stubtest: the stubs agree with the installed module pkmsens._core;
#  3. mypy --strict on the examples' code: examples/*.py and the code cells of examples/*.ipynb
#     (scripts/notebook_code.py), against the installed, annotated package, and on
#     tests/typing/overloads_pass.py (the single-pose / batch overloads resolve as documented);
#  4. mypy --strict on tests/typing/overloads_fail.py reports errors on exactly its lines marked
#     "# error" (wrong uses of the overloads are caught).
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

echo "== mypy --strict on the examples' code and tests/typing"
"$BIN/python" "$ROOT/scripts/notebook_code.py" "$TMP/examples" "$ROOT"/examples/*.ipynb
shopt -s nullglob
fail="$ROOT/tests/typing/overloads_fail.py"
examples=("$TMP"/examples/*.py "$ROOT"/examples/*.py "$ROOT"/tests/typing/overloads_pass.py)
# One run for both: every file but overloads_fail.py must be clean, and overloads_fail.py must
# have errors on exactly its lines marked "# error".
(cd "$TMP" && "$BIN/python" -m mypy --strict --no-incremental --cache-dir "$TMP/.mypy_cache" "${examples[@]}" "$fail") \
  >"$TMP/mypy.out" || true
expected="$(grep -n '# error$' "$fail" | cut -d: -f1 | sort -n | tr '\n' ' ')"
got="$(grep -o "overloads_fail.py:[0-9]*: error" "$TMP/mypy.out" | cut -d: -f2 | sort -nu | tr '\n' ' ')"
if grep ": error" "$TMP/mypy.out" | grep -v "overloads_fail.py:"; then
  echo "check_types: mypy --strict fails on the examples or tests/typing/overloads_pass.py (above)" >&2
  status=1
fi
if [ -z "$expected" ] || [ "$expected" != "$got" ]; then
  cat "$TMP/mypy.out" >&2
  echo "check_types: mypy should reject exactly lines [$expected] of $fail, it rejected [$got]" >&2
  status=1
fi
exit $status
