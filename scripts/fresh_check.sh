#!/usr/bin/env bash
# The fresh-machine check, run before every release: clones the repository (committed work
# only, at HEAD) into a new temporary folder and runs the README's two quick-start commands
# there, `bash scripts/run.sh` then `bash scripts/test.sh`, timing each. The clone makes its own
# .venv (Python packages from PyPI: a few minutes) and build/ folder, so this takes a while
# (10-30 minutes on 2 cores). The original checkout is only read (git clone, rev-parse, status).
#
#   bash scripts/fresh_check.sh [--keep] [--ref REF] [REPO]
#
#   REPO       the repository to clone (a path); default: the one containing this script
#   --ref REF  the commit to check out in the clone (default HEAD of REPO)
#   --keep     keep the clone even when both commands pass (it is always kept on failure)
#
# Exit status: 0 if both commands pass (and run.sh wrote report/index.html), 1 if either
# fails, 2 on a usage or clone error. The logs (one per command) stay in the temporary folder,
# whose path is printed; on success only the clone is removed from it, the logs remain.
set -uo pipefail

usage() { sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; }

KEEP=0
REF=HEAD
REPO=""
while [ $# -gt 0 ]; do
  case "$1" in
    --keep) KEEP=1 ;;
    --ref) [ $# -ge 2 ] || { echo "error: --ref needs a value" >&2; exit 2; }; REF="$2"; shift ;;
    --ref=*) REF="${1#--ref=}" ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "error: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) [ -z "$REPO" ] || { echo "error: more than one REPO given" >&2; exit 2; }; REPO="$1" ;;
  esac
  shift
done
if [ -z "$REPO" ]; then
  REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
fi
if ! TOP="$(git -C "$REPO" rev-parse --show-toplevel 2>/dev/null)"; then
  echo "error: $REPO is not a git repository" >&2
  exit 2
fi
REPO="$TOP"
if ! COMMIT="$(git -C "$REPO" rev-parse --verify --quiet "$REF^{commit}")"; then
  echo "error: $REF is not a commit of $REPO" >&2
  exit 2
fi

say() { printf '[fresh_check] %s\n' "$*"; }
now() { date +%s.%N; }
# Seconds (fractional) -> "MmSS.Ss".
fmt() { awk -v s="$1" 'BEGIN { m = int(s / 60); printf "%dm%04.1fs", m, s - 60 * m }'; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

# Uncommitted work is not part of the check: say so (read-only: no index refresh, no lock).
DIRTY="$(git --no-optional-locks -C "$REPO" status --porcelain 2>/dev/null | wc -l)"

WORK="$(mktemp -d "${TMPDIR:-/tmp}/pkmsens-fresh.XXXXXX")"
CLONE="$WORK/pkmsens"
LOGS="$WORK/logs"
mkdir -p "$LOGS"

interrupted() {
  echo
  say "interrupted; the clone and the logs are kept in $WORK"
  exit 130
}
trap interrupted INT TERM

say "repository: $REPO"
say "commit:     $(git -C "$REPO" log -1 --format='%h %s' "$COMMIT")"
[ "$DIRTY" -eq 0 ] || say "note: $DIRTY uncommitted or untracked path(s) in $REPO are NOT part of this check"
say "clone:      $CLONE"
say "logs:       $LOGS"

# --no-hardlinks: the clone shares no files with the original's .git.
if ! git clone --quiet --no-hardlinks "$REPO" "$CLONE" >"$LOGS/clone.log" 2>&1 \
   || ! git -C "$CLONE" checkout --quiet --detach "$COMMIT" >>"$LOGS/clone.log" 2>&1; then
  say "FAIL: git clone (see $LOGS/clone.log)"
  cat "$LOGS/clone.log"
  exit 2
fi

# A fresh machine has no active virtual environment, no PYTHONPATH into the original and no
# .venv/bin on PATH: strip those from the environment of the two commands.
CLEAN_PATH="$(printf '%s' "$PATH" | tr ':' '\n' | grep -v -e '/\.venv/bin$' -e '^$' | paste -sd: -)"
CLEAN_ENV=(env -u VIRTUAL_ENV -u PYTHONPATH -u PYTHONHOME -u PYTHONSTARTUP -u PKMSENS_REGEN_REF
           "PATH=$CLEAN_PATH")

declare -A STATUS TIME
run_step() {  # name, command...
  local name="$1"; shift
  local log="$LOGS/$name.log"
  say "running: $* (in the clone; log $log)"
  local t0 t1 rc
  t0="$(now)"
  ( cd "$CLONE" && "${CLEAN_ENV[@]}" "$@" ) >"$log" 2>&1 </dev/null
  rc=$?
  t1="$(now)"
  TIME[$name]="$(elapsed "$t0" "$t1")"
  STATUS[$name]=$rc
  if [ $rc -eq 0 ]; then
    say "ok:      $name in $(fmt "${TIME[$name]}")"
  else
    say "FAILED:  $name (exit status $rc) after $(fmt "${TIME[$name]}"); last lines of $log:"
    tail -n 40 "$log" | sed 's/^/    /'
  fi
}

T0="$(now)"
run_step run.sh bash scripts/run.sh
if [ "${STATUS[run.sh]}" -eq 0 ] && [ ! -f "$CLONE/report/index.html" ]; then
  say "FAILED:  run.sh exited 0 but wrote no report/index.html"
  STATUS[run.sh]=1
fi
run_step test.sh bash scripts/test.sh
TOTAL="$(elapsed "$T0" "$(now)")"

result=PASS
rc=0
for name in run.sh test.sh; do
  if [ "${STATUS[$name]}" -ne 0 ]; then result=FAIL; rc=1; fi
done
status_word() { [ "${STATUS[$1]}" -eq 0 ] && echo ok || echo "FAILED(${STATUS[$1]})"; }

if [ $rc -eq 0 ] && [ $KEEP -eq 0 ]; then
  rm -rf "$CLONE"
  where="logs in $LOGS (clone removed)"
else
  where="clone kept in $CLONE, logs in $LOGS"
fi
say "summary: $result  run.sh $(status_word run.sh) $(fmt "${TIME[run.sh]}"), test.sh $(status_word test.sh) $(fmt "${TIME[test.sh]}"), total $(fmt "$TOTAL")  commit $(git -C "$REPO" rev-parse --short "$COMMIT"); $where"
exit $rc
