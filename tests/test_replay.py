"""Replay: the recorded bytes go out again in order with /clock, at the asked rate; the `oswec
replay` and `oswec twin` commands (record, summary, info, recover, Rerun .rrd, bad input)."""

import json
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import typer
from test_record import hydro_cache  # noqa: F401 (module fixture, shared cache)
from test_record_bag import DT, N, write_bag
from test_twin import DEVICE
from typer.testing import CliRunner

from oswec_ros.commands import replay as replay_cmd
from oswec_ros.commands import twin as twin_cmd
from oswec_ros.record import Bag

pytestmark = pytest.mark.ros
runner = CliRunner()


def said(result) -> str:
    """What a command printed, lines joined (rich wraps at the terminal width)."""
    return " ".join(result.output.split())


def cli_app() -> typer.Typer:
    app = typer.Typer()
    replay_cmd.register(app)
    twin_cmd.register(app)
    return app


class Listener:
    """A node in a thread that keeps every raw message of ``topics`` with its arrival time."""

    def __init__(self, topics: dict, name: str = "replay_check"):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from oswec_ros.nodes.base import LATCHED_QOS, STEP_QOS
        from oswec_ros.nodes.base import message_class

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.got = {t: [] for t in topics}
        for topic, msgtype in topics.items():
            qos = LATCHED_QOS if topic == "/wave_spectrum" else STEP_QOS
            self.node.create_subscription(message_class(msgtype), topic, self._keep(topic), qos, raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _keep(self, topic):
        return lambda data: self.got[topic].append((time.monotonic(), data))

    def _spin(self):
        while not self.stop:
            self.executor.spin_once(timeout_sec=0.05)

    def wait(self, counts: dict, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while any(len(self.got[t]) < n for t, n in counts.items()) and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)  # anything beyond the expected would show now

    def close(self):
        self.stop = True
        self.thread.join()
        self.node.destroy_node()
        self.context.try_shutdown()


def replay_process(bag: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "oswec_ros.cli", "replay", str(bag), "--wait-for",
                             "replay_check", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_replay_fast_republishes_the_recorded_bytes_in_order(tmp_path):
    written = write_bag(tmp_path / "run1")
    bag = Bag(tmp_path / "run1")
    listener = Listener(bag.topic_types())
    try:
        proc = replay_process(tmp_path / "run1", "--fast")
        listener.wait(dict.fromkeys(bag.topic_types(), N))
        out, _ = proc.communicate(timeout=60)
    finally:
        listener.close()
    assert proc.returncode == 0, out
    for topic in bag.topic_types():
        assert [d for _, d in listener.got[topic]] == [d for t, d in written if t == topic], topic
    assert "replayed 900 messages" in out


def test_replay_at_a_rate_keeps_simulation_time_and_makes_the_clock(tmp_path):
    """Only /flap_state, at 10x: 29.9 s of simulation in ~3 s; /clock is made from the log times."""
    write_bag(tmp_path / "run1")
    listener = Listener({"/flap_state": "oswec_interfaces/msg/FlapState", "/clock": "rosgraph_msgs/msg/Clock"})
    try:
        proc = replay_process(tmp_path / "run1", "--rate", "10", "--topics", "/flap_state")
        listener.wait({"/flap_state": N, "/clock": N})
        out, _ = proc.communicate(timeout=60)
    finally:
        listener.close()
    assert proc.returncode == 0, out
    arrivals = np.array([t for t, _ in listener.got["/flap_state"]])
    assert len(arrivals) == N and arrivals[-1] - arrivals[0] == pytest.approx((N - 1) * DT / 10, abs=0.5)
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    clocks = [deserialize_message(d, Clock).clock for _, d in listener.got["/clock"]]
    assert [c.sec * 10**9 + c.nanosec for c in clocks] == [round(k * DT * 1e9) for k in range(N)]


def oswec(*args: str) -> subprocess.CompletedProcess:
    """The installed command in a process of its own (rclpy's EventsExecutor needs real stdio)."""
    return subprocess.run([sys.executable, "-m", "oswec_ros.cli", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory, hydro_cache):  # noqa: F811 (the imported fixture)
    """`oswec twin --in-process --rerun save`: recorder and bridge in the launcher's own executor."""
    cache, _ = hydro_cache
    bags = tmp_path_factory.mktemp("cli") / "bags"
    args = ["twin", "--in-process", "--duration", "20", "--name", "cli1", "--bags", str(bags), "--rerun", "save",
            "--set", f"/**.device={DEVICE}", "--set", f"/**.hydro_cache={cache}",
            "--set", "sea_state.wave.n_components=50"]
    return bags, args, oswec(*args)


def test_twin_command_records_and_saves_the_rerun_view(cli_run):
    from rerun.chunk import RrdReader

    from oswec_ros import viz

    bags, args, result = cli_run
    assert result.returncode == 0, result.stdout + result.stderr
    assert "recorded" in result.stderr and "Rerun recording" in result.stderr
    bag = Bag(bags / "cli1")
    counts = bag.message_counts()
    assert bag.finished and counts["/wave_spectrum"] == 1
    assert counts["/flap_state"] >= 200 and counts["/pto_command"] == counts["/power"] == counts["/flap_state"]
    assert json.loads((bags / "cli1" / "summary.json").read_text())["complete"]
    store = RrdReader(bags / "cli1" / "cli1.rrd").stream().collect()
    assert store.reader(index=viz.TIMELINE, contents=viz.PITCH).to_arrow_table().num_rows == counts["/flap_state"]

    again = runner.invoke(cli_app(), args)
    assert again.exit_code == 2 and "exists already" in said(again)


def test_replay_summary_info_and_recover_commands(cli_run):
    bags, _, _ = cli_run
    bag = bags / "cli1"
    result = runner.invoke(cli_app(), ["replay", str(bag), "--info"])
    assert result.exit_code == 0 and "oswec_interfaces/msg/FlapState" in said(result)
    assert "hydro_hash" in said(result) and "git_commit" in said(result)

    bag_only = bag.parent / "no_live"  # the bag without the live summary beside it
    bag_only.mkdir()
    for f in ("metadata.yaml", "cli1_0.mcap"):
        shutil.copy(bag / f, bag_only / f)
    result = runner.invoke(cli_app(), ["replay", str(bag_only), "--summary", "--json", str(bags / "s.json")])
    assert result.exit_code == 0, result.output
    assert "mean absorbed power" in said(result) and "faults: no_command 0" in said(result)
    s = json.loads((bags / "s.json").read_text())
    assert s["run"]["pto"] == "damper" and s["run"]["seed"] == 0 and s["mode"] == "lockstep"

    live = json.loads((bag / "summary.json").read_text())
    live["run"]["mean_power"] = s["run"]["mean_power"] * 1.01  # a live summary that disagrees
    (bag_only / "summary.json").write_text(json.dumps(live))
    result = runner.invoke(cli_app(), ["replay", str(bag_only), "--summary"])
    assert result.exit_code == 1 and "DIFFERS" in said(result) and "mean_power" in said(result)

    result = runner.invoke(cli_app(), ["replay", str(bag), "--recover"])
    assert result.exit_code == 2 and "nothing to recover" in said(result)


@pytest.mark.parametrize("args,expect", [
    (["replay", "/nonexistent/bag"], "no such bag"),
    (["replay", "{bag}", "--topics", "/nope"], "no topic /nope in the bag"),
    (["replay", "{bag}", "--rate", "0"], "--rate must be > 0"),
    (["replay", "{bag}", "--rerun", "tv"], "expected one of spawn, web, connect, save"),
    (["twin", "--rerun", "tv"], "expected one of spawn, web, connect, save"),
])
def test_bad_input_is_named(tmp_path, args, expect):
    write_bag(tmp_path / "run1")
    result = runner.invoke(cli_app(), [a.format(bag=tmp_path / "run1") for a in args])
    assert result.exit_code == 2, result.output
    assert expect in said(result)
