"""Issue 15 (run identity, bag honesty) and 17 (message header): foreign runs, losses, locks, determinism."""

import math
import signal
import subprocess
import sys
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_twin import DEVICE, twin_config

from oswec_ros.nodes import launch
from oswec_ros.record import Bag, BagError, recover, run_id_span
from oswec_ros.record.loss import LossLedger

pytestmark = pytest.mark.ros

TOPICS = ("/clock", "/wave_spectrum", "/sea_state", "/flap_state", "/pto_command", "/power")


@pytest.fixture(scope="module")
def hydro_cache(tmp_path_factory):
    cache = tmp_path_factory.mktemp("hydro")
    from oswec_ros.config import load_device
    from oswec_ros.hydro import get_hydro
    return cache, get_hydro(load_device(DEVICE), cache_dir=cache)


def _recorded_run(tmp_path, hydro_cache, run_id, *overrides):
    bag_dir = tmp_path / run_id
    cfg = twin_config(hydro_cache, "flap_dynamics.duration=5", f"/**.run_id={run_id}", f"recorder.bag={bag_dir}",
                      f"flap_dynamics.summary_path={tmp_path / (run_id + '.json')}", *overrides)
    result = launch.run_processes(cfg, work_dir=tmp_path, env=launch.ros_environment(log_dir=str(tmp_path)),
                                  extra_nodes=("recorder",))
    assert result.summary is not None, {n: result.log_tail(n) for n in result.log_files}
    return result, Bag(bag_dir)


def test_a_stray_sea_state_on_the_domain_is_ignored_and_counted(tmp_path, hydro_cache):
    """An unrelated `ros2 run oswec_ros sea_state` (its own run id, another Hs): the twin keeps its sea,
    its bag holds one spectrum, and the summary says how many foreign messages were ignored."""
    cache, _ = hydro_cache
    stray = subprocess.Popen([sys.executable, "-m", "oswec_ros.nodes.sea_state", "--ros-args",
                              "-p", f"device:={DEVICE}", "-p", "run_id:=stray", "-p", "wave.hs:=3.3",
                              "-p", "wave.n_components:=20"], env=launch.ros_environment(log_dir=str(tmp_path)),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60  # its latched /wave_spectrum is out before the twin starts
        while "run stray" not in stray.stderr.readline():
            assert time.monotonic() < deadline and stray.poll() is None, "the stray sea_state never started"
        # realtime, so that the twin's nodes have discovered the stray (a lockstep run of 5 s can be
        # over in less wall time than DDS discovery takes on a loaded machine)
        result, bag = _recorded_run(tmp_path, hydro_cache, "twin-a", "flap_dynamics.mode=realtime",
                                    "flap_dynamics.realtime_priority=0", "flap_dynamics.duration=12")
    finally:
        stray.send_signal(signal.SIGINT)
        stray.wait(20)
    s = result.summary
    assert s["run"]["hs"] != 3.3 and s["run_id"] == "twin-a" and s["complete"]
    assert s["foreign"].get("/wave_spectrum", 0) >= 1 and "FOREIGN" in launch_summary_text(s)
    assert bag.message_counts()["/wave_spectrum"] == 1
    assert {msg.run_id for _, msg in bag.decoded(["/wave_spectrum", "/sea_state", "/flap_state"])} == {"twin-a"}


def launch_summary_text(s):
    from oswec_ros.run import summary_text
    return summary_text(s)


def test_two_identical_lockstep_runs_give_byte_identical_payloads(tmp_path, hydro_cache):
    """Topic by topic, message by message, the CDR payloads of two runs are equal byte for byte except
    the run_id characters (what identifies a run is no result of it; ids of equal length keep the
    alignment of what follows, so every other byte is compared in place)."""
    _, a = _recorded_run(tmp_path, hydro_cache, "determinism-1")
    _, b = _recorded_run(tmp_path, hydro_cache, "determinism-2")

    def payloads(bag):
        out = {t: [] for t in TOPICS}
        for m in bag.messages():
            data = m.data
            if m.topic != "/clock":
                start, end = run_id_span(data)
                data = data[:start] + data[end:]
            out[m.topic].append(data)
        return out

    pa, pb = payloads(a), payloads(b)
    assert {t: len(v) for t, v in pa.items()} == {t: len(v) for t, v in pb.items()}
    assert len(pa["/flap_state"]) == 51
    for topic in TOPICS:
        assert pa[topic] == pb[topic], topic


def _writer_script(bag_dir, n_messages: int) -> str:
    return f"""
import sys, time
from rclpy.serialization import serialize_message
from std_msgs.msg import Header
from oswec_interfaces.msg import FlapState
from oswec_ros.nodes.convert import to_time
from oswec_ros.record import BagWriter, TopicInfo, stamp_ns
bag = BagWriter({str(bag_dir)!r}, [TopicInfo.for_twin_topic("/flap_state")], {{"dt": "0.1", "duration": "100"}})
for k in range({n_messages}):
    data = serialize_message(FlapState(header=Header(stamp=to_time(0.1 * k)), run_id="r", step=k))
    bag.write("/flap_state", data, log_time=stamp_ns(data), sequence=k + 1)
print("ready", flush=True)
time.sleep(600)
"""


def _start_writer(tmp_path, n_messages):
    bag_dir = tmp_path / "live"
    proc = subprocess.Popen([sys.executable, "-c", _writer_script(bag_dir, n_messages)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "ready"
    return proc, bag_dir


def test_a_recorder_killed_before_its_first_chunk_loses_every_step_and_recovery_says_so(tmp_path):
    proc, bag_dir = _start_writer(tmp_path, 20)  # 20 messages, still in the open chunk
    proc.kill()
    proc.wait()
    report = recover(bag_dir)
    assert report.last_step is None and report.expected_steps == 1000
    assert report.lost_steps == 1001 and report.lost["/flap_state"] == 1001
    assert "LOST: steps 0-1000" in report.text()
    assert Bag(bag_dir).custom_data["oswec_ros.lost_messages"] == "1001"


def test_recover_refuses_a_bag_whose_recorder_is_alive(tmp_path):
    proc, bag_dir = _start_writer(tmp_path, 5)
    try:
        mcap = next(bag_dir.glob("*.mcap"))
        with pytest.raises(BagError, match="still writing"):
            recover(bag_dir)
        assert mcap.exists() and not list(bag_dir.glob("*.unfinished"))
    finally:
        proc.kill()
        proc.wait()
    assert recover(bag_dir).backup.exists()  # once it is dead, recovery goes ahead


def test_a_restarted_publisher_and_its_missing_steps_are_counted_per_topic():
    """A controller restarted by hand: 8 of 1001 commands, the sequence numbers start again at 1."""
    ledger = LossLedger(["/flap_state", "/pto_command"], 0.1, 1000)
    for k in range(1001):
        ledger.note("/flap_state", int(k * 1e8), k + 1)
    for seq, k in enumerate(range(4), start=1):
        ledger.note("/pto_command", int(k * 1e8), seq)
    for seq, k in enumerate(range(996, 1000), start=1):  # the new controller
        ledger.note("/pto_command", int(k * 1e8), seq)
    assert ledger.lost() == {"/flap_state": 0, "/pto_command": 992}
    assert ledger.restarts() == {"/flap_state": 0, "/pto_command": 1}
    meta = ledger.metadata()
    assert meta["oswec_ros.lost_messages"] == "992" and '"/pto_command": 1' in meta["oswec_ros.publisher_restarts"]
    assert "LOST 992 /pto_command" in ledger.text()


finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e308, -1e308, -1.0]))


