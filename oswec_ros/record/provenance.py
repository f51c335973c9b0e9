"""Where a recorded run came from: configuration, code version, seed, hydro database, packages.

Stored as one MCAP metadata record (string keys and values). It also keeps the
few hydro scalars the run summary needs (rho, g, water depth, flap width), so
the summary can be recomputed from the bag alone (:mod:`oswec_ros.record.summary`).
"""

from __future__ import annotations

import json
import platform
import subprocess
import time
from importlib import metadata
from pathlib import Path

import yaml

from ..config import REPO_ROOT

PACKAGES = ("oswec-ros", "numpy", "scipy", "xarray", "capytaine", "numba", "ros-jazzy-rclpy",
            "mcap", "mcap-ros2-support", "rosbags", "rerun-sdk")
HYDRO_SCALARS = ("rho", "g", "water_depth", "flap_width")


def git_state(repo: Path = REPO_ROOT) -> dict[str, str]:
    """Commit and whether the work tree differs from it (tracked files), or 'unknown'."""
    def git(*args):
        return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
    try:
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return {"git_commit": "unknown", "git_dirty": "unknown"}
    return {"git_commit": commit, "git_dirty": str(dirty).lower()}


def package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def run_provenance(*, run_name: str, params: dict | None, device_text: str, hydro,
                   array_text: str = "") -> dict[str, str]:
    """The provenance record of a twin run.

    ``params``: the ROS params file the nodes were started with (as a dict), or None;
    ``device_text``: the device YAML; ``hydro``: the run's HingeHydro or ArrayHydro (hash and
    scalars); ``array_text``: an array run's array file ("" for a single flap).
    """
    sea = _node_params(params, "sea_state").get("wave", {})
    flap = _node_params(params, "flap_dynamics")
    record = {
        "run_name": run_name,
        "recorded_at_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "host": platform.node(),
        **git_state(),
        "seed": str(sea.get("seed", "unknown")),
        "mode": str(flap.get("mode", "unknown")),
        "duration": str(flap.get("duration", "unknown")),
        "dt": str(flap.get("dt", "unknown")),
        "config": yaml.safe_dump(params, sort_keys=False) if params is not None else "",
        "device": device_text,
        **({"array": array_text} if array_text else {}),
        "hydro_hash": str(hydro.meta.get("hash", "unknown")),
        "hydro_source": str(hydro.meta.get("source", "")),
        "versions": json.dumps(package_versions()),
    }
    record.update({f"hydro.{k}": repr(float(getattr(hydro, k))) for k in HYDRO_SCALARS})
    return record


def _node_params(params: dict | None, node: str) -> dict:
    """What ``node`` sees of a params file: the /** section, then its own."""
    def section(name):
        return ((params or {}).get(name) or {}).get("ros__parameters") or {}
    return {**section("/**"), **section(node)}
