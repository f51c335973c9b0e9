"""Bags without a ROS graph: the rosbag2 layout read back by rosbags, schemas, times, sequence
numbers, provenance, and recovery of a file cut anywhere (what a SIGKILL leaves)."""

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from oswec_interfaces.msg import FlapState, PtoCommand
from oswec_ros.nodes.convert import to_time
from oswec_ros.record import Bag, BagError, BagExistsError, BagWriter, TopicInfo, recover, stamp_ns
from oswec_ros.record.reader import scan_records
from oswec_ros.record.schema import SEPARATOR, message_definition

TOPICS = ("/clock", "/flap_state", "/pto_command")
N = 300
RUN = "run-of-the-tests"
DT = 0.1


def states():
    """N steps of clock, flap state and PTO command, serialized as the nodes do."""
    rng = np.random.default_rng(3)
    for k in range(N):
        t = to_time(k * DT)
        pitch, rate = rng.normal(size=2)
        yield "/clock", serialize_message(Clock(clock=t))
        yield "/flap_state", serialize_message(FlapState(header=Header(stamp=t, frame_id="hinge"), run_id=RUN, step=k, pitch=pitch, pitch_rate=rate,
                                                         torque_pto=-12000.0 * rate))
        yield "/pto_command", serialize_message(PtoCommand(header=Header(stamp=t, frame_id="hinge"), run_id=RUN, step=k, control_law="damper",
                                                           damping=12000.0, gain_names=["damping"],
                                                           gain_values=[12000.0]))


def write_bag(path: Path, flush_every: int = 0, **kw) -> list:
    """Write the test bag; flush every ``flush_every`` steps (as the recorder's timer does)."""
    written = []
    with BagWriter(path, [TopicInfo.for_twin_topic(t) for t in TOPICS],
                   {"run_name": path.name, "dt": str(DT), "duration": str(N * DT)}, **kw) as bag:
        for i, (topic, data) in enumerate(states()):
            bag.write(topic, data, log_time=stamp_ns(data), publish_time=1_000 + i)
            written.append((topic, data))
            if flush_every and i % (3 * flush_every) == 3 * flush_every - 1:
                bag.flush()
    return written


def test_rosbags_reads_the_rosbag2_layout(tmp_path):
    written = write_bag(tmp_path / "run1")
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([tmp_path / "run1"], default_typestore=typestore) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == dict.fromkeys(TOPICS, N)
        assert {c.topic: c.msgtype for c in reader.connections}["/flap_state"] == "oswec_interfaces/msg/FlapState"
        got = [(c.topic, bytes(raw), t) for c, t, raw in reader.messages()]
        flap = [reader.deserialize(d, "oswec_interfaces/msg/FlapState") for tp, d, _ in got if tp == "/flap_state"]
    assert sorted(d for _, d, _ in got) == sorted(d for _, d in written)  # the very bytes
    # log time = the message's own stamp, so a step's messages sit together at k dt
    assert [t for tp, _, t in got if tp == "/clock"] == [round(k * DT * 1e9) for k in range(N)]
    assert [m.step for m in flap] == list(range(N))
    assert flap[7].torque_pto == pytest.approx(-12000.0 * flap[7].pitch_rate, rel=1e-15)


def test_schema_is_the_installed_msg_with_its_dependencies():
    text = message_definition("oswec_interfaces/msg/FlapState")
    root, header, time = text.split(SEPARATOR + "\n")  # the dependencies depth first, each once
    assert "float64 torque_pto" in root and "std_msgs/Header header" in root
    assert header.startswith("MSG: std_msgs/Header\n") and "string frame_id" in header
    assert time.startswith("MSG: builtin_interfaces/Time\n") and "uint32 nanosec" in time


def test_sequence_numbers_provenance_and_publish_times(tmp_path):
    write_bag(tmp_path / "run1")
    with open(tmp_path / "run1" / "run1_0.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        seqs = {}
        for _, channel, m in reader.iter_messages(log_time_order=False):
            seqs.setdefault(channel.topic, []).append(m.sequence)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert all(s == list(range(1, N + 1)) for s in seqs.values())
    assert meta["oswec_ros.provenance"]["dt"] == "0.1"
    assert "serialized_metadata" in meta["rosbag2"]
    bag = Bag(tmp_path / "run1")
    assert bag.finished and bag.provenance["run_name"] == "run1"
    assert [m.publish_time for m in bag.messages(["/clock"])][:2] == [1_000, 1_003]


def test_a_bag_is_never_overwritten(tmp_path):
    write_bag(tmp_path / "run1")
    with pytest.raises(BagExistsError, match="holds a bag already"):
        write_bag(tmp_path / "run1")


@pytest.mark.parametrize("cut", [0.37, 0.71, 0.999])
def test_a_file_cut_anywhere_recovers_to_its_complete_chunks(tmp_path, cut):
    """What a SIGKILL leaves: no summary, no footer, maybe half a chunk. Everything of the
    complete chunks comes back, in order, and the loss is reported."""
    path = tmp_path / "run1"
    written = write_bag(path, flush_every=20)   # a chunk every 20 steps
    mcap = path / "run1_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(cut * len(data))])

    bag = Bag(path)
    assert not bag.finished
    with pytest.raises(AnyReaderError, match="magic"):
        AnyReader([path]).open()  # the reason to recover: other readers refuse it
    kept = [m.data for m in bag.messages()]
    assert kept == [d for _, d in written[:len(kept)]]  # a prefix of what was written
    chunks = scan_records(mcap).chunks

    report = recover(path)
    assert report.messages["/flap_state"] == len(kept) // 3
    assert report.chunks == chunks and len(kept) == 3 * 20 * chunks  # whole chunks only
    assert report.expected_steps == N and report.lost_steps == N - report.last_step
    assert f"LOST: steps {report.last_step + 1}-{N}" in report.text()
    with AnyReader([path]) as reader:
        assert sum(c.msgcount for c in reader.connections) == len(kept)
        assert [bytes(raw) for _, _, raw in reader.messages()][-1] in kept
    assert report.backup.stat().st_size == int(cut * len(data))  # the original is kept


def test_recover_refuses_a_finished_bag_and_reader_names_bad_input(tmp_path):
    write_bag(tmp_path / "run1")
    with pytest.raises(BagError, match="finished already"):
        recover(tmp_path / "run1")
    with pytest.raises(BagError, match="metadata.yaml: missing"):
        Bag(tmp_path)
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file")
    with pytest.raises(BagError, match="not an MCAP file"):
        scan_records(tmp_path / "junk.mcap")
