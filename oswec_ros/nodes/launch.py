"""Start the twin: the nodes as separate processes (default) or in one process.

There is no ros2 launch on these machines, so this is the twin's launcher:
it writes one ROS params file (the twin config plus overrides), pre-builds
the hydro database (with progress, so no node has to), starts the nodes,
waits for ``flap_dynamics`` to finish the run, stops the others and returns
the run summary. Ctrl-C stops every node cleanly; the summary of the part
that ran is still returned.
"""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..config import ConfigError, load_device, read_yaml
from ..domain import reserve_domain_id
from ..progress import Progress
from ..rosenv import apply_defaults
from .base import LAUNCHER_PID
from .params import resolve_path

NODES = ("sea_state", "pto_controller", "flap_dynamics")  # start order: the simulator last
FOLLOWERS = ("recorder", "rerun_bridge", "standard_topics")  # optional nodes that end by themselves with the run
STOP_GRACE = 10.0  # [s] between SIGINT and SIGKILL
FOLLOW_GRACE = 15.0  # [s] for the followers to take the run's last messages and close


class TwinError(RuntimeError):
    """The twin could not run (bad configuration, a node that failed to start)."""


@dataclass
class TwinConfig:
    """A ROS params file for the twin's nodes, plus overrides ``node.param=value``."""

    path: Path
    overrides: list[str] = field(default_factory=list)

    def parameters(self) -> dict:
        try:
            data = read_yaml(self.path)
        except ConfigError as e:
            raise TwinError(str(e)) from None
        data = copy.deepcopy(data)
        for item in self.overrides:
            _apply_override(data, item)
        return data

    def node_params(self, data: dict, node: str) -> dict:
        """The parameters a node sees: the /** section merged with its own."""
        merged = dict(data.get("/**", {}).get("ros__parameters", {}))
        merged.update(data.get(node, {}).get("ros__parameters", {}))
        return merged


def _apply_override(data: dict, item: str) -> None:
    """``flap_dynamics.duration=40`` or ``sea_state.wave.hs=1.5`` into the params dict."""
    key, sep, value = item.partition("=")
    node, _, name = key.partition(".")
    if not sep or not name:
        raise TwinError(f"override {item!r}: expected NODE.PARAM=VALUE (e.g. flap_dynamics.duration=40)")
    if node not in NODES + FOLLOWERS + ("/**",):
        raise TwinError(f"override {item!r}: unknown node {node!r}; nodes: {', '.join(NODES)}")
    section = data.setdefault(node, {}).setdefault("ros__parameters", {})
    *parents, leaf = name.split(".")
    for part in parents:
        section = section.setdefault(part, {})
    section[leaf] = yaml.safe_load(value)


def ros_environment(domain_id: int | None = None, log_dir: str | None = None) -> dict:
    """The nodes' environment: discovery on this machine unless the user widened it."""
    env = apply_defaults(dict(os.environ))
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    if "ROS_DOMAIN_ID" not in env:  # a domain no other twin run on this machine uses
        env["ROS_DOMAIN_ID"] = str(reserve_domain_id())
    env["ROS_LOG_DIR"] = log_dir or env.get("ROS_LOG_DIR") or tempfile.mkdtemp(prefix="oswec-roslog-")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def prepare_hydro(params: dict, progress: Progress | None = None):
    """Build (or find in the cache) the device's hydro database before any node starts
    (``progress``: the BEM's, :mod:`oswec_ros.progress`)."""
    from ..hydro import get_hydro
    device_path = params.get("device")
    if not device_path:
        raise TwinError("the twin config sets no 'device' parameter")
    try:
        device = load_device(resolve_path(device_path))
    except ConfigError as e:
        raise TwinError(f"parameter 'device': {e}") from None
    return get_hydro(device, cache_dir=params.get("hydro_cache") or None, progress=progress)


@dataclass
class TwinRun:
    """What a twin run produced."""

    summary: dict | None
    exit_codes: dict
    work_dir: Path
    log_files: dict

    def log_tail(self, node: str, lines: int = 20) -> str:
        path = self.log_files.get(node)
        if path is None or not Path(path).exists():
            return ""
        return "\n".join(Path(path).read_text(errors="replace").splitlines()[-lines:])


