#!/usr/bin/env bash
# Set up .venv, then run the main job: the digital twin on the default configuration.
# Extra arguments go to `oswec twin` (e.g. --duration 60, --mode realtime).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$(mktemp -d -t oswec-roslog-XXXX)}"
exec .venv/bin/oswec twin "$@"
