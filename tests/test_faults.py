"""The fault suite: one test per defect a fault campaign found (issue 15), each a failure that
must be loud, named and counted instead of silent."""

import os
import re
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
    """The plant computes /sea_state in chunks of steps (waves.SeaAtSteps):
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


# ------------------------------------------------------------------ the launcher (oswec twin)
REPO = Path(__file__).resolve().parents[1]
COARSE = REPO / "tests" / "data" / "coarse_device.yaml"


def _oswec(*args, env=None, timeout=300):
    """``oswec ARGS`` in a subprocess (a launcher of its own); (exit status, output)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "oswec_ros.cli", *map(str, args)], capture_output=True,
                         text=True, timeout=timeout, env=env)
    return out.returncode, out.stdout + out.stderr


def _cli(*args):
    from typer.testing import CliRunner

    from oswec_ros.cli import app

    result = CliRunner().invoke(app, [str(a) for a in args], env={"COLUMNS": "400"})  # no wrapped lines
    return result.exit_code, result.output


def _faulted_summary(n_fallbacks: int) -> dict:
    """A complete run's summary with ``n_fallbacks`` fallback steps (the policy, no ROS)."""
    from oswec_ros.hydro.analytic import analytic_hydro
    from oswec_ros.pto import ImpedanceCommand
    from oswec_ros.stepping import SteppingPolicy
    from oswec_ros.waves import regular_wave

    hydro = analytic_hydro()
    p = SteppingPolicy(hydro, regular_wave(1.0, 8.0, water_depth=hydro.water_depth), 0.1, 10, now=0.0,
                       mode="lockstep", command_timeout=1.0, fallback="zero")
    now, step = 0.0, None
    for k in range(10):
        now += 2.0 if k < n_fallbacks else 0.01
        step = p.on_tick(now, True) if k < n_fallbacks else p.on_command(k, ImpedanceCommand(damping=1e4), now)
    assert step.last
    return p.outcome()[1].as_dict()


def test_a_taken_bag_name_is_refused_and_only_this_runs_summary_is_read(tmp_path):
    from oswec_ros.commands.twin import _run_name
    from oswec_ros.nodes.twin_summary import read_summary

    taken = tmp_path / "bags" / "same"
    taken.mkdir(parents=True)
    code, out = _cli("twin", "--bags", tmp_path / "bags", "--name", "same", "--duration", "3")
    assert code == 2 and "exists already" in out
    assert list(taken.iterdir()) == []  # nothing written into the other run's folder
    assert str(os.getpid()) in _run_name(None)  # two launchers in the same second: two names
    (tmp_path / "summary.json").write_text('{"run_id": "theirs", "complete": true}')
    summary, problem = read_summary(tmp_path / "summary.json", "mine")
    assert summary is None and "another run's" in problem


