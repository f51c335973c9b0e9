#!/usr/bin/env bash
# Set up .venv, then run the main job on the default configuration.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$(mktemp -d -t oswec-roslog-XXXX)}"
.venv/bin/oswec --version
.venv/bin/oswec --help