def test_node_handlers_survive_nan_inf_huge_and_negative_fields_and_count_them(tmp_path, hydro_cache):
    """pto_controller and flap_dynamics (sea_state takes no message), in-process: every message
    handled or counted."""
    import rclpy
    from std_msgs.msg import Header

    from oswec_interfaces.msg import FlapState, WaveSpectrum
    from oswec_ros.nodes.convert import FLAP_STATE, PTO_COMMAND
    from oswec_ros.nodes.flap_dynamics import FlapDynamicsNode
    from oswec_ros.nodes.pto_controller import PtoControllerNode
    from oswec_ros.nodes.sea_state import SeaStateNode
    from oswec_ros.nodes.twin_params import write_params

    params, _ = write_params(twin_config(hydro_cache, "/**.run_id=fuzz"), tmp_path, ())
    rclpy.init(args=["test", "--ros-args", "--params-file", str(params)])
    nodes = []
    try:
        pto, sea, flap = nodes[:] = PtoControllerNode(), SeaStateNode(), FlapDynamicsNode()
        sent = []
        pto.cmd_pub.publish = sent.append

        @settings(max_examples=60, deadline=None)
        @given(st.lists(finite_or_not, min_size=6, max_size=6))
        def flap_states(values):
            pitch, rate, acc, torque, other, _ = values
            msg = FlapState(header=Header(frame_id="hinge"), run_id="fuzz", step=1, pitch=pitch,
                            pitch_rate=rate, pitch_acceleration=acc, torque_pto=torque, torque_total=other)
            before = (len(sent), pto.rejected)
            pto.on_flap_state(FLAP_STATE.encode_message(msg))  # (the node reads its states as bytes)
            assert (len(sent) - before[0]) + (pto.rejected - before[1]) == 1
            assert all(math.isfinite(PTO_COMMAND.decode(c).torque) for c in sent)

        @settings(max_examples=60, deadline=None)
        @given(st.lists(finite_or_not, min_size=1, max_size=4), finite_or_not, finite_or_not)
        def spectra(amplitudes, depth, hs):
            n = len(amplitudes)
            msg = WaveSpectrum(run_id="fuzz", kind="user", frequencies=[0.5] * n, amplitudes=amplitudes,
                               phases=[0.0] * n, hs=hs, tp=8.0, water_depth=depth, ramp_time=0.0)
            before = (flap.gate.invalid.get("/wave_spectrum", 0), pto.gate.invalid.get("/wave_spectrum", 0))
            flap.on_wave(msg)
            pto.on_wave(msg)
            bad = flap.gate.invalid.get("/wave_spectrum", 0) - before[0]
            assert bad == pto.gate.invalid.get("/wave_spectrum", 0) - before[1]
            assert bool(bad) == (not all(math.isfinite(a) and a >= 0 for a in amplitudes)
                                 or not (math.isfinite(depth) and depth > 0) or not math.isfinite(hs))

        flap_states()
        spectra()
        foreign = FlapState(run_id="another", step=1)
        pto.on_flap_state(FLAP_STATE.encode_message(foreign))
        assert pto.gate.foreign == {"/flap_state": 1}
        rejected = pto.rejected
        pto.on_flap_state(FLAP_STATE.encode_message(foreign)[:30])  # truncated: counted, not a crash
        assert pto.rejected == rejected + 1
        flap.on_command(b"\x00\x01\x00\x00junk")  # an unreadable command: counted invalid
        assert flap.gate.invalid["/pto_command"] == 1
    finally:
        for node in nodes:  # also after a failure: a node left alive is a stray controller for later tests
            node.destroy_node()
        rclpy.try_shutdown()


