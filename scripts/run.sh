#!/usr/bin/env bash
# The main job: installs what is missing, then runs the pkmsens CLI. Without arguments it
# prints the sensitivity tables at Q2; any arguments are passed to `pkmsens`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/bootstrap.sh"
if [ $# -eq 0 ]; then set -- sensitivity --pose Q2; fi
exec "$ROOT/.venv/bin/pkmsens" "$@"
