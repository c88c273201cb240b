#!/usr/bin/env bash
# The main job: installs what is missing, then runs the pkmsens CLI. Without arguments it
# reproduces every figure and table of the paper into report/ (open report/index.html);
# any arguments are passed to `pkmsens` instead (e.g. `sensitivity --pose Q2`).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/bootstrap.sh"
if [ $# -eq 0 ]; then set -- reproduce --out "$ROOT/report"; fi
exec "$ROOT/.venv/bin/pkmsens" "$@"
