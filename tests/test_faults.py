"""The fault suite: one test per defect a fault campaign found (issue 15), each a failure that
must be loud, named and counted instead of silent."""

import os
from pathlib import Path

import numpy as np

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from oswec_ros.nodes.convert import to_time
from oswec_ros.record import Bag, BagError, BagWriter, TopicInfo, stamp_ns


def _clock_bag(path: Path, n: int = 3000) -> Path:
    """A finished bag of ``n`` /clock messages in several chunks."""
    with BagWriter(path, [TopicInfo.for_twin_topic("/clock")], {"run_name": path.name}) as bag:
        for k in range(n):
            data = serialize_message(Clock(clock=to_time(0.1 * k)))
            bag.write("/clock", data, log_time=stamp_ns(data), publish_time=k)
            if k % 1000 == 999:
                bag.flush()
    return path


def _flip_byte_in_chunk(bag: Bag, which: int = 1) -> None:
    """Damage one byte in the middle of the ``which``-th chunk's payload."""
    index = bag._summary().chunk_indexes[which]
    offset = index.chunk_start_offset + index.chunk_length // 2
    raw = bytearray(bag.mcap_path.read_bytes())
    raw[offset] ^= 0xFF
    bag.mcap_path.write_bytes(bytes(raw))


def test_a_damaged_chunk_in_a_finished_bag_is_refused_with_its_chunk_and_topics(tmp_path):
    path = _clock_bag(tmp_path / "run")
    intact = Bag(path)
    assert intact.message_counts() == {"/clock": 3000}
    assert len(intact._summary().chunk_indexes) >= 3
    _flip_byte_in_chunk(intact)
    with pytest.raises(BagError, match=r"chunk 2 of \d+ .*topics /clock.* is damaged"):
        Bag(path)
    # read anyway, on request: the file opens and says what it holds
    assert Bag(path, verify=False).message_counts() == {"/clock": 3000}


def test_one_absurd_record_is_dropped_and_counted_not_averaged_into_the_point():
    from oswec_ros.config import load_sites
    from oswec_ros.site import assess
    from oswec_ros.site.readers import tidy

    n = 400
    depth = np.full(n, 9.7)
    depth[7] = 1e300  # one corrupt depth among sane records
    chunk = tidy(n, "test", point_id="P", lon=49.46, lat=37.64, hs=np.full(n, 1.0),
                 tp=np.full(n, 5.0), depth=depth)
    point = assess(lambda _: [chunk], load_sites(), outlier_sigma=None).points.iloc[0]
    assert point["depth"] == pytest.approx(9.7)
    assert point["drop_non_physical"] == 1 and point["n_dropped"] == 1


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 1e4, allow_nan=False), min_size=1, max_size=40))
def test_the_sea_at_an_instant_does_not_depend_on_its_batch(times):
    """The sea_state node computes /sea_state in batches of whatever /clock messages came:
    each instant must be bit-for-bit the value computed alone (deterministic bags)."""
    from oswec_ros.waves import irregular_wave

    wave = irregular_wave(2.5, 8.0, seed=1, n_components=300, ramp_time=100.0, water_depth=10.9)
    batch = wave.elevation(times)
    alone = np.array([wave.elevation(t)[0] for t in times])
    assert batch.tobytes() == alone.tobytes()


# ------------------------------------------------------------ hindcast readers
_CSV_LIKE = st.text(alphabet="0123456789.,-eE+ \n#%:TZNaMhstpdeHTimlonat", max_size=400)
_HEADERS = st.sampled_from(["", "time,lon,lat,hs,tp,depth\n", "hs,tp\n", "% Xp Yp Hsig RTpeak Depth\n",
                            "#YY  MM DD hh mm WDIR WSPD GST  WVHT   DPD   APD MWD\n"])


@settings(max_examples=150, deadline=None)
@given(header=_HEADERS, body=_CSV_LIKE, fmt=st.sampled_from(["swan", "ndbc", "csv", None]),
       binary=st.binary(max_size=64))
def test_hindcast_readers_refuse_garbage_with_a_hindcast_error_only(tmp_path_factory, header, body, fmt, binary):
    """Whatever a file holds, a reader yields tidy chunks or raises HindcastError (file named):
    never another exception, never a crash."""
    from oswec_ros.site.readers import HindcastError, read_hindcast

    path = tmp_path_factory.mktemp("hc") / "h.txt"
    path.write_bytes((header + body).encode() + binary)
    try:
        frame = read_hindcast(path, fmt)
    except HindcastError as e:
        assert str(path) in str(e)
        return
    assert {"hs", "h", "tp", "te", "depth"} <= set(frame.columns)


def test_a_binary_file_given_to_site_assess_is_a_one_line_error(tmp_path):
    from typer.testing import CliRunner

    from oswec_ros.cli import app

    path = tmp_path / "noise.bin"
    path.write_bytes(bytes(range(256)) * 20)
    result = CliRunner().invoke(app, ["site", "assess", "--hindcast", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "not a text file" in result.output and "Traceback" not in result.output


@pytest.mark.parametrize("entry", ["../outside.mcap", "/tmp/x.mcap", "sub/run.mcap", ".."])
def test_a_bag_whose_metadata_points_outside_its_folder_is_refused(tmp_path, entry):
    import yaml

    path = _clock_bag(tmp_path / "run", n=10)
    meta_file = path / "metadata.yaml"
    meta = yaml.safe_load(meta_file.read_text())
    meta["rosbag2_bagfile_information"]["relative_file_paths"] = [entry]
    meta_file.write_text(yaml.safe_dump(meta))
    with pytest.raises(BagError, match="not a file name inside the bag folder"):
        Bag(path)


# ------------------------------------------------------------------ DDS
def _udp_addresses(pid: int) -> set[str]:
    """Local IPv4 addresses of the UDP sockets process ``pid`` holds (what `ss -ulpn` shows)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    addresses = set()
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            hex_ip = fields[1].split(":")[0]
            addresses.add(".".join(str(int(hex_ip[i:i + 2], 16)) for i in (6, 4, 2, 0)))
    return addresses


@pytest.mark.ros
def test_dds_binds_only_the_loopback_interface_when_discovery_is_localhost(tmp_path):
    """rmw_fastrtps adds a UDP transport on every interface for LOCALHOST discovery; the
    project's loopback profile (oswec_ros/rosenv.py) keeps every socket on 127.0.0.1."""
    import subprocess
    import sys
    import time

    from oswec_ros.nodes.launch import ros_environment

    env = ros_environment()
    assert env["OSWEC_DDS_LOOPBACK"] == "1"
    node = subprocess.Popen([sys.executable, "-m", "oswec_ros.nodes.sea_state"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 30
        while not (addresses := _udp_addresses(node.pid)) and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(1.0)  # every transport is up
        addresses = _udp_addresses(node.pid)
    finally:
        node.terminate()
        node.wait(timeout=20)
    assert addresses == {"127.0.0.1"}
