#!/usr/bin/env bash
# Sets up graspxfer on a fresh Debian 12 machine and runs the main job on the built-in data.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/setup-python.sh
. .venv/bin/activate
pip install --no-build-isolation -q ".[report]" -C build-dir=build/wheel
graspxfer demo "$@"
