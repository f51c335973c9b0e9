"""The twin works with the ROS 2 tools people already run: every node answers `ros2 param list`,
read-only parameters say so, the PTO gains can be changed in a run (and the bag shows it), the
by-hand command of docs/twin.md keeps its override, the standard topics and the Foxglove
WebSocket server carry the run."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from oswec_ros.config import load_device
from oswec_ros.domain import reserve_domain_id
from oswec_ros.nodes import launch

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[1]
DEVICE = REPO / "tests" / "data" / "coarse_device.yaml"
TWIN_CONFIG = REPO / "config" / "twin" / "default.yaml"
BIN = Path(sys.executable).parent
TWIN_NODES = {"sea_state", "pto_controller", "flap_dynamics", "recorder", "rerun_bridge", "standard_topics"}
ALL_TOPICS = ["/clock", "/wave_spectrum", "/sea_state", "/flap_state", "/pto_command", "/power",
              "/joint_states", "/markers", "/diagnostics"]


@pytest.fixture(scope="module")
def hydro_cache(tmp_path_factory):
    cache = tmp_path_factory.mktemp("hydro")
    from oswec_ros.hydro import get_hydro
    get_hydro(load_device(DEVICE), cache_dir=cache)
    return cache


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveTwin:
    """A realtime twin run with every node (recorder, Rerun bridge saving, standard topics with
    Foxglove) in its own processes, in a thread; :meth:`stop` ends it with Ctrl-C to flap_dynamics."""

    def __init__(self, tmp: Path, cache: Path):
        self.bag, self.port = tmp / "bag", _free_port()
        cfg = launch.TwinConfig(TWIN_CONFIG, [
            f"/**.device={DEVICE}", f"/**.hydro_cache={cache}", "sea_state.wave.n_components=100",
            "flap_dynamics.mode=realtime", "flap_dynamics.duration=120", "flap_dynamics.realtime_priority=0",
            f"recorder.bag={self.bag}", f"recorder.topics={json.dumps(ALL_TOPICS)}",
            "rerun_bridge.sink=save", f"rerun_bridge.rrd_path={tmp / 'run.rrd'}",
            f"standard_topics.foxglove_port={self.port}",
            "standard_topics.marker_period=0.1", "standard_topics.diagnostics_period=0.2"])
        env = launch.ros_environment(log_dir=str(tmp))
        self.started = threading.Event()
        self.result = None
        extra = ("recorder", "rerun_bridge", "standard_topics")
        self.thread = threading.Thread(target=self._run, args=(cfg, tmp, env, extra), daemon=True)
        self.thread.start()

    def _run(self, cfg, tmp, env, extra):
        try:
            self.result = launch.run_processes(cfg, work_dir=tmp, env=env, extra_nodes=extra,
                                               on_start=self._on_start)
        finally:
            self.started.set()  # also when it failed: the fixture says so at once

    def _on_start(self, nodes):
        self.nodes = nodes
        deadline = time.monotonic() + 90
        while "realtime run" not in nodes.log("flap_dynamics") and time.monotonic() < deadline:
            time.sleep(0.05)
        self.started.set()

    def stop(self):
        if self.result is None:
            self.nodes.procs["flap_dynamics"].send_signal(signal.SIGINT)
            self.thread.join(timeout=120)
        return self.result


@pytest.fixture(scope="module")
def live(tmp_path_factory, hydro_cache):
    twin = LiveTwin(tmp_path_factory.mktemp("live"), hydro_cache)
    assert twin.started.wait(120) and hasattr(twin, "nodes"), "the twin did not start"
    assert "realtime run" in twin.nodes.log("flap_dynamics"), {n: twin.nodes.log(n)[-1500:] for n in twin.nodes.logs}
    yield twin
    twin.stop()


@pytest.fixture(scope="module")
def ros(live):
    """A node of this process on the twin's ROS domain (the session's), spun by the tests."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("rostools_test", context=context)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _spin_until(node, future, timeout: float):
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        executor.spin_until_future_complete(future, timeout_sec=timeout)
    finally:
        executor.remove_node(node)
    return future.result() if future.done() else None


