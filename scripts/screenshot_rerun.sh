#!/bin/sh
# Headless screenshot of the Rerun view of a twin run -> docs/img/rerun_view.png (for the docs).
#   scripts/screenshot_rerun.sh [RUN.rrd]
# Without RUN.rrd it records a fresh run first: the default twin (400 s), saved with --rerun save.
# Needs Mesa's software Vulkan (lavapipe); installs it (Debian, apt) when it is missing. Not for CI.
set -eu
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
[ -x "$PY" ] || PY=python3
if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
    echo "installing mesa-vulkan-drivers (software Vulkan for the headless viewer)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends mesa-vulkan-drivers
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
RRD=${1:-}
if [ -z "$RRD" ]; then
    TMP=$(mktemp -d)
    "$PY" -m oswec_ros.cli twin --name screenshot --bags "$TMP" --rerun save
    RRD="$TMP/screenshot/screenshot.rrd"
fi
"$PY" scripts/screenshot_rerun.py "$RRD" docs/img/rerun_view.png --time 300
