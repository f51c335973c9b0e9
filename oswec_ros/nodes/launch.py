"""Start the twin: the nodes as separate processes (default) or in one process.

There is no ros2 launch on these machines, so this is the twin's launcher:
it writes one ROS params file (the twin config plus overrides), pre-builds
the hydro database (with progress, so no node has to), starts the nodes,
waits for ``flap_dynamics`` to finish the run, stops the others and returns
the run summary. Ctrl-C stops every node cleanly; the summary of the part
that ran is still returned.

This module supervises the node processes and is the launcher's API (``__all__``: what
``oswec twin``, the study, the tests and the benchmarks call); each concern has its module:

- :mod:`.twin_config`: the params file, the overrides, the node keys;
- :mod:`.twin_params`: every node's parameters checked before any process starts, so a bad value
  is one line within a second, and the merged params file written;
- :mod:`.twin_env`: the nodes' environment (the ROS domain, locked) and the hydro database;
- :mod:`.twin_summary`: the summaries read back, this run's only (flap_dynamics writes the
  ``run_id`` the launcher gave it);
- :mod:`.in_process`: every node in this process, on one executor.

A node that still refuses its start (exit status 2) stops the run at once.

An array (``/**.array``): one pto_controller per flap, each a process in the flap's namespace
(``flap_2/pto_controller``: node ``/flap_2/pto_controller``), with the ``pto_controller``
section's parameters and its own section's over them (``--set flap_2/pto_controller.pto.damping=...``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from .base import LAUNCHER_PID, teardown_status
from .in_process import refuse_array_in_process, run_in_process
from .twin_config import FOLLOW_GRACE, FOLLOWERS, TwinConfig, TwinError, node_base, node_namespace
from .twin_env import prepare_hydro, ros_environment
from .twin_params import checked_node_params, run_id_of, write_params
from .twin_summary import TwinRun, read_summary

__all__ = ["NodeProcesses", "TwinConfig", "TwinError", "TwinRun", "checked_node_params", "prepare_hydro",
           "refuse_array_in_process", "ros_environment", "run_in_process", "run_processes"]

STOP_GRACE = 10.0  # [s] between SIGINT and SIGKILL
POLL = 0.1  # [s] between the launcher's looks at its nodes


class NodeProcesses:
    """The twin's node processes: one per node, each logging to ``<work_dir>/<node>.log``."""

    def __init__(self, params_file: Path, env: dict, work_dir: Path):
        self.params_file, self.env, self.work_dir = params_file, env, work_dir
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}

    def start(self, node: str) -> subprocess.Popen:
        """Start (or restart) ``node`` (``ns/name``: in namespace /ns); its output is appended to its log file."""
        self.logs[node] = self.work_dir / f"{node.replace('/', '.')}.log"
        namespace = ["-r", f"__ns:={node_namespace(node)}"] if "/" in node else []
        self.procs[node] = subprocess.Popen(
            [sys.executable, "-m", f"oswec_ros.nodes.{node_base(node)}", "--ros-args", *namespace, "--params-file",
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
                p.send_signal(signal.SIGUSR1)  # its threads' stacks into its log: where it hung
                try:
                    p.wait(timeout=1.0)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


def _first_error(log: str, node: str, code: int) -> str:
    """A node's one-line error (what it printed after ``error:``), else its exit status."""
    for line in log.splitlines():
        if line.startswith("error: "):
            return line[len("error: "):]
    return f"{node} exited with status {code} at start"


def _wait_for_run(nodes: NodeProcesses) -> None:
    """Until flap_dynamics has finished; a node that refused its start (status 2) stops the run."""
    flap = nodes.procs["flap_dynamics"]
    while True:
        for node, proc in nodes.procs.items():
            if proc.poll() == 2:
                raise TwinError(_first_error(nodes.log(node), node, 2))
        if flap.poll() is not None:
            return
        time.sleep(POLL)


def run_processes(cfg: TwinConfig, *, work_dir: Path, env: dict, extra_nodes: tuple[str, ...] = (),
                  on_start=None) -> TwinRun:
    """Run the twin with one process per node; returns when flap_dynamics has finished.

    ``on_start(processes)`` (a :class:`NodeProcesses`) is called once every node is
    started, e.g. to kill and restart one in a test. TwinError (nothing ran) if a node refused
    its start.
    """
    run_id = run_id_of(cfg)
    params_file, summary_path = write_params(cfg, work_dir, extra_nodes, run_id)
    nodes = NodeProcesses(params_file, env, work_dir)
    try:
        for node in cfg.nodes[:-1] + tuple(extra_nodes) + cfg.nodes[-1:]:
            nodes.start(node)
        if on_start is not None:
            on_start(nodes)
        _wait_for_run(nodes)
        nodes.wait_for(set(extra_nodes) & set(FOLLOWERS), FOLLOW_GRACE)
    except KeyboardInterrupt:
        pass  # stop_all sends the nodes their one SIGINT (two at once cut a node's teardown short)
    finally:
        nodes.stop_all()
    summary, problem = read_summary(summary_path, run_id, work_dir)
    statuses = {n: teardown_status(p.returncode, nodes.log(n)) for n, p in nodes.procs.items()}
    return TwinRun(summary, {n: code for n, (code, _) in statuses.items()}, work_dir, dict(nodes.logs), problem,
                   tuple(n for n, (_, hung) in statuses.items() if hung))
