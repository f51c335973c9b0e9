"""The ROS 2 twin: nodes as separate processes give the headless core's numbers; faults are
counted; bad parameters are named."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from oswec_ros.chain import simulate
from oswec_ros.config import WaveSpec, load_device
from oswec_ros.waves import wave_field
from oswec_ros.nodes import launch
from oswec_ros.pto import ImpedanceCommand

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[1]
DEVICE = REPO / "tests" / "data" / "coarse_device.yaml"
TWIN_CONFIG = REPO / "config" / "twin" / "default.yaml"


@pytest.fixture(scope="module")
def hydro_cache(tmp_path_factory):
    """The coarse device's hydro database, built once for this module."""
    cache = tmp_path_factory.mktemp("hydro")
    from oswec_ros.hydro import get_hydro
    hydro = get_hydro(load_device(DEVICE), cache_dir=cache)
    return cache, hydro


def twin_config(hydro_cache, *overrides):
    cache, _ = hydro_cache
    return launch.TwinConfig(TWIN_CONFIG, [f"/**.device={DEVICE}", f"/**.hydro_cache={cache}",
                                           "sea_state.wave.n_components=100", *overrides])


def run_twin(tmp_path, cfg, on_start=None):
    env = launch.ros_environment(log_dir=str(tmp_path))
    result = launch.run_processes(cfg, work_dir=tmp_path, env=env, on_start=on_start)
    assert result.summary is not None, {n: result.log_tail(n) for n in result.log_files}
    return result


def wait_for_log(nodes, text, timeout=60.0):
    """Block until flap_dynamics has logged ``text`` (the run has started)."""
    deadline = time.monotonic() + timeout
    while text not in nodes.log("flap_dynamics"):
        assert time.monotonic() < deadline, nodes.log("flap_dynamics")
        time.sleep(0.01)


def test_lockstep_through_three_processes_equals_the_headless_core(tmp_path, hydro_cache):
    out = tmp_path / "twin.nc"
    cfg = twin_config(hydro_cache, "flap_dynamics.duration=60", f"flap_dynamics.output_path={out}")
    result = run_twin(tmp_path, cfg)
    assert result.summary["complete"] and result.summary["steps"] == 600
    assert result.summary["faults"] == {"fallback": 0, "late": 0, "stale": 0, "rejected": 0, "refused": 0}

    _, hydro = hydro_cache
    wave = wave_field(WaveSpec(n_components=100), water_depth=hydro.water_depth)  # the params file's sea
    ref = simulate(hydro, wave, ImpedanceCommand(damping=12000.0), duration=60.0, dt=0.1).dataset
    twin = xr.open_dataset(out)
    for name in ("pitch", "pitch_rate", "power", "torque_pto", "torque_excitation"):
        scale = np.max(np.abs(ref[name].values))
        assert np.max(np.abs(twin[name].values - ref[name].values)) <= 1e-9 * scale, name
    assert result.summary["run"]["mean_power"] == pytest.approx(
        float(ref.attrs["mean_power"]), rel=1e-9)


def test_killed_controller_falls_back_and_the_run_completes(tmp_path, hydro_cache):
    cfg = twin_config(hydro_cache, "flap_dynamics.duration=400", "flap_dynamics.command_timeout=0.3")

    def kill_controller_soon(nodes):
        wait_for_log(nodes, "lockstep run")
        time.sleep(0.5)
        nodes.procs["pto_controller"].send_signal(signal.SIGKILL)

    result = run_twin(tmp_path, cfg, on_start=kill_controller_soon)
    s = result.summary
    assert s["complete"] and s["steps"] == 4000
    assert 0 < s["faults"]["fallback"] < 4000
    assert s["fault_examples"]["fallback"]


def test_restarted_controller_rejoins_in_realtime(tmp_path, hydro_cache):
    cfg = twin_config(hydro_cache, "flap_dynamics.mode=realtime", "flap_dynamics.duration=8",
                      "flap_dynamics.command_timeout=0.3")

    def kill_and_restart(nodes):
        wait_for_log(nodes, "realtime run")
        time.sleep(2.0)
        nodes.procs["pto_controller"].kill()
        nodes.procs["pto_controller"].wait()
        time.sleep(1.5)
        nodes.start("pto_controller")

    s = run_twin(tmp_path, cfg, on_start=kill_and_restart).summary
    assert s["complete"] and s["steps"] == 80
    lost = s["faults"]["fallback"] + s["faults"]["late"]
    # ~1.5 s without a controller plus its start-up (~1 s), then it answers again
    assert 10 <= lost <= 60, s["faults"]
    assert s["faults"]["fallback"] > 0


