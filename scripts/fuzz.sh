#!/usr/bin/env bash
# Long fuzz run: scripts/fuzz.sh [N=20000] [SEED=now]. Prints every crash / hang / wrong exception
# type / lost file and a summary line; exits non-zero when there is any.
# GRASPXFER_FUZZ_JOBS (2) sets the parallel child processes, GRASPXFER_FUZZ_TIMEOUT (10) the
# seconds one case may take.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -f .venv/bin/activate ]; then . .venv/bin/activate; fi
exec python tests/python/fuzzing.py run "${1:-20000}" "${2:-$(date +%s)}"
