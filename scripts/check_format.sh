#!/usr/bin/env bash
# The formatting gate: fails (exit 1) when a tracked Python file is not ruff-formatted or has a
# lint finding, or a tracked C++ file differs from clang-format's output (the generated headers
# too: derive formats them with this same .clang-format). Tools from .venv (requirements-dev.txt, pinned); configuration in
# pyproject.toml ([tool.ruff]) and .clang-format. To fix: see CONTRIBUTING.md, "Formatting and lint".
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="${PKMSENS_TOOLS_BIN:-$ROOT/.venv/bin}"
cd "$ROOT"
status=0

echo "== ruff check (lint)"
"$BIN/ruff" check --no-fix . || status=1
echo "== ruff format --check"
"$BIN/ruff" format --check . || status=1

echo "== clang-format --dry-run --Werror"
mapfile -d '' cpp < <(git ls-files -z --cached --others --exclude-standard -- '*.cpp' '*.hpp' '*.h')
if [ ${#cpp[@]} -gt 0 ]; then
  "$BIN/clang-format" --dry-run --Werror "${cpp[@]}" || status=1
fi

if [ $status -ne 0 ]; then
  echo "check_format: unformatted or lint-failing files (see above); CONTRIBUTING.md says how to fix them" >&2
else
  echo "check_format: ruff and clang-format clean (${#cpp[@]} C++ files)"
fi
exit $status