class NodeProcesses:
    """The twin's node processes: one per node, each logging to ``<work_dir>/<node>.log``."""

    def __init__(self, params_file: Path, env: dict, work_dir: Path):
        self.params_file, self.env, self.work_dir = params_file, env, work_dir
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}

    def start(self, node: str) -> subprocess.Popen:
        """Start (or restart) ``node``; its output is appended to its log file."""
        self.logs[node] = self.work_dir / f"{node}.log"
        self.procs[node] = subprocess.Popen(
            [sys.executable, "-m", f"oswec_ros.nodes.{node}", "--ros-args", "--params-file",
             str(self.params_file)], env={**self.env, LAUNCHER_PID: str(os.getpid())},
            stdout=open(self.logs[node], "a"),
            stderr=subprocess.STDOUT, start_new_session=True)
        return self.procs[node]

    def log(self, node: str) -> str:
        path = self.logs.get(node)
        return path.read_text(errors="replace") if path and path.exists() else ""

    def signal_all(self, sig) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(sig)

    def wait_for(self, names, timeout: float) -> None:
        """Let ``names`` end by themselves (a follower drains the run's last messages)."""
        deadline = time.monotonic() + timeout
        for name in names:
            try:
                self.procs[name].wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass

    def stop_all(self) -> None:
        """SIGINT (a clean rclpy shutdown) to every node still running, SIGKILL after a grace period."""
        self.signal_all(signal.SIGINT)
        deadline = time.monotonic() + STOP_GRACE
        for p in self.procs.values():
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def _write_params(cfg: TwinConfig, work_dir: Path, extra_nodes: tuple[str, ...]) -> tuple[Path, Path]:
    """The merged params file, and where flap_dynamics writes the summary.

    flap_dynamics waits for every started node, so that e.g. a recorder misses no step;
    the followers (recorder, rerun bridge) stop by themselves once the run is over, and the
    recorder keeps the params file as provenance.
    """
    data = cfg.parameters()
    fd = data.setdefault("flap_dynamics", {}).setdefault("ros__parameters", {})
    fd.setdefault("summary_path", str(work_dir / "summary.json"))
    fd["wait_for"] = list(NODES[:-1] + tuple(extra_nodes))
    params_file = work_dir / "params.yaml"
    for node in set(extra_nodes) & set(FOLLOWERS):
        data.setdefault(node, {}).setdefault("ros__parameters", {}).setdefault("stop_with_clock", True)
    if "recorder" in extra_nodes:
        data["recorder"]["ros__parameters"]["params_file"] = str(params_file)
    params_file.write_text(yaml.safe_dump(data, sort_keys=False))
    return params_file, Path(fd["summary_path"])


def _read_summary(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def run_processes(cfg: TwinConfig, *, work_dir: Path, env: dict, extra_nodes: tuple[str, ...] = (),
                  on_start=None) -> TwinRun:
    """Run the twin with one process per node; returns when flap_dynamics has finished.

    ``on_start(processes)`` (a :class:`NodeProcesses`) is called once every node is
    started, e.g. to kill and restart one in a test.
    """
    params_file, summary_path = _write_params(cfg, work_dir, extra_nodes)
    nodes = NodeProcesses(params_file, env, work_dir)
    try:
        for node in NODES[:-1] + tuple(extra_nodes) + NODES[-1:]:
            nodes.start(node)
        if on_start is not None:
            on_start(nodes)
        nodes.procs["flap_dynamics"].wait()
        nodes.wait_for(set(extra_nodes) & set(FOLLOWERS), FOLLOW_GRACE)
    except KeyboardInterrupt:
        nodes.signal_all(signal.SIGINT)
    finally:
        nodes.stop_all()
    return TwinRun(_read_summary(summary_path), {n: p.returncode for n, p in nodes.procs.items()},
                   work_dir, dict(nodes.logs))


def run_in_process(cfg: TwinConfig, *, work_dir: Path, extra_nodes: tuple[str, ...] = ()) -> TwinRun:
    """Run every node in this process, on one executor (no inter-process transport)."""
    import importlib

    import rclpy

    from .base import make_executor

    params_file, summary_path = _write_params(cfg, work_dir, extra_nodes)
    apply_defaults()
    rclpy.init(args=["oswec-twin", "--ros-args", "--params-file", str(params_file)])
    nodes = []
    try:
        executor = make_executor()
        for name in NODES[:-1] + tuple(extra_nodes) + NODES[-1:]:
            module = importlib.import_module(f"oswec_ros.nodes.{name}")
            node = module.NODE_CLASS()
            nodes.append(node)
            executor.add_node(node)
        flap = nodes[-1]
        try:
            while rclpy.ok() and not flap.done:
                executor.spin_once(timeout_sec=0.1)
            _end_flap_and_drain(executor, nodes, followers=[n for n in nodes if n.get_name() in FOLLOWERS])
        except KeyboardInterrupt:
            pass
    finally:
        for node in reversed(nodes):
            node.finish()
            node.destroy_node()
        rclpy.try_shutdown()
    return TwinRun(_read_summary(summary_path), {}, work_dir, {})


def _end_flap_and_drain(executor, nodes: list, followers: list) -> None:
    """As in separate processes: the simulator goes (its /clock with it), the others keep
    answering, and the followers take the last messages and stop by themselves."""
    flap = nodes.pop()
    flap.finish()
    executor.remove_node(flap)
    flap.destroy_node()
    deadline = time.monotonic() + FOLLOW_GRACE
    while followers and not all(n.done for n in followers) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
