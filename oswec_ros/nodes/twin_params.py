"""The twin's parameters: checked before any node starts, written to the one params file the nodes read.

Every node's parameters are checked here as the node would check them (:func:`check_parameters`:
unknown names, per-node values of the shared ones, each node's PARAMS and the configuration models
it builds), so a bad value is one line within a second, before any process starts.
"""

from __future__ import annotations

import difflib
import importlib
import math
from pathlib import Path

import yaml

from ..config import PtoLaw, WaveSpec
from ..messages import new_run_id
from .base import ParameterError
from .params import build_model, load_device_param, model_params
from .twin_config import CONTROLLER, FOLLOWERS, TwinConfig, TwinError, node_base, section_key
from .twin_summary import controller_summary_file

# One value for every node, set once under /** (or an option): a per-node dt would label one
# node's steps with another's times, a per-node device would mix two flaps in one run.
SHARED = ("device", "array", "dt", "hydro_cache", "run_id", "torque_limit", "stroke_limit")


def node_class(node: str):
    return importlib.import_module(f"oswec_ros.nodes.{node_base(node)}").NODE_CLASS


def _flatten(section: dict, prefix: str = "") -> dict:
    """``{"wave": {"hs": 1}}`` -> ``{"wave.hs": 1}``: the parameter names a node declares."""
    flat = {}
    for key, value in section.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _section(data: dict, node: str) -> dict:
    """A node's own parameters (a namespaced node's: its base node's section, its own over them)."""
    own = _flatten((data.get(section_key(node)) or {}).get("ros__parameters") or {})
    if node_base(node) == node or node == "/**":
        return own
    return {**_section(data, node_base(node)), **own}


def _refuse_unknown(node: str, given: dict, declared) -> None:
    for name in given:
        if name not in declared:
            close = difflib.get_close_matches(name, list(declared), n=3)
            hint = f"; did you mean {' or '.join(close)}?" if close else f"; its parameters: {', '.join(sorted(declared))}"
            raise TwinError(f"parameter {node}.{name}: {node} has no parameter {name!r}{hint}")


def _refuse_shared(node: str, given: dict) -> None:
    for name in SHARED:
        if name in given:
            raise TwinError(f"parameter {node}.{name}: '{name}' is shared by every node; set it once for all "
                            f"(--set /**.{name}=VALUE{' or --device' if name == 'device' else ''}), not per node")


def _node_models(node: str, device) -> list:
    """The configuration models a node builds from its parameters (as its __init__ does):
    (model, parameter prefix, the instance giving the defaults)."""
    if node == "sea_state":
        return [(WaveSpec, "wave.", None)]
    if node == "pto_controller":
        return [(PtoLaw, "pto.", device.pto)]
    return []


def _checked(spec, node: str, value):
    value = spec.validate(node, value)
    if isinstance(value, float) and math.isinf(value):  # a duration or timeout of inf never ends
        raise ParameterError(f"{node}: parameter '{spec.name}' must be finite (got {value})")
    return value


def validate_node(node: str, values: dict) -> None:
    """What ``node`` checks at start, on ``values`` (name -> value): ParameterError names the parameter."""
    cls = node_class(node)
    p = {spec.name: _checked(spec, node, values.get(spec.name, spec.default)) for spec in cls.PARAMS}
    cls.check_params(p)
    device = load_device_param(p["device"]) if "device" in p else None
    for model, prefix, defaults in _node_models(node, device):
        params = model_params(model, prefix, defaults)
        built = build_model(model, params, {q.name: q.validate(node, values.get(q.name, q.default))
                                            for q in params}, node)
        if model is WaveSpec:
            try:
                from ..waves import wave_field  # (the sea's physics, when checking one)
                wave_field(built, water_depth=device.water_depth)
            except ValueError as e:
                raise ParameterError(f"{node}: parameters 'wave.*': {e}") from None


def checked_node_params(cfg: TwinConfig, extra_nodes: tuple[str, ...] = ()) -> dict:
    """flap_dynamics' parameters, once every node's are checked (:func:`check_parameters`)."""
    data = cfg.parameters()
    check_parameters(data, cfg.nodes + tuple(extra_nodes))
    return cfg.node_params(data, "flap_dynamics")


def check_parameters(data: dict, nodes) -> None:
    """Refuse, before any node starts, what the nodes would refuse or silently ignore: unknown
    parameters (with close matches), per-node values of the :data:`SHARED` ones, bad values."""
    for key in data:
        if key != "/**" and node_base(key.lstrip("/")) == CONTROLLER and key.lstrip("/") not in nodes + (CONTROLLER,):
            raise TwinError(f"parameters of {key}: no such controller in this run (its controllers: "
                            f"{', '.join(n for n in nodes if node_base(n) == CONTROLLER) or 'none'})")
    declared = {node: {spec.name for spec in node_class(node).help_params()} for node in nodes}
    shared = _section(data, "/**")
    _refuse_unknown("/**", shared, set().union(*declared.values()))
    for node in nodes:
        own = _section(data, node)
        _refuse_shared(node, own)
        _refuse_unknown(node, own, declared[node])
        try:
            validate_node(node, {**shared, **own})
        except ParameterError as e:
            raise TwinError(str(e)) from None


def run_id_of(cfg: TwinConfig) -> str:
    """The run's id: the config's ``/**.run_id`` if it sets one, else a new one."""
    shared = cfg.parameters().get("/**", {}).get("ros__parameters", {})
    return str(shared.get("run_id") or new_run_id())


def write_params(cfg: TwinConfig, work_dir: Path, extra_nodes: tuple[str, ...],
                 run_id: str = "") -> tuple[Path, Path]:
    """The merged params file (checked, :func:`check_parameters`), and where flap_dynamics writes
    the summary (tagged with ``run_id``).

    flap_dynamics waits for every started node, so that e.g. a recorder misses no step;
    the followers (recorder, rerun bridge) stop by themselves once the run is over, and the
    recorder keeps the params file as provenance.
    """
    data = cfg.parameters()
    fd = data.setdefault("flap_dynamics", {}).setdefault("ros__parameters", {})
    fd.setdefault("summary_path", str(work_dir / "summary.json"))
    fd["wait_for"] = list(dict.fromkeys(node_base(n) for n in cfg.nodes[:-1] + tuple(extra_nodes)
                                        if node_class(n).LISTENS_TO_RUN))
    for node in (n for n in cfg.nodes if node_base(n) == CONTROLLER):
        data.setdefault(section_key(node), {}).setdefault("ros__parameters", {})["summary_path"] = \
            str(work_dir / controller_summary_file(node))
    if run_id:  # every node's: they ignore (and count) messages of any other run
        data.setdefault("/**", {}).setdefault("ros__parameters", {})["run_id"] = run_id
    params_file = work_dir / "params.yaml"
    for node in set(extra_nodes) & set(FOLLOWERS):
        data.setdefault(node, {}).setdefault("ros__parameters", {}).setdefault("stop_with_clock", True)
    if "recorder" in extra_nodes:
        data["recorder"]["ros__parameters"]["params_file"] = str(params_file)
    check_parameters(data, cfg.nodes + tuple(extra_nodes))
    params_file.write_text(yaml.safe_dump(data, sort_keys=False))
    return params_file, Path(fd["summary_path"])