def test_a_domain_another_twin_holds_is_refused_also_from_the_environment(monkeypatch):
    import subprocess
    import sys

    from oswec_ros.domain import HOLDER_ENV
    from oswec_ros.nodes.launch import TwinError, ros_environment

    holder = subprocess.Popen([sys.executable, "-c", "from oswec_ros.domain import reserve_domain_id as r; "
                               "print(r(start=60), flush=True); input()"], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        theirs = int(holder.stdout.readline())
        with pytest.raises(TwinError, match=f"ROS_DOMAIN_ID {theirs} .*held by another twin run"):
            ros_environment(theirs)
        monkeypatch.setenv("ROS_DOMAIN_ID", str(theirs))
        with pytest.raises(TwinError, match="from the environment"):
            ros_environment()
    finally:
        holder.communicate("\n", timeout=30)
    # the session's own domain: accepted here, and handed down to a launcher started as a child
    ours = os.environ["ROS_DOMAIN_ID"]
    monkeypatch.setenv("ROS_DOMAIN_ID", ours)
    assert ros_environment()["ROS_DOMAIN_ID"] == ours
    child = [sys.executable, "-c", f"from oswec_ros.domain import hold_domain_id; print(hold_domain_id({ours}))"]
    assert subprocess.run(child, capture_output=True, text=True, timeout=60).stdout.strip() == ours
    refused = subprocess.run(child, capture_output=True, text=True, timeout=60,
                             env={k: v for k, v in os.environ.items() if k != HOLDER_ENV})
    assert refused.returncode != 0 and "held by another twin run" in refused.stderr


@pytest.mark.ros
def test_a_bad_node_parameter_stops_the_twin_within_seconds_and_leaves_no_folder(tmp_path):
    import subprocess
    import sys
    import time

    from oswec_ros.nodes.launch import NodeProcesses, TwinError, _wait_for_run

    t0 = time.monotonic()
    code, out = _cli("twin", "--bags", tmp_path, "--name", "r", "--set", "sea_state.wave.hs=-1")
    assert code == 2 and time.monotonic() - t0 < 10
    assert out.splitlines()[0] == "error: sea_state: parameter 'wave.hs' must be > 0 [m] (got -1.0)"
    assert not (tmp_path / "r").exists()
    # a node that still refuses its start (status 2) stops the run at once
    nodes = NodeProcesses(tmp_path / "p.yaml", dict(os.environ), tmp_path)
    nodes.procs["flap_dynamics"] = subprocess.Popen(["sleep", "60"])
    nodes.logs["sea_state"] = tmp_path / "sea.log"
    nodes.logs["sea_state"].write_text("error: sea_state: parameter 'x' is bad\n")
    nodes.procs["sea_state"] = subprocess.Popen([sys.executable, "-c", "raise SystemExit(2)"])
    try:
        with pytest.raises(TwinError, match="^sea_state: parameter 'x' is bad$"):
            _wait_for_run(nodes)
    finally:
        nodes.stop_all()


@pytest.mark.ros
@pytest.mark.parametrize("override,expect", [
    ("sea_state.wave.hss=1.5", "sea_state has no parameter 'wave.hss'; did you mean wave.hs"),
    ("flap_dynamics.dt=0.05", "'dt' is shared by every node; set it once for all (--set /**.dt=VALUE"),
    ("/**.durration=4", "/** has no parameter 'durration'; did you mean duration"),
])
def test_unknown_set_keys_and_per_node_shared_settings_are_refused(override, expect):
    from oswec_ros.nodes.launch import TwinConfig, TwinError, checked_node_params

    with pytest.raises(TwinError, match=re.escape(expect)):
        checked_node_params(TwinConfig(REPO / "config" / "twin" / "default.yaml", [override]))


def test_a_full_disk_is_said_the_bag_finalised_and_the_summary_written(tmp_path, monkeypatch, capsys):
    """The recorder died of ENOSPC mid-run: the launcher says so, recovers the bag to its last chunk
    in its work folder (no room beside it), writes the summary there and exits 1."""
    import shutil

    from rich.console import Console

    from oswec_ros.commands import twin
    from oswec_ros.nodes.launch import TwinRun

    bag_dir = tmp_path / "run"
    writer = BagWriter(bag_dir, [TopicInfo.for_twin_topic("/clock")], {"run_name": "run"})
    for k in range(200):
        data = serialize_message(Clock(clock=to_time(0.1 * k)))
        writer.write("/clock", data, log_time=stamp_ns(data), publish_time=k)
    writer.flush()  # then the recorder died: no summary section, no metadata.yaml
    (tmp_path / "recorder.log").write_text(f"OSError: [Errno 28] {os.strerror(28)}\n")
    work = tmp_path / "work"
    work.mkdir()
    result = TwinRun(_faulted_summary(0), {"recorder": 1, "flap_dynamics": 0}, work,
                     {"recorder": tmp_path / "recorder.log"})
    monkeypatch.setattr(shutil, "disk_usage", lambda p: shutil._ntuple_diskusage(1, 1, 0))
    cmd = twin.TwinCommand(Console(stderr=True), Path(), "run", bag_dir, None, False, False)
    cmd.work_dir = work
    assert cmd._report(result, None, allow_faults=True) == 1
    err = capsys.readouterr().err
    assert "disk full" in err and "recovered" in err
    assert Bag(bag_dir).finished and Bag(bag_dir).message_counts() == {"/clock": 200}
    assert (bag_dir / "summary.json").exists()
    cmd._clean_up(twin.Stopped())
    assert not work.exists()


def test_a_complete_run_with_faults_exits_3_unless_allowed(tmp_path):
    from rich.console import Console

    from oswec_ros.commands import twin
    from oswec_ros.nodes.launch import TwinRun

    cmd = twin.TwinCommand(Console(stderr=True), Path(), "run", None, None, False, False)
    clean = TwinRun(_faulted_summary(0), {"pto_controller": 0, "flap_dynamics": 0}, tmp_path, {})
    faulted = TwinRun(_faulted_summary(3), {"pto_controller": 0, "flap_dynamics": 0}, tmp_path, {})
    dead_node = TwinRun(_faulted_summary(0), {"pto_controller": -9, "flap_dynamics": 0}, tmp_path, {})
    assert cmd._report(clean, None, allow_faults=False) == 0
    assert cmd._report(faulted, None, allow_faults=False) == twin.EXIT_FAULTS == 3
    assert cmd._report(dead_node, None, allow_faults=False) == 3
    assert cmd._report(faulted, None, allow_faults=True) == 0
    cmd._clean_up(twin.Stopped())


@pytest.mark.parametrize("args,expect", [
    (["--dt", "0"], "--dt must be > 0 [s] (got 0.0)"),
    (["--dt", "nan"], "--dt must be a finite number > 0 [s] (got nan)"),
    (["--duration", "inf"], "--duration must be a finite number > 0 [s] (got inf)"),
    (["--device", "MISSING_STL"], "missing.stl"),
])
def test_bad_times_and_a_missing_mesh_are_one_line_errors(tmp_path, args, expect):
    device = tmp_path / "device.yaml"
    device.write_text(COARSE.read_text() + "\n" if "MISSING_STL" not in args else
                      COARSE.read_text().replace("flap: {", "flap: {stl: missing.stl, "))
    args = [str(device) if a == "MISSING_STL" else a for a in args]
    code, out = _cli("simulate", "--device", device, "--wave", "regular", "--height", "1", "--period", "8",
                     "--no-progress", *args)
    assert code == 2 and expect in out and "Traceback" not in out, out
    if "MISSING_STL" in str(args) or "missing.stl" in expect:
        code, out = _cli("twin", "--no-record", "--device", device)
        assert code == 2 and "missing.stl" in out and "Traceback" not in out, out


def test_a_run_name_with_a_path_is_refused(tmp_path):
    for name in ("../../x", "a/b", "..", "."):
        code, out = _cli("twin", "--bags", tmp_path / "bags", "--name", name)
        assert code == 2 and "a plain name" in out
    assert list(tmp_path.iterdir()) == []


def _children(pid: int) -> list[int]:
    return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]


