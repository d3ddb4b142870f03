#!/bin/bash
# Instructions of one 10 s fishhook simulate() (80 km/h) for none, CTRL and CTRL's commands
# replayed with no controller, counted by callgrind (Debian: valgrind). Run from the repo root:
#   bash docs/perf/simulate_instructions.sh rsc
set -euo pipefail
CTRL=${1:-rsc}
HERE=$(cd "$(dirname "$0")" && pwd)
PY=$(python -c 'import sys; print(sys.executable)')
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
export PYTHONPATH=${PYTHONPATH:-$PWD}
command -v valgrind >/dev/null || { echo "simulate_instructions: valgrind not found (apt install valgrind)" >&2; exit 2; }
"$PY" "$HERE/simulate_instructions.py" record "$CTRL" "$T/rec.pkl" || exit 2
count() {  # label, args...
  local label=$1; shift
  valgrind --tool=callgrind --collect-atstart=no --toggle-collect=closure_fcn \
    --callgrind-out-file="$T/$label.out" "$PY" "$HERE/simulate_instructions.py" "$@" 2>&1 |
    awk -v l="$label" '/Collected/ {gsub(",", "", $4); printf "%-14s %.1f M\n", l, $4 / 1e6}'
}
count none none
count "$CTRL" "$CTRL"
count "$CTRL-replay" replay "$CTRL" "$T/rec.pkl"
