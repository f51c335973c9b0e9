"""Issue 18 item 4, the array twin: N coupled flaps in flap_dynamics, one controller per flap in
its namespace /flap_N; the same numbers as the headless array run, recorded and summarised per flap."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from oswec_ros.array.layout import load_array
from oswec_ros.array.run import array_ptos, simulate_array
from oswec_ros.cli import app
from oswec_ros.config import WaveSpec
from oswec_ros.hydro import get_array_hydro
from oswec_ros.waves import wave_field
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.stepping import SteppingPolicy

REPO = Path(__file__).resolve().parents[1]
PAIR = REPO / "tests" / "data" / "coarse_pair.yaml"
DT = 0.1  # [s]
SEA = WaveSpec(kind="irregular", hs=2.5, tp=8.0, seed=1, n_components=100, ramp_time=20.0)
NO_FAULTS = {"fallback": 0, "late": 0, "stale": 0, "rejected": 0, "refused": 0}


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """The pair's array, its coupled coefficients (a fresh cache) and that cache folder."""
    cache = tmp_path_factory.mktemp("pair_cache")
    array = load_array(PAIR)
    return array, get_array_hydro(array, cache_dir=cache), cache


def wave(hydro):
    return wave_field(SEA, water_depth=hydro.water_depth)


# ------------------------------------------------------------------ the stepping policy, N flaps
def policy(pair, mode="lockstep", n_steps=20, timeout=2.0):
    _, hydro, _ = pair
    return SteppingPolicy(hydro, wave(hydro), DT, n_steps, now=0.0, mode=mode, command_timeout=timeout)


def test_lockstep_steps_once_every_flap_answered(pair):
    p = policy(pair)
    a, b = ImpedanceCommand(damping=1e6), ImpedanceCommand(damping=2e6)
    assert p.on_command(0, a, 0.01, flap=1) is None  # flap 2 answered; flap 1 not yet
    step = p.on_command(0, b, 0.02, flap=0)
    assert step.commands == (b, a) and [o.step for o in step.outputs] == [1, 1]


def test_a_flap_without_its_controller_gets_the_fallback_alone(pair):
    """Flap 2's controller is gone: flap 1's command is used, flap 2 has the fallback, counted on flap 2."""
    p = policy(pair)
    good = ImpedanceCommand(damping=1e6)
    assert p.on_command(0, good, 0.01, flap=0) is None
    assert p.on_tick(0.02, controller_connected=[True, True]) is None  # flap 2's command may still come
    step = p.on_tick(0.03, controller_connected=[True, False])
    assert step.commands == (good, ImpedanceCommand()) and "flap 2 step 0: no controller" in step.fallback
    assert p.records[0].faults["fallback"] == 0 and p.records[1].faults["fallback"] == 1


def test_a_second_command_for_a_flap_ends_the_run_naming_the_flap(pair):
    p = policy(pair)
    cmd = ImpedanceCommand(damping=1e6)
    for k in range(3):
        p.on_command(k, cmd, 0.01, flap=0)
        p.on_command(k, cmd, 0.01, flap=1)
    p.on_command(3, cmd, 0.02, flap=1)
    assert p.on_command(3, cmd, 0.02, flap=1) is None and p.finished
    assert p.refused == ["a second command for flap 2 step 3: two controllers are commanding the flap"]
    _, summary = p.outcome()
    assert not summary.complete and summary.faults["refused"] == 1


def test_realtime_holds_a_late_flap_alone(pair):
    p = policy(pair, mode="realtime", timeout=0.5)
    a, b = ImpedanceCommand(damping=1e6), ImpedanceCommand(damping=2e6)
    p.on_command(0, a, 0.01, flap=0)
    p.on_command(0, b, 0.01, flap=1)
    assert p.on_tick(0.1, True).commands == (a, b)
    p.on_command(1, ImpedanceCommand(damping=3e6), 0.15, flap=0)
    step = p.on_tick(0.2, True)  # flap 2 late: its last command is held
    assert step.commands == (ImpedanceCommand(damping=3e6), b)
    assert p.records[1].faults["late"] == 1 and p.records[0].faults["late"] == 0