@pytest.mark.ros
def test_sigterm_stops_the_twin_and_its_web_viewer(tmp_path):
    """SIGTERM (SIGHUP alike) to `oswec twin --rerun web` serving its viewer after the run: the
    viewer ends with it, as with Ctrl-C."""
    import signal
    import subprocess
    import sys

    from oswec_ros.nodes.launch import ros_environment

    proc = subprocess.Popen([sys.executable, "-m", "oswec_ros.cli", "twin", "--no-record", "--rerun", "web",
                             "--duration", "3", "--device", COARSE],
                            env=ros_environment(log_dir=str(tmp_path)), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    before = []
    for line in proc.stdout:
        before.append(line)
        if line.startswith("serving the Rerun web viewer"):
            break
    viewers = [c for c in _children(proc.pid) if Path(f"/proc/{c}/comm").read_text().strip() == "rerun"]
    assert len(viewers) == 1
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, "".join(before) + out  # the run was complete
    assert not Path(f"/proc/{viewers[0]}").exists()


@pytest.mark.parametrize("status", [0, 3])
def test_a_teardown_that_hangs_holding_the_gil_ends_with_the_nodes_own_status(tmp_path, status):
    """rclpy's teardown once deadlocked in destroy_node holding the GIL (1 of 60 short runs), so the
    Python-thread watchdog could not run and the launcher SIGKILLed a node whose run was complete:
    a fault. faulthandler's watchdog needs no GIL: the process ends after TEARDOWN_GRACE with its
    stacks in the log, and the launcher reads the node's own status from the line before."""
    import subprocess
    import sys

    from oswec_ros.nodes.base import teardown_status

    code = ("import ctypes\nfrom oswec_ros.nodes import base\nbase.TEARDOWN_GRACE = 1.0\n"
            "class Stuck:\n    def destroy_node(self):  # a C call that keeps the GIL, as the deadlock did\n"
            "        ctypes.PyDLL(None).sleep(30)\n"
            f"base._exit_after_teardown('stuck', {status}, None, Stuck())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=20)
    log = out.stdout + out.stderr
    assert out.returncode == 1 and "destroy_node" in log, log  # where it hung
    assert teardown_status(out.returncode, log) == (status, True)


def test_teardown_status_is_the_exit_status_unless_the_watchdog_ended_the_process():
    from oswec_ros.nodes.base import TEARDOWN_MARK, teardown_status

    finished = f"[INFO] x: {TEARDOWN_MARK} 1\n"
    assert teardown_status(1, "Traceback ...\n") == (1, False)  # failed before it finished
    assert teardown_status(1, finished) == (1, False)  # finished with status 1, teardown fine
    assert teardown_status(-9, finished + "Timeout (0:00:03)!\n") == (-9, False)  # killed: not the watchdog
    assert teardown_status(0, finished) == (0, False)


def test_a_node_that_hangs_after_sigint_leaves_its_threads_stacks_in_its_log(tmp_path, monkeypatch):
    """stop_all: a node still running after the grace gets SIGUSR1 (faulthandler, registered by every
    node: each thread's stack into its log, to see where it hung), then SIGKILL."""
    import subprocess
    import sys
    import time

    from oswec_ros.nodes import launch

    monkeypatch.setattr(launch, "STOP_GRACE", 1.0)
    nodes = launch.NodeProcesses(tmp_path / "params.yaml", dict(os.environ), tmp_path)
    log = tmp_path / "stuck.log"
    code = ("import faulthandler, signal, sys, time; faulthandler.register(signal.SIGUSR1, all_threads=True); "
            "signal.signal(signal.SIGINT, signal.SIG_IGN); print('ready', flush=True)\n"
            "def stuck_in_teardown():\n    time.sleep(60)\nstuck_in_teardown()")
    nodes.logs["stuck"] = log
    nodes.procs["stuck"] = subprocess.Popen([sys.executable, "-c", code], stdout=open(log, "a"),
                                            stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 20
    while "ready" not in log.read_text() and time.monotonic() < deadline:
        time.sleep(0.05)
    nodes.stop_all()
    assert nodes.procs["stuck"].returncode == -9
    assert "stuck_in_teardown" in log.read_text()  # where it hung
