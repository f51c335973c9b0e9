"""Recording twin runs: what rosbags reads back is what the nodes published; the summary from the
bag alone equals the live one; provenance; the bridge's .rrd; a SIGKILLed recorder."""

import json
import signal
import subprocess
import time

import numpy as np
import pytest
import xarray as xr
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from test_twin import DEVICE, REPO, twin_config, wait_for_log

from oswec_ros import viz
from oswec_ros.config import WaveSpec, load_device
from oswec_ros.waves import wave_field
from oswec_ros.nodes import launch
from oswec_ros.record import Bag, recover
from oswec_ros.record.summary import bag_summary, compare_runs

pytestmark = pytest.mark.ros
DURATION, DT = 60.0, 0.1
STEPS = int(DURATION / DT)


@pytest.fixture(scope="module")
def hydro_cache(tmp_path_factory):
    """The coarse device's hydro database, in the session's temporary root: the record and
    replay tests build it once (a BEM is ~30 s on a loaded CI machine)."""
    from oswec_ros.hydro import get_hydro
    cache = tmp_path_factory.getbasetemp() / "record-hydro"
    return cache, get_hydro(load_device(DEVICE), cache_dir=cache)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, hydro_cache):
    """One 60 s lockstep run, three node processes plus the recorder and the Rerun bridge (saving)."""
    work = tmp_path_factory.mktemp("recorded")
    bag_dir = work / "bags" / "run1"
    cfg = twin_config(hydro_cache, f"flap_dynamics.duration={DURATION}",
                      f"flap_dynamics.output_path={work / 'live.nc'}",
                      f"flap_dynamics.summary_path={bag_dir / 'summary.json'}", f"recorder.bag={bag_dir}",
                      "recorder.run_name=run1", "rerun_bridge.sink=save",
                      f"rerun_bridge.rrd_path={bag_dir / 'run1.rrd'}")
    result = launch.run_processes(cfg, work_dir=work, env=launch.ros_environment(log_dir=str(work)),
                                  extra_nodes=("recorder", "rerun_bridge"))
    assert result.summary is not None and result.summary["complete"], result.log_tail("flap_dynamics")
    assert result.exit_codes["recorder"] == 0 and result.exit_codes["rerun_bridge"] == 0, \
        (result.log_tail("recorder"), result.log_tail("rerun_bridge"))
    return bag_dir, xr.open_dataset(work / "live.nc"), result, work


def read_with_rosbags(bag_dir):
    """Every message, decoded by rosbags (an independent reader) from the bag's own schemas."""
    topics = {}
    with AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        for conn, _, raw in reader.messages():
            topics.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return counts, topics


