"""Screenshot of the Rerun view of a recorded run, headless (no display, no GPU).

Usage: python scripts/screenshot_rerun.py RUN.rrd OUT.png [--time 300] [--size 1600x1000]

Starts rerun's headless viewer (bound to 127.0.0.1; software Vulkan, Mesa's lavapipe), opens
the recording with its blueprint, puts the time cursor at --time [s] of simulation time
(paused) and saves the screenshot. scripts/screenshot_rerun.sh installs what this needs.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from rerun.experimental import ViewerClient

from oswec_ros import viz

SETTLE = 6.0  # [s] for the viewer to load the recording and draw it (software rendering)


def screenshot(rrd: Path, out: Path, t: float, size: str) -> None:
    env = dict(os.environ, WGPU_BACKEND="vulkan", RUST_LOG="error")
    env.setdefault("XDG_RUNTIME_DIR", tempfile.mkdtemp(prefix="rerun-xdg-"))
    viewer = viz.start_viewer("headless", extra_args=("--window-size", size), env=env, timeout=60.0)
    try:
        client = ViewerClient.connect(viewer.url)
        client.open(str(rrd.resolve()))
        time.sleep(SETTLE)
        client.set_time(timeline=viz.TIMELINE, duration=t, play_state="paused")
        time.sleep(SETTLE)
        out.parent.mkdir(parents=True, exist_ok=True)
        client.save_screenshot(str(out.resolve()))
    finally:
        viewer.stop()
    print(f"screenshot of {rrd} at t = {t} s: {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--time", type=float, default=300.0, help="simulation time of the 3-D pose [s]")
    ap.add_argument("--size", default="1600x1000", help="viewer size in logical points")
    args = ap.parse_args()
    if not args.rrd.is_file():
        raise SystemExit(f"error: {args.rrd}: no such recording")
    screenshot(args.rrd, args.out, args.time, args.size)


if __name__ == "__main__":
    main()