def test_realtime_keeps_the_step(tmp_path, hydro_cache):
    cfg = twin_config(hydro_cache, "flap_dynamics.mode=realtime", "flap_dynamics.duration=3")
    s = run_twin(tmp_path, cfg).summary
    assert s["complete"] and s["steps"] == 30
    assert s["wall_time"] == pytest.approx(3.0, abs=0.6)  # ticks slip on a loaded 2-core machine
    # the median tick is on time; a shared CI machine can stall single ticks (benchmark: p99)
    assert s["jitter_p50"] < 0.005 and s["jitter_max"] < 0.25


@pytest.mark.parametrize("node,param,value,expect", [
    ("sea_state", "wave.hs", "-1.0", "parameter 'wave.hs' must be > 0 [m] (got -1.0)"),
    ("flap_dynamics", "mode", "fast", "parameter 'mode' must be 'lockstep' or 'realtime'"),
    ("pto_controller", "pto.damping", "lots", "parameter 'pto.damping' must be float, got 'lots'"),
    ("pto_controller", "pto.kind", "magic", "parameter 'pto.kind' must be 'damper', 'spring_damper' or 'optimal_passive'"),
    ("sea_state", "device", "/nonexistent.yaml", "parameter 'device': /nonexistent.yaml: no such"),
])
def test_invalid_parameter_is_named(tmp_path, node, param, value, expect):
    env = launch.ros_environment(log_dir=str(tmp_path))
    out = subprocess.run([sys.executable, "-m", f"oswec_ros.nodes.{node}", "--ros-args", "-p",
                          f"{param}:={value}"], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    assert expect in out.stderr


def test_nan_commands_are_rejected_and_counted(tmp_path, hydro_cache):
    """A controller that sends a NaN command before each good one: every NaN is rejected."""
    import json
    import math

    import rclpy
    from oswec_interfaces.msg import FlapState, PtoCommand

    from oswec_ros.nodes.base import STEP_QOS, make_executor
    from oswec_ros.nodes.flap_dynamics import FlapDynamicsNode
    from oswec_ros.nodes.sea_state import SeaStateNode
    from oswec_ros.nodes.twin_params import write_params

    cfg = twin_config(hydro_cache, "flap_dynamics.duration=5")
    params, summary_path = write_params(cfg, tmp_path, ())
    rclpy.init(args=["test", "--ros-args", "--params-file", str(params)])
    try:
        sea, flap = SeaStateNode(), FlapDynamicsNode()
        bad = rclpy.create_node("pto_controller")
        pub = bad.create_publisher(PtoCommand, "/pto_command", STEP_QOS)

        def answer(msg):
            pub.publish(PtoCommand(header=msg.header, run_id=msg.run_id, step=msg.step, damping=math.nan, torque_limit=math.inf))
            pub.publish(PtoCommand(header=msg.header, run_id=msg.run_id, step=msg.step, damping=12000.0,
                                   torque=-12000.0 * msg.pitch_rate, torque_limit=math.inf))

        bad.create_subscription(FlapState, "/flap_state", answer, STEP_QOS)
        executor = make_executor()
        for node in (sea, flap, bad):
            executor.add_node(node)
        deadline = time.monotonic() + 60
        while not flap.done and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        flap.finish()
        for node in (sea, flap, bad):
            node.destroy_node()  # the latched /wave_spectrum must not reach the later tests' runs
    finally:
        rclpy.try_shutdown()
    s = json.loads(summary_path.read_text())
    assert s["complete"] and s["steps"] == 50
    assert s["faults"]["rejected"] == 50 and s["faults"]["fallback"] == 0
    assert "damping must be a finite number" in s["fault_examples"]["rejected"][0]


def _nodes_of(launcher_pid: int) -> list[int]:
    """PIDs of the node processes this launcher started (found by their environment)."""
    from oswec_ros.nodes.base import LAUNCHER_PID

    mark = f"{LAUNCHER_PID}={launcher_pid}".encode()
    pids = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and mark in (entry / "environ").read_bytes().split(b"\0"):
                pids.append(int(entry.name))
        except OSError:
            pass
    return pids


def test_nodes_end_when_the_launcher_is_killed(tmp_path, hydro_cache):
    """SIGKILL to `oswec twin`: no node outlives it (an orphan would publish into the next run on
    its ROS domain)."""
    cache, _ = hydro_cache
    env = launch.ros_environment(log_dir=str(tmp_path))
    env["OSWEC_HYDRO_CACHE"] = str(cache)
    proc = subprocess.Popen(
        [sys.executable, "-m", "oswec_ros.cli", "twin", "--mode", "realtime", "--duration", "120",
         "--bags", str(tmp_path / "bags"), "--set", f"/**.device={DEVICE}", "--set", f"/**.hydro_cache={cache}"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for_clock(ticks=10, timeout=120.0)
        assert len(_nodes_of(proc.pid)) == 5  # three nodes, the recorder and standard_topics
    finally:  # never leave a twin running into the next test's domain
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 20
    while _nodes_of(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _nodes_of(proc.pid) == []


def test_the_sea_at_each_step_is_the_wave_s_elevation_whatever_the_chunk():
    """waves.SeaAtSteps (the plant's /sea_state): step k's elevation and ramp are the wave's at
    t = k dt, bit for bit the value computed alone, across chunk boundaries and out of order."""
    from oswec_ros.waves import SeaAtSteps, irregular_wave

    wave = irregular_wave(2.5, 8.0, seed=1, n_components=300, ramp_time=100.0, water_depth=10.9)
    sea = SeaAtSteps(wave, 0.1, chunk=64)
    for k in (0, 1, 63, 64, 65, 2000, 3, 1999):
        t = 0.1 * k
        assert sea.at(k) == (wave.elevation(t)[0], float(wave.ramp(t))), k

def _wait_for_clock(ticks: int, timeout: float) -> None:
    """Listen on this session's ROS domain until the twin has published ``ticks`` /clock messages."""
    import rclpy
    from rosgraph_msgs.msg import Clock

    from oswec_ros.nodes.base import STEP_QOS

    rclpy.init()
    try:
        node = rclpy.create_node("clock_watcher")
        seen = []
        node.create_subscription(Clock, "/clock", seen.append, STEP_QOS)
        deadline = time.monotonic() + timeout
        while len(seen) < ticks:
            assert time.monotonic() < deadline, "the twin never started"
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        rclpy.try_shutdown()


def test_ctrl_c_in_the_launcher_stops_cleanly_with_a_summary(tmp_path, hydro_cache):
    cache, _ = hydro_cache
    env = launch.ros_environment(log_dir=str(tmp_path))
    env["OSWEC_HYDRO_CACHE"] = str(cache)
    proc = subprocess.Popen(
        [sys.executable, "-m", "oswec_ros.cli", "twin", "--mode", "realtime", "--duration", "120",
         "--bags", str(tmp_path / "bags"),
         "--set", f"/**.device={DEVICE}", "--set", f"/**.hydro_cache={cache}",
         "--json", str(tmp_path / "s.json")], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)
    _wait_for_clock(ticks=20, timeout=120.0)  # the run is under way
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 1, out
    assert "INCOMPLETE" in out, out
    import json
    s = json.loads((tmp_path / "s.json").read_text())
    assert not s["complete"] and 0 < s["steps"] < 1200


def test_a_second_interrupt_while_the_first_is_handled_does_not_stop_the_node_finishing(monkeypatch):
    """base._ignore_interrupts: a SIGINT raised inside signal.signal (two SIGINTs within microseconds,
    seen in CI: the plant then wrote no summary) is absorbed and SIGINT ends up ignored."""
    import signal as signal_module

    from oswec_ros.nodes import base

    real, calls = signal_module.signal, []

    def interrupted_once(sig, handler):
        calls.append(handler)
        if len(calls) == 1:
            raise KeyboardInterrupt
        return real(sig, handler)

    previous = signal_module.getsignal(signal_module.SIGINT)
    monkeypatch.setattr(base.signal, "signal", interrupted_once)
    try:
        base._ignore_interrupts()
        assert calls == [signal_module.SIG_IGN] * 2
        assert signal_module.getsignal(signal_module.SIGINT) == signal_module.SIG_IGN
    finally:
        real(signal_module.SIGINT, previous)


def test_realtime_ticks_start_on_a_grid_from_step_0(tmp_path, hydro_cache, monkeypatch):
    """A tick that comes late before step 0 (the plant busy: a long set-up, a loaded machine) left
    the timer overdue, and its catch-up made the first step interval short by the delay (47-93 ms
    measured with the default twin). The steps' timer now starts at step 0's tick. In one process,
    the plant held up right after the first command came."""
    from oswec_ros.nodes.flap_dynamics import FlapDynamicsNode

    on_command, plant = FlapDynamicsNode.on_command, []

    def held_up(node, data, i=0):
        on_command(node, data, i)
        if node.policy.steps_done == 0:
            plant.append(node)
            time.sleep(0.15)  # 1.5 steps: the next tick is overdue

    monkeypatch.setattr(FlapDynamicsNode, "on_command", held_up)
    cfg = twin_config(hydro_cache, "flap_dynamics.mode=realtime", "flap_dynamics.duration=2",
                      "flap_dynamics.realtime_priority=0")  # (not this test process on SCHED_FIFO)
    env = launch.ros_environment(log_dir=str(tmp_path))
    s = launch.run_in_process(cfg, work_dir=tmp_path, env=env).summary
    assert s["complete"] and s["steps"] == 20
    intervals = np.diff(plant[0].policy.tick_times)
    # measured: 100.2-100.3 ms; before: 8-20 ms (the timer's catch-up), and 13-24 ms off 0.1 s with
    # the policy's early-tick rule alone (the timer's grid not restarted at step 0)
    assert intervals[0] == pytest.approx(0.1, abs=0.01), intervals
    assert np.median(intervals) == pytest.approx(0.1, abs=0.001)