def test_rosbags_reads_every_topic_with_the_values_the_nodes_published(recorded, hydro_cache):
    bag_dir, live, _, _ = recorded
    counts, msgs = read_with_rosbags(bag_dir)
    n = STEPS + 1  # states 0..STEPS
    assert counts == {"/clock": n, "/wave_spectrum": 1, "/sea_state": n, "/flap_state": n,
                      "/pto_command": n, "/power": n}
    assert sum(counts.values()) == len([m for ms in msgs.values() for m in ms])

    # /flap_state: every field equals flap_dynamics' own time series, to the bit
    flap = msgs["/flap_state"]
    assert [m.step for m in flap] == list(range(n))
    for field, column in (("pitch", "pitch"), ("pitch_rate", "pitch_rate"), ("torque_pto", "torque_pto"),
                          ("torque_excitation", "torque_excitation"), ("force_total", "force_surge_total")):
        np.testing.assert_array_equal([getattr(m, field) for m in flap], live[column].values[:n], err_msg=field)
    np.testing.assert_allclose([m.clock.sec + m.clock.nanosec * 1e-9 for m in msgs["/clock"]],
                               live["time"].values[:n], rtol=0, atol=1e-12)

    # /wave_spectrum and /sea_state: the sea of the config, rebuilt here by the core
    _, hydro = hydro_cache
    wave = wave_field(WaveSpec(n_components=100), water_depth=hydro.water_depth)
    spectrum = msgs["/wave_spectrum"][0]
    np.testing.assert_array_equal(spectrum.frequencies, wave.omega)
    np.testing.assert_array_equal(spectrum.phases, wave.phase)
    t = np.arange(n) * DT
    np.testing.assert_allclose([m.elevation for m in msgs["/sea_state"]], wave.elevation(t), rtol=0, atol=1e-12)

    # /pto_command answers each state with the damper's torque; /power is -torque_pto * pitch_rate
    np.testing.assert_allclose([m.torque for m in msgs["/pto_command"]], -12000.0 * live["pitch_rate"].values[:n],
                               rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal([m.power for m in msgs["/power"]], live["power"].values[:n])


def test_sequence_numbers_and_flushed_chunks(recorded):
    bag_dir = recorded[0]
    with open(bag_dir / "run1_0.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        seqs = {}
        for _, channel, m in reader.iter_messages(log_time_order=False):
            seqs.setdefault(channel.topic, []).append(m.sequence)
    # the publishers' own sequence numbers, from the first: the recorder missed nothing (and says so)
    assert all(s == list(range(1, len(s) + 1)) for s in seqs.values())
    assert summary.statistics.chunk_count >= 1 and all(c.compression == "zstd" for c in summary.chunk_indexes)
    custom = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    assert {k: custom[k] for k in ("oswec_ros.complete", "oswec_ros.lost_messages", "oswec_ros.lost_by_topic",
                                   "oswec_ros.publisher_restarts", "oswec_ros.foreign_messages")} == {
        "oswec_ros.complete": "true", "oswec_ros.lost_messages": "0", "oswec_ros.lost_by_topic": "{}",
        "oswec_ros.publisher_restarts": "{}", "oswec_ros.foreign_messages": "{}"}
    assert len(custom["oswec_ros.run_id"]) > 0


def test_provenance_names_config_commit_seed_hydro_and_versions(recorded, hydro_cache):
    bag_dir, _, _, work = recorded
    prov = Bag(bag_dir).provenance
    _, hydro = hydro_cache
    assert prov["hydro_hash"] == hydro.meta["hash"] and len(prov["hydro_hash"]) == 64
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    assert prov["git_commit"] == head and prov["git_dirty"] in ("true", "false")
    assert prov["seed"] == "0" and prov["mode"] == "lockstep" and float(prov["duration"]) == DURATION
    assert yaml.safe_load(prov["config"]) == yaml.safe_load((work / "params.yaml").read_text())
    assert "coarse_oswec" in prov["device"]
    versions = json.loads(prov["versions"])
    assert versions["ros-jazzy-rclpy"] == "7.1.6" and versions["mcap"] != "not installed"
    assert float(prov["hydro.flap_width"]) == hydro.flap_width and float(prov["hydro.rho"]) == hydro.rho


def test_summary_from_the_bag_alone_equals_the_live_summary(recorded, hydro_cache):
    from oswec_ros.chain import result_from_rows
    from oswec_ros.dynamics import OUTPUT_FIELDS

    bag_dir, live, result, _ = recorded
    bag = Bag(bag_dir)
    s = bag_summary(bag)
    n = s.steps + 1
    # the same figures as the core on flap_dynamics' own rows over the recorded steps (independent
    # of the bag: its NetCDF time series and the hydro database itself)
    _, hydro = hydro_cache
    wave = wave_field(WaveSpec(n_components=100), water_depth=hydro.water_depth)
    rows = np.column_stack([live["time"].values] + [live[f].values for f in OUTPUT_FIELDS[1:]])[:n]
    ref = result_from_rows(rows, hydro, wave, DT, pto_name="damper",
                           pto_gains={"damping": 12000.0}).summary.to_dict()
    diffs = compare_runs(s.run.to_dict(), ref)
    assert max(diffs.values()) <= 1e-12, diffs
    # ... and the live summary itself
    assert s.complete and s.steps == STEPS and s.faults == {"no_command": 0}
    diffs = compare_runs(s.run.to_dict(), result.summary["run"])
    assert max(diffs.values()) <= 1e-12, diffs
    assert s.mode == "lockstep" and s.wall_time == pytest.approx(result.summary["wall_time"], rel=0.5)


def test_the_bridge_rrd_holds_pitch_and_torque_on_sim_time(recorded):
    from rerun.chunk import RrdReader

    bag_dir, live, _, _ = recorded
    store = RrdReader(bag_dir / "run1.rrd").stream().collect()

    def series(entity):
        table = store.reader(index=viz.TIMELINE, contents=entity).to_arrow_table()
        t = table.column(viz.TIMELINE).to_numpy().astype("timedelta64[ns]").astype(np.int64) * 1e-9
        values = np.array([v[0] for v in table.column(f"{entity}:Scalars:scalars").to_pylist()])
        return t, values

    t, pitch = series(viz.PITCH)
    _, torque = series(viz.PTO_TORQUE)
    n = len(t)
    assert n >= STEPS
    np.testing.assert_allclose(t, live["time"].values[:n], atol=1e-9)
    np.testing.assert_array_equal(pitch, live["pitch"].values[:n])
    np.testing.assert_array_equal(torque, live["torque_pto"].values[:n])


def test_the_3d_flap_top_moves_as_the_dynamics_says(recorded):
    """The box's top, turned by the logged rotation about the hinge, is displaced down-wave by the
    surge_top the simulator computed (from the hydro database's hinge and top heights)."""
    from rerun.chunk import RrdReader
    from scipy.spatial.transform import Rotation

    bag_dir, live, _, _ = recorded
    store = RrdReader(bag_dir / "run1.rrd").stream().collect()
    q = np.array(store.reader(index=viz.TIMELINE, contents=viz.FLAP).to_arrow_table()
                 .column(f"{viz.FLAP}:Transform3D:quaternion").to_pylist())[:, 0]
    height = viz.FlapScene.from_device(load_device(DEVICE)).height
    top = Rotation.from_quat(q).apply([0.0, 0.0, height])
    np.testing.assert_allclose(top[:, 0], live["surge_top"].values[:len(q)], rtol=1e-6, atol=1e-9)


def test_sigkilled_recorder_leaves_a_readable_bag_and_the_loss_is_reported(tmp_path, hydro_cache):
    """Realtime (10 steps/s of wall time), the recorder killed 3 s in: the bag holds the run up to its
    last flush (every 0.5 s), so at most ~1 s of the run before the kill is lost."""
    bag_dir = tmp_path / "bags" / "killed"
    cfg = twin_config(hydro_cache, "flap_dynamics.mode=realtime", "flap_dynamics.duration=6",
                      f"recorder.bag={bag_dir}")
    killed = {}

    def kill_recorder(nodes):
        wait_for_log(nodes, "realtime run")
        start = time.monotonic()
        time.sleep(3.0)
        nodes.procs["recorder"].send_signal(signal.SIGKILL)
        killed["after"] = time.monotonic() - start

    result = launch.run_processes(cfg, work_dir=tmp_path, env=launch.ros_environment(log_dir=str(tmp_path)),
                                  extra_nodes=("recorder",), on_start=kill_recorder)
    assert result.exit_codes["recorder"] == -signal.SIGKILL and result.summary["complete"]

    bag = Bag(bag_dir)
    assert not bag.finished
    steps_at_kill = killed["after"] / DT
    flap = [m.step for _, m in bag.decoded(["/flap_state"])]
    assert flap == list(range(len(flap)))  # a clean prefix of the run
    assert steps_at_kill - 10 - 3 <= flap[-1] <= steps_at_kill + 3  # lost <= ~1 s (+ start-up slack)

    report = recover(bag_dir)
    assert report.last_step == flap[-1] and report.expected_steps == 60
    assert report.lost_steps == 60 - flap[-1] and "LOST" in report.text()
    counts, msgs = read_with_rosbags(bag_dir)  # now every reader opens it
    assert counts["/flap_state"] == len(flap) and counts["/wave_spectrum"] == 1
    assert [m.step for m in msgs["/flap_state"]] == flap