def _graph(ros, timeout=30.0) -> list[tuple[str, str]]:
    deadline = time.monotonic() + timeout
    while True:
        nodes = ros.get_node_names_and_namespaces()
        if TWIN_NODES <= {n for n, _ in nodes} or time.monotonic() > deadline:
            return nodes
        time.sleep(0.2)


def test_every_node_answers_param_list_and_the_readers_are_hidden_without_services(live, ros):
    """What `ros2 param list` does: list_parameters on every node that offers it, all answered."""
    from rcl_interfaces.srv import ListParameters
    nodes = _graph(ros)
    visible = {n for n, _ in nodes if not n.startswith("_")} - {"rostools_test"}
    assert visible == TWIN_NODES, nodes
    readers = [(n, ns) for n, ns in nodes if n.endswith("_reader")]
    assert {n for n, _ in readers} == {"_recorder_reader", "_rerun_bridge_reader",
                                       "_standard_topics_reader"}
    for name, ns in readers:
        assert ros.get_service_names_and_types_by_node(name, ns) == [], name
    started = time.monotonic()
    for name, ns in nodes:
        if name == "rostools_test":
            continue
        service = f"{ns.rstrip('/')}/{name}/list_parameters"
        if service not in {s for s, _ in ros.get_service_names_and_types()}:
            continue
        client = ros.create_client(ListParameters, service)
        assert client.wait_for_service(timeout_sec=5.0), service
        answer = _spin_until(ros, client.call_async(ListParameters.Request()), timeout=5.0)
        ros.destroy_client(client)
        assert answer is not None, f"{service} did not answer"
        assert "use_sim_time" in answer.result.names
    assert time.monotonic() - started < 20.0


_clients = {}


