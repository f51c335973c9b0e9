#!/usr/bin/env bash
# Set up .venv, then run the tests.
# Usage: bash scripts/test.sh [pytest args]   (default: everything but the slow validation tests)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$(mktemp -d -t oswec-roslog-XXXX)}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
if [ "$#" -eq 0 ]; then set -- -m "not slow"; fi
exec .venv/bin/python -m pytest --timeout=900 "$@"