def test_the_policy_steps_the_array_as_the_headless_run_does(pair):
    """Lockstep through the policy, each flap's law asked with its own state = simulate_array."""
    array, hydro, _ = pair
    sea, n = wave(hydro), 200
    laws, limits = array_ptos(array, hydro, DT, sea)
    p = SteppingPolicy(hydro, sea, DT, n, now=0.0, limits=limits)
    for k in range(n):
        for i, (law, state) in enumerate(zip(laws, p.outputs)):
            p.on_command(k, law.command(state, sea), 0.0, law.name, law.gains, flap=i)
    result, summary = p.outcome()
    laws, limits = array_ptos(array, hydro, DT, sea)
    headless = simulate_array(hydro, sea, laws, n * DT, DT, limits=limits)
    for twin_flap, ref in zip(result.flaps, headless.flaps):
        np.testing.assert_allclose(twin_flap.dataset["pitch"].values, ref.dataset["pitch"].values, rtol=0, atol=1e-12)
    assert summary.total_mean_power == pytest.approx(headless.total_mean_power, rel=1e-12)
    assert [f["run"]["pto"] for f in summary.as_dict()["flaps"]] == ["optimal_passive"] * 2


# ------------------------------------------------------------------ the twin, through the CLI
@pytest.mark.ros
def test_array_twin_equals_the_headless_array_run_and_its_bag(pair, tmp_path):
    """`oswec twin --array` (two processes of pto_controller, one per flap namespace) and `oswec array
    simulate` on the same sea: each flap's mean power to 1e-9; the bag's summary matches the live one."""
    _, hydro, cache = pair
    duration = 60.0
    sim_json, twin_json = tmp_path / "sim.json", tmp_path / "twin.json"
    r = CliRunner().invoke(app, ["array", "simulate", "--array", str(PAIR), "--wave", "irregular", "--hs", "2.5",
                                 "--tp", "8", "--seed", "1", "--n-components", "100", "--ramp", "20",
                                 "--duration", str(duration), "--cache-dir", str(cache), "--no-progress",
                                 "--json", str(sim_json)])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(app, ["twin", "--array", str(PAIR), "--duration", str(duration), "--bags", str(tmp_path),
                                 "--name", "pair", "--no-standard-topics", "--json", str(twin_json),
                                 "--set", f"/**.hydro_cache={cache}", "--set", "sea_state.wave.seed=1",
                                 "--set", "sea_state.wave.n_components=100", "--set", "sea_state.wave.ramp_time=20"])
    assert r.exit_code == 0, r.output
    twin, headless = json.loads(twin_json.read_text()), json.loads(sim_json.read_text())
    assert twin["faults"] == NO_FAULTS and twin["complete"]
    assert len(twin["flaps"]) == 2 and twin["flaps"][0]["position"] == pytest.approx([0.0, -11.0])
    for live, ref in zip(twin["flaps"], headless["flaps"]):
        assert live["run"]["mean_power"] == pytest.approx(ref["power"]["mean_power"] if "power" in ref
                                                          else ref["mean_power"], rel=1e-9)
        assert live["controller"]["commands"] == int(duration / DT) + 1
    assert twin["total_mean_power"] == pytest.approx(headless["total_mean_power"], rel=1e-9)
    assert "array of 2 flaps" in r.output and "flap 2 at x 0 m, y 11 m" in r.output
    r = CliRunner().invoke(app, ["replay", str(tmp_path / "pair"), "--summary"])
    assert r.exit_code == 0 and "matches the live summary" in r.output, r.output
    from oswec_ros.record import Bag
    counts = Bag(tmp_path / "pair").message_counts()
    assert counts["/flap_1/flap_state"] == counts["/flap_2/flap_state"] == counts["/clock"] == int(duration / DT) + 1


@pytest.mark.ros
def test_one_flap_of_an_array_gets_its_own_parameters(pair, tmp_path):
    """`--set flap_2/pto_controller.pto.kind=damper`: flap 2 runs that law, flap 1 the array file's."""
    _, _, cache = pair
    out = tmp_path / "twin.json"
    r = CliRunner().invoke(app, ["twin", "--array", str(PAIR), "--duration", "10", "--no-record",
                                 "--no-standard-topics", "--json", str(out), "--set", f"/**.hydro_cache={cache}",
                                 "--set", "flap_2/pto_controller.pto.kind=damper",
                                 "--set", "flap_2/pto_controller.pto.damping=3.0e6"])
    assert r.exit_code == 0, r.output
    flaps = json.loads(out.read_text())["flaps"]
    assert [f["run"]["pto"] for f in flaps] == ["optimal_passive", "damper"]
    assert flaps[1]["run"]["pto_gains"] == {"damping": 3.0e6}


@pytest.mark.parametrize("args, message", [
    (["--in-process"], "leave out --in-process"),
    (["--device", str(REPO / "tests" / "data" / "coarse_device.yaml")], "leave out --device"),
    (["--set", "flap_3/pto_controller.pto.damping=1"], "no such controller"),
])
def test_array_twin_refusals(args, message, tmp_path):
    r = CliRunner().invoke(app, ["twin", "--array", str(PAIR), "--no-record", "--duration", "1", *args])
    assert r.exit_code == 2 and message in r.output, r.output


