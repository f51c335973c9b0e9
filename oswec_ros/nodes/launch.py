"""Start the twin: the nodes as separate processes (default) or in one process.

There is no ros2 launch on these machines, so this is the twin's launcher:
it writes one ROS params file (the twin config plus overrides), pre-builds
the hydro database (with progress, so no node has to), starts the nodes,
waits for ``flap_dynamics`` to finish the run, stops the others and returns
the run summary. Ctrl-C stops every node cleanly; the summary of the part
that ran is still returned.

Before any process starts, every node's parameters are checked here as the node would check
them (:func:`check_parameters`: unknown names, per-node values of the shared ones, each node's
PARAMS and the configuration models it builds), so a bad value is one line within a second; a
node that still refuses its start (exit status 2) stops the run at once. The summary read back
is this run's only: flap_dynamics writes the ``run_id`` the launcher gave it.

An array (``/**.array``): one pto_controller per flap, each a process in the flap's namespace
(``flap_2/pto_controller``: node ``/flap_2/pto_controller``), with the ``pto_controller``
section's parameters and its own section's over them (``--set flap_2/pto_controller.pto.damping=...``).
"""

from __future__ import annotations

import copy
import difflib
import importlib
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..config import ConfigError, PtoLaw, WaveSpec, load_device, read_yaml, yaml_value
from ..domain import HOLDER_ENV, DomainError, hold_domain_id, holder_pid, reserve_domain_id
from ..messages import new_run_id
from ..progress import Progress
from ..rosenv import apply_defaults
from .base import LAUNCHER_PID, ParameterError, teardown_status
from ..record.schema import flap_namespace
from .params import build_model, load_array_param, load_device_param, model_params, resolve_path

NODES = ("sea_state", "pto_controller", "flap_dynamics")  # start order: the simulator last
CONTROLLER = "pto_controller"  # left out by TwinConfig(controller=False): an external node commands the flap
FOLLOWERS = ("recorder", "rerun_bridge", "standard_topics")  # optional nodes that end by themselves with the run
STOP_GRACE = 10.0  # [s] between SIGINT and SIGKILL
FOLLOW_GRACE = 15.0  # [s] for the followers to take the run's last messages and close
POLL = 0.1  # [s] between the launcher's looks at its nodes
# One value for every node, set once under /** (or an option): a per-node dt would label one
# node's steps with another's times, a per-node device would mix two flaps in one run.
SHARED = ("device", "array", "dt", "hydro_cache", "run_id", "torque_limit", "stroke_limit")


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
    section = data.setdefault(_section_key(node), {}).setdefault("ros__parameters", {})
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


def _section_key(node: str) -> str:
    """The params-file key of a launcher node key (a namespaced node's is its full name)."""
    return node if "/" not in node or node == "/**" else "/" + node.lstrip("/")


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
    own = _flatten((data.get(_section_key(node)) or {}).get("ros__parameters") or {})
    if node_base(node) == node or node == "/**":
        return own
    return {**_section(data, node_base(node)), **own}


def node_class(node: str):
    return importlib.import_module(f"oswec_ros.nodes.{node_base(node)}").NODE_CLASS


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

def ros_environment(domain_id: int | None = None, log_dir: str | None = None) -> dict:
    """The nodes' environment: discovery on this machine unless the user widened it."""
    env = apply_defaults(dict(os.environ))
    domain = _domain(env, domain_id)
    env["ROS_DOMAIN_ID"] = str(domain)
    if holder_pid(domain) == os.getpid():
        env[HOLDER_ENV] = str(os.getpid())  # the launchers we start may use it (oswec_ros.domain)
    env["ROS_LOG_DIR"] = log_dir or env.get("ROS_LOG_DIR") or tempfile.mkdtemp(prefix="oswec-roslog-")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _domain(env: dict, domain_id: int | None) -> int:
    """The domain of this run, locked (or handed down to us): a domain another twin run holds is
    refused, whether from ``--domain-id`` or the environment."""
    try:
        if domain_id is not None:
            return hold_domain_id(domain_id, "--domain-id", env)
        if "ROS_DOMAIN_ID" not in env:
            return reserve_domain_id()
        try:
            domain = int(env["ROS_DOMAIN_ID"])
        except ValueError:
            raise TwinError(f"ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']!r} in the environment: not an integer") from None
        return hold_domain_id(domain, "from the environment", env)
    except DomainError as e:
        raise TwinError(str(e)) from None