def _set(ros, node: str, name: str, value):
    """What `ros2 param set` does: one SetParameters call; its result."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    client = _clients.setdefault(node, AsyncParameterClient(ros, node))
    assert client.wait_for_services(timeout_sec=10.0), node
    results = _spin_until(ros, client.set_parameters([Parameter(name, value=value)]), timeout=10.0)
    return results.results[0]


@pytest.mark.parametrize("node, name, value", [("flap_dynamics", "duration", 60.0), ("flap_dynamics", "dt", 0.05),
                                               ("sea_state", "wave.hs", 1.0), ("pto_controller", "device", "x.yaml"),
                                               ("flap_dynamics", "stroke_limit", 0.3)])
def test_parameters_that_cannot_change_in_a_run_are_read_only(live, ros, node, name, value):
    result = _set(ros, node, name, value)
    assert not result.successful and "read-only" in result.reason, result


def test_bad_pto_gain_is_refused_with_the_reason(live, ros):
    result = _set(ros, "pto_controller", "pto.kind", "magic")
    assert not result.successful and "pto.kind" in result.reason, result
    result = _set(ros, "pto_controller", "pto.damping", -5.0)
    assert not result.successful and "pto.damping" in result.reason, result


def _receive(ros, topic: str, cls, count: int = 1, timeout: float = 10.0) -> list:
    from rclpy.task import Future
    got, done = [], Future()

    def take(msg):
        got.append(msg)
        if len(got) >= count and not done.done():
            done.set_result(True)
    sub = ros.create_subscription(cls, topic, take, 100)
    _spin_until(ros, done, timeout)
    ros.destroy_subscription(sub)
    return got


def test_standard_topics_carry_the_hinge_the_scene_and_the_diagnostics(live, ros):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import Marker, MarkerArray

    joints = _receive(ros, "/joint_states", JointState, count=5)
    assert len(joints) == 5 and all(j.name == ["hinge"] for j in joints)
    stamps = [j.header.stamp.sec + 1e-9 * j.header.stamp.nanosec for j in joints]
    assert all(b - a == pytest.approx(0.1, abs=1e-6) for a, b in zip(stamps, stamps[1:]))  # one per step
    (markers,) = _receive(ros, "/markers", MarkerArray)
    flap = next(m for m in markers.markers if m.ns == "flap")
    assert flap.header.frame_id == "world" and flap.type == Marker.CUBE
    assert {m.ns for m in markers.markers} >= {"flap", "base", "seabed", "water_line"}
    (diag,) = _receive(ros, "/diagnostics", DiagnosticArray)
    values = {kv.key: kv.value for kv in diag.status[0].values}
    assert len(values["run id"]) == 32 and int(values["steps"]) > 0  # the launcher's run id
    assert float(values["step rate [steps/s]"]) == pytest.approx(10.0, rel=0.5)  # realtime, 0.1 s steps
    assert values["steps without a PTO command"] == "0"


def test_foxglove_websocket_advertises_the_channels_and_sends_messages(live):
    import asyncio

    import websockets

    async def session():
        async with websockets.connect(f"ws://127.0.0.1:{live.port}",
                                      subprotocols=["foxglove.sdk.v1"]) as ws:
            channels = {}
            while "/joint_states" not in channels:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": channels["/joint_states"]["id"]}]}))
            while isinstance(frame := await asyncio.wait_for(ws.recv(), 10), str):
                pass
            return channels, frame

    channels, frame = asyncio.run(session())
    assert set(channels) == {"/joint_states", "/markers", "/diagnostics", "/power"}
    assert channels["/joint_states"]["encoding"] == "cdr"
    assert channels["/joint_states"]["schemaEncoding"] == "ros2msg"
    assert frame[0] == 0x01 and int.from_bytes(frame[1:5], "little") == 1  # message data, subscription 1
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    assert deserialize_message(frame[13:], JointState).name == ["hinge"]


def test_pto_gain_change_takes_effect_at_the_next_step_and_the_bag_shows_it(live, ros):
    result = _set(ros, "pto_controller", "pto.damping", 30000)  # an integer: as `ros2 param set` sends it
    assert result.successful, result
    time.sleep(1.0)
    run = live.stop()
    assert run.summary is not None
    from oswec_ros.record import Bag
    bag = Bag(live.bag)
    dampings = [msg.damping for _, msg in bag.decoded(["/pto_command"])]
    change = next(i for i, d in enumerate(dampings) if d != 12000.0)
    assert change > 0 and set(dampings[:change]) == {12000.0} and set(dampings[change:]) == {30000.0}
    counts = bag.message_counts()
    assert counts["/joint_states"] == counts["/flap_state"] > 0
    assert counts["/markers"] > 0 and counts["/diagnostics"] > 0
    assert "PTO changed" in live.nodes.log("pto_controller")


def test_by_hand_node_scoped_override_beats_the_params_file(tmp_path, hydro_cache):
    """docs/twin.md's by-hand start: console scripts, the default params file, a second params file
    for the coarse device, and `-p flap_dynamics:duration:=6.0` over the file's 400 s."""
    extra = tmp_path / "test.yaml"
    extra.write_text(yaml.safe_dump({
        "/**": {"ros__parameters": {"device": str(DEVICE), "hydro_cache": str(hydro_cache)}},
        "sea_state": {"ros__parameters": {"wave": {"n_components": 100}}}}))
    summary = tmp_path / "summary.json"
    env = launch.ros_environment(reserve_domain_id(int(os.environ["ROS_DOMAIN_ID"]) + 1), str(tmp_path))
    files = ["--ros-args", "--params-file", str(TWIN_CONFIG), "--params-file", str(extra)]
    procs = [subprocess.Popen([str(BIN / f"oswec-{node}"), *files], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL) for node in ("sea-state", "pto-controller")]
    try:
        flap = subprocess.run([str(BIN / "oswec-flap-dynamics"), *files, "-p", "flap_dynamics:duration:=6.0",
                               "-p", f"flap_dynamics:summary_path:={summary}"],
                              env=env, capture_output=True, text=True, timeout=180)
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
            p.wait(timeout=30)
    assert flap.returncode == 0, flap.stderr[-2000:]
    assert json.loads(summary.read_text())["steps"] == 60
