"""The twin in one process: every node on one executor, no inter-process transport.

The same params file as a run of separate processes (:func:`oswec_ros.nodes.twin_params.write_params`),
the same end: the simulator goes first (its /clock with it), the followers take the run's last
messages and stop by themselves. A single flap only: an array runs one controller per flap, each
a process in its flap's namespace.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from ..rosenv import apply_defaults
from .base import ParameterError
from .twin_config import FOLLOW_GRACE, FOLLOWERS, TwinConfig, TwinError
from .twin_params import node_class, run_id_of, write_params
from .twin_summary import TwinRun, read_summary


def refuse_array_in_process(cfg: TwinConfig) -> None:
    """TwinError for an array: its controllers are one process each, in their flaps' namespaces."""
    if cfg.n_flaps() is not None:
        raise TwinError("an array runs one controller per flap, each in its namespace: one process per node "
                        "(leave out --in-process)")


def run_in_process(cfg: TwinConfig, *, work_dir: Path, extra_nodes: tuple[str, ...] = (),
                   env: dict | None = None) -> TwinRun:
    """Run every node in this process, on one executor (no inter-process transport);
    ``env``: its ROS_DOMAIN_ID (:func:`oswec_ros.nodes.twin_env.ros_environment`), default this process's."""
    import rclpy

    from .base import make_executor

    refuse_array_in_process(cfg)
    run_id = run_id_of(cfg)
    params_file, summary_path = write_params(cfg, work_dir, extra_nodes, run_id)
    if env is not None:
        os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]  # rclpy.init reads it from the environment
    apply_defaults()
    rclpy.init(args=["oswec-twin", "--ros-args", "--params-file", str(params_file)])
    nodes = []
    try:
        executor = make_executor()
        for name in cfg.nodes[:-1] + tuple(extra_nodes) + cfg.nodes[-1:]:
            try:
                node = node_class(name)()
            except ParameterError as e:
                raise TwinError(str(e)) from None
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
    summary, problem = read_summary(summary_path, run_id, work_dir)
    return TwinRun(summary, {}, work_dir, {}, problem)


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