def prepare_hydro(params: dict, progress: Progress | None = None):
    """Build (or find in the cache) the device's hydro database before any node starts
    (``progress``: the BEM's, :mod:`oswec_ros.progress`)."""
    from ..array.database import get_array_hydro
    from ..hydro import get_hydro
    device_path = params.get("device")
    if not device_path:
        raise TwinError("the twin config sets no 'device' parameter")
    path = resolve_path(device_path)
    try:
        cache = params.get("hydro_cache") or None
        if params.get("array"):
            return get_array_hydro(load_array_param(params["array"]), cache_dir=cache, progress=progress)
        return get_hydro(load_device(path), cache_dir=cache, progress=progress)
    except ParameterError as e:
        raise TwinError(str(e)) from None
    except ConfigError as e:
        raise TwinError(f"parameter 'device': {e}") from None
    except OSError as e:  # e.g. the device's mesh file is missing
        raise TwinError(f"parameter 'device' ({path}): {e.strerror or e}: {e.filename or ''}") from None


@dataclass
class TwinRun:
    """What a twin run produced."""

    summary: dict | None
    exit_codes: dict
    work_dir: Path
    log_files: dict
    problem: str = ""  # why there is no summary (a foreign or damaged summary file)
    #: nodes whose rclpy teardown hung after they had finished: ended by their watchdog, their
    #: outputs written, their own exit status in exit_codes (nodes/base.py _exit_after_teardown)
    teardown_hung: tuple = ()

    def log_tail(self, node: str, lines: int = 60) -> str:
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


def _run_id(cfg: TwinConfig) -> str:
    """The run's id: the config's ``/**.run_id`` if it sets one, else a new one."""
    shared = cfg.parameters().get("/**", {}).get("ros__parameters", {})
    return str(shared.get("run_id") or new_run_id())


def _write_params(cfg: TwinConfig, work_dir: Path, extra_nodes: tuple[str, ...],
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
        data.setdefault(_section_key(node), {}).setdefault("ros__parameters", {})["summary_path"] = \
            str(work_dir / _controller_summary(node))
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


def _controller_summary(node: str) -> str:
    """The file a controller writes its summary to (``controller.json``; an array's: ``flap_2.controller.json``)."""
    return "controller.json" if "/" not in node else f"{node_namespace(node)[1:]}.controller.json"


def _read_summary(path: Path, run_id: str, work_dir: Path | None = None) -> tuple[dict | None, str]:
    """This run's summary (with pto_controller's from ``work_dir``, under "controller", or each
    flap's under its ``flaps`` entry, when they wrote one) and, when there is none, why."""
    summary, problem = _read_json(path, run_id)
    if summary is None or work_dir is None:
        return summary, problem
    flaps = summary.get("flaps") or []
    for entry, node in [(summary, CONTROLLER)] + [(f, f"{flap_namespace(i)[1:]}/{CONTROLLER}")
                                                  for i, f in enumerate(flaps, 1)]:
        controller, _ = _read_json(work_dir / _controller_summary(node), run_id)
        if controller is not None:
            entry["controller"] = controller
    return summary, problem


def _read_json(path: Path, run_id: str) -> tuple[dict | None, str]:
    """A node's summary file of run ``run_id`` and, when there is none, why."""
    try:
        summary = json.loads(path.read_text())
    except FileNotFoundError:
        return None, ""
    except (OSError, ValueError) as e:  # a summary cut short, e.g. on a full disk
        return None, f"the summary {path} is unreadable ({e})"
    if summary.get("run_id") != run_id:
        return None, (f"the summary {path} is another run's (run id {summary.get('run_id')!r}, "
                      f"this run's {run_id!r}): ignored")
    return summary, ""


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
    run_id = _run_id(cfg)
    params_file, summary_path = _write_params(cfg, work_dir, extra_nodes, run_id)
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
    summary, problem = _read_summary(summary_path, run_id, work_dir)
    statuses = {n: teardown_status(p.returncode, nodes.log(n)) for n, p in nodes.procs.items()}
    return TwinRun(summary, {n: code for n, (code, _) in statuses.items()}, work_dir, dict(nodes.logs), problem,
                   tuple(n for n, (_, hung) in statuses.items() if hung))


def refuse_array_in_process(cfg: TwinConfig) -> None:
    """TwinError for an array: its controllers are one process each, in their flaps' namespaces."""
    if cfg.n_flaps() is not None:
        raise TwinError("an array runs one controller per flap, each in its namespace: one process per node "
                        "(leave out --in-process)")


def run_in_process(cfg: TwinConfig, *, work_dir: Path, extra_nodes: tuple[str, ...] = (),
                   env: dict | None = None) -> TwinRun:
    """Run every node in this process, on one executor (no inter-process transport);
    ``env``: its ROS_DOMAIN_ID (:func:`ros_environment`), default this process's."""
    import rclpy

    from .base import make_executor

    refuse_array_in_process(cfg)
    run_id = _run_id(cfg)
    params_file, summary_path = _write_params(cfg, work_dir, extra_nodes, run_id)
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
    summary, problem = _read_summary(summary_path, run_id, work_dir)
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