def test_standard_topics_reads_the_step_bytes_and_writes_rclpys_joint_state(tmp_path, hydro_cache):
    """standard_topics reads /flap_state, /pto_command and /sea_state as bytes and writes each step's
    JointState as bytes: what it publishes is rclpy's own message for the state read; unreadable or
    non-finite states are counted, not a crash."""
    import rclpy
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from oswec_interfaces.msg import FlapState, SeaState
    from oswec_ros.nodes.standard_topics import StandardTopicsNode
    from oswec_ros.nodes.twin_params import write_params

    params, _ = write_params(twin_config(hydro_cache, "/**.run_id=bytes"), tmp_path, ())
    rclpy.init(args=["test", "--ros-args", "--params-file", str(params)])
    node = None
    try:
        node = StandardTopicsNode()
        sent = []
        node.joint_pub.publish = sent.append
        on_state = node._on_flap_state(0)
        sea = SeaState(run_id="bytes", step=3, elevation=0.42)
        assert node.on_sea_state(serialize_message(sea), {}) and node.elevation == 0.42
        for step, pitch in ((3, 0.125), (4, -0.25)):
            state = FlapState(header=Header(frame_id="hinge"), run_id="bytes", step=step, pitch=pitch,
                              pitch_rate=2 * pitch, torque_pto=-1.5e5 * pitch)
            state.header.stamp.sec, state.header.stamp.nanosec = step // 10, (step % 10) * 100_000_000
            assert on_state(serialize_message(state), {})
            joints = deserialize_message(sent[-1], JointState)
            assert list(joints.name) == ["hinge"] and joints.header.frame_id == ""
            assert (joints.header.stamp.sec, joints.header.stamp.nanosec) == (0, step * 100_000_000)
            assert (list(joints.position), list(joints.velocity), list(joints.effort)) == \
                ([pitch], [2 * pitch], [-1.5e5 * pitch])
        assert len(sent) == 2
        truncated = serialize_message(state)[:30]
        assert not on_state(truncated, {}) and not on_state(serialize_message(
            FlapState(run_id="bytes", step=5, pitch=math.nan)), {})
        assert node.gate.invalid == {"/flap_state": 2} and node.tracks[0].invalid == 1 and len(sent) == 2
        assert not node.on_sea_state(b"\x00\x01\x00\x00junk", {})
        assert node.gate.invalid["/sea_state"] == 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def test_replay_no_verify_reads_a_damaged_bag_and_says_so(tmp_path):
    from test_faults import _clock_bag, _flip_byte_in_chunk
    from typer.testing import CliRunner

    from oswec_ros.cli import app

    path = _clock_bag(tmp_path / "bag")
    _flip_byte_in_chunk(Bag(path, verify=False))
    runner = CliRunner()
    refused = runner.invoke(app, ["replay", str(path), "--info"])
    assert refused.exit_code == 2 and "--no-verify" in refused.output
    read = runner.invoke(app, ["replay", str(path), "--info", "--no-verify"])
    assert read.exit_code == 0 and "not verifying" in read.output
