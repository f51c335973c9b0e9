"""The twin's configuration: one ROS params file plus ``node.param=value`` overrides.

A launcher node key is a node's name, ``flap_2/pto_controller`` for a namespaced one (an array's
controller of flap 2: node ``/flap_2/pto_controller``, params-file key ``/flap_2/pto_controller``);
``/**`` is the section every node reads.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..config import ConfigError, read_yaml, yaml_value
from ..record.schema import flap_namespace
from .base import ParameterError
from .params import load_array_param

NODES = ("sea_state", "pto_controller", "flap_dynamics")  # start order: the simulator last
CONTROLLER = "pto_controller"  # left out by TwinConfig(controller=False): an external node commands the flap
FOLLOWERS = ("recorder", "rerun_bridge", "standard_topics")  # optional nodes that end by themselves with the run
FOLLOW_GRACE = 15.0  # [s] for the followers to take the run's last messages and close


class TwinError(RuntimeError):
    """The twin could not run (bad configuration, a node that failed to start)."""


@dataclass
class TwinConfig:
    """A ROS params file for the twin's nodes, plus overrides ``node.param=value``."""

    path: Path
    overrides: list[str] = field(default_factory=list)
    controller: bool = True  # start pto_controller (False: whoever publishes /pto_command drives the flap)

    @property
    def nodes(self) -> tuple[str, ...]:
        """The twin's own nodes, in start order (the simulator last); an array's controllers are
        ``flap_N/pto_controller``, one per flap."""
        n_flaps = self.n_flaps()
        controllers = ((CONTROLLER,) if n_flaps is None else
                       tuple(f"{flap_namespace(i)[1:]}/{CONTROLLER}" for i in range(1, n_flaps + 1)))
        return ("sea_state",) + (controllers if self.controller else ()) + ("flap_dynamics",)

    def n_flaps(self) -> int | None:
        """The array's number of flaps (None: a single flap)."""
        array = self.node_params(self.parameters(), "flap_dynamics").get("array")
        if not array:
            return None
        try:
            return load_array_param(array).n_flaps
        except ParameterError as e:
            raise TwinError(str(e)) from None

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
    if node_base(node) not in NODES + FOLLOWERS + ("/**",):
        raise TwinError(f"override {item!r}: unknown node {node!r}; nodes: {', '.join(NODES)}")
    section = data.setdefault(section_key(node), {}).setdefault("ros__parameters", {})
    *parents, leaf = name.split(".")
    for part in parents:
        section = section.setdefault(part, {})
    try:
        section[leaf] = yaml_value(value)
    except yaml.YAMLError:
        raise TwinError(f"override {item!r}: the value is neither a number nor valid YAML") from None


def node_base(node: str) -> str:
    """The node (its module) of a launcher node key: ``flap_2/pto_controller`` -> ``pto_controller``."""
    return node if node == "/**" else node.rsplit("/", 1)[-1]


def node_namespace(node: str) -> str:
    """The namespace of a launcher node key: ``flap_2/pto_controller`` -> ``/flap_2``; ``/`` at the root."""
    return "/" + node.rpartition("/")[0]


def section_key(node: str) -> str:
    """The params-file key of a launcher node key (a namespaced node's is its full name)."""
    return node if "/" not in node or node == "/**" else "/" + node.lstrip("/")