@pytest.mark.ros
def test_a_controller_of_an_array_outside_a_flap_namespace_is_refused(tmp_path):
    from oswec_ros.nodes import launch
    proc = subprocess.run([sys.executable, "-m", "oswec_ros.nodes.pto_controller", "--ros-args",
                           "-p", f"array:={PAIR}", "-p", f"device:={REPO / 'tests' / 'data' / 'coarse_device.yaml'}"],
                          env=launch.ros_environment(log_dir=str(tmp_path)), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "runs in a flap's namespace" in proc.stdout + proc.stderr


def test_the_docs_arrays_load():
    """The coarse arrays the docs run: a row centred on y = 0, centres one width + gap apart."""
    for name, count in (("coarse_pair.yaml", 2), ("coarse_row5.yaml", 5)):
        array = load_array(REPO / "tests" / "data" / name)
        y = array.positions[:, 1]
        assert array.n_flaps == count and y.sum() == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(np.diff(y), array.device.flap.width + 4.0)


class _CentralController:
    """One node of ours commanding the whole array: every /flap_N/flap_state answered on
    /flap_N/pto_command with a torque command, -c x pitch rate held over the step."""

    def __init__(self, damping: float, n_flaps: int):
        import rclpy

        from oswec_interfaces.msg import FlapState, PtoCommand
        from oswec_ros.nodes.base import STEP_QOS

        self.node = rclpy.create_node("array_controller")
        self.damping, self.PtoCommand = damping, PtoCommand
        self.pubs = [self.node.create_publisher(PtoCommand, f"/flap_{i}/pto_command", STEP_QOS)
                     for i in range(1, n_flaps + 1)]
        for i in range(n_flaps):
            self.node.create_subscription(FlapState, f"/flap_{i + 1}/flap_state",
                                          lambda msg, i=i: self.answer(i, msg), STEP_QOS)

    def answer(self, i, msg):
        self.pubs[i].publish(self.PtoCommand(header=msg.header, run_id=msg.run_id, step=msg.step,
                                             torque=-self.damping * msg.pitch_rate))


@pytest.mark.ros
def test_one_external_node_can_command_the_whole_array(pair, tmp_path):
    """`--no-controller`: a central controller of ours answers both flaps; the run equals the
    array core stepped by hand with the same torque commands (each flap's mean power to 1e-9)."""
    import rclpy

    from oswec_ros.dynamics.array_simulator import ArraySimulator
    from oswec_ros.nodes.base import make_executor
    from oswec_ros.nodes.launch import ros_environment

    _, hydro, cache = pair
    damping, duration = 2.0e6, 30.0
    out = tmp_path / "twin.json"
    env = {**ros_environment(log_dir=str(tmp_path)), "COLUMNS": "400"}
    proc = subprocess.Popen([sys.executable, "-m", "oswec_ros.cli", "twin", "--array", str(PAIR), "--no-controller",
                             "--duration", str(duration), "--no-record", "--no-standard-topics", "--json", str(out),
                             "--set", f"/**.hydro_cache={cache}", "--set", "sea_state.wave.seed=1",
                             "--set", "sea_state.wave.n_components=100", "--set", "sea_state.wave.ramp_time=20"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()  # on the session's domain (tests/conftest.py), which the twin is handed down
    ours = None
    try:
        ours = _CentralController(damping, 2)
        executor = make_executor()
        executor.add_node(ours.node)
        deadline = time.monotonic() + 300
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    finally:
        if ours is not None:
            ours.node.destroy_node()
        rclpy.try_shutdown()
    log, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, log
    assert "/flap_N/pto_command" in log
    sim, n = ArraySimulator(hydro, wave(hydro), DT), int(round(duration / DT))
    for _ in range(n):
        sim.step([ImpedanceCommand(torque_offset=-damping * s.pitch_rate) for s in sim.state])
    policy = SteppingPolicy(hydro, wave(hydro), DT, n, now=0.0)  # the same figures, from the same steps
    for k in range(n):
        for i, s in enumerate(policy.outputs):
            policy.on_command(k, ImpedanceCommand(torque_offset=-damping * s.pitch_rate), 0.0, flap=i)
    np.testing.assert_allclose([o.pitch for o in policy.outputs], [o.pitch for o in sim.output], rtol=0, atol=1e-15)
    _, ref = policy.outcome()
    twin = json.loads(out.read_text())
    assert twin["faults"] == NO_FAULTS
    for live, expected in zip(twin["flaps"], ref.flaps):
        assert live["run"]["mean_power"] == pytest.approx(expected["run"]["mean_power"], rel=1e-9)
        assert live["run"]["max_abs_torque_pto"] > 1e3  # [N m]: applied, not dropped
