"""The Rerun view without ROS: what is logged reads back from the .rrd, the 3-D flap turns by the
pitch about its hinge, the blueprint puts pitch and PTO torque beside the 3-D view, viewers
listen on 127.0.0.1 only."""

import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from oswec_ros import viz
from oswec_ros.config import load_device

DEVICE = Path(__file__).resolve().parents[1] / "tests" / "data" / "coarse_device.yaml"
N = 50


def stamp(t):
    ns = int(round(t * 1e9))
    return SimpleNamespace(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def messages():
    """Duck-typed twin messages, as the bridge (rclpy) or replay (bag decoder) gives them."""
    rng = np.random.default_rng(7)
    for k in range(N):
        t = 0.1 * k
        torques = dict(zip((f"torque_{term}" for term in viz.TERMS), rng.normal(size=len(viz.TERMS))))
        yield "/flap_state", SimpleNamespace(header=SimpleNamespace(stamp=stamp(t)), step=k, pitch=0.3 * np.sin(t),
                                             pitch_rate=0.3 * np.cos(t), **torques)
        yield "/sea_state", SimpleNamespace(header=SimpleNamespace(stamp=stamp(t)), step=k, elevation=np.cos(0.8 * t))
        yield "/power", SimpleNamespace(header=SimpleNamespace(stamp=stamp(t)), step=k, power=k * 10.0, power_mean=k * 5.0)


def columns(store, entity, component):
    table = store.reader(index=viz.TIMELINE, contents=entity).to_arrow_table()
    t = table.column(viz.TIMELINE).to_numpy().astype("timedelta64[ns]").astype(np.int64) * 1e-9
    return t, np.array([v[0] for v in table.column(f"{entity}:{component}").to_pylist()])


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    path = tmp_path_factory.mktemp("viz") / "run.rrd"
    rec = viz.open_recording("test", "save", rrd_path=path)
    viz.log_scene(rec, viz.FlapScene.from_device(load_device(DEVICE)))
    logger = viz.TwinLogger(rec)
    sent = list(messages())
    for i, (topic, msg) in enumerate(sent):
        logger.add(topic, msg)
        if i % 37 == 0:
            logger.flush()  # in several batches, as the bridge sends them
    logger.flush()
    rec.flush()
    rec.disconnect()
    return RrdReader(path).stream().collect(), sent


def test_series_read_back_from_the_rrd(saved):
    store, sent = saved
    flap = [m for topic, m in sent if topic == "/flap_state"]
    t, pitch = columns(store, viz.PITCH, "Scalars:scalars")
    np.testing.assert_allclose(t, 0.1 * np.arange(N), atol=1e-9)
    np.testing.assert_array_equal(pitch, [m.pitch for m in flap])
    np.testing.assert_array_equal(columns(store, viz.PTO_TORQUE, "Scalars:scalars")[1],
                                  [m.torque_pto for m in flap])
    for term in viz.TERMS:
        np.testing.assert_array_equal(columns(store, viz.torque_entity(term), "Scalars:scalars")[1],
                                      [getattr(m, f"torque_{term}") for m in flap])
    np.testing.assert_array_equal(columns(store, viz.POWER, "Scalars:scalars")[1], 10.0 * np.arange(N))
    elevation = columns(store, viz.ELEVATION, "Scalars:scalars")[1]
    np.testing.assert_array_equal(elevation, [m.elevation for topic, m in sent if topic == "/sea_state"])
    water = np.array(store.reader(index=viz.TIMELINE, contents=viz.WATER).to_arrow_table()
                     .column(f"{viz.WATER}:Transform3D:translation").to_pylist())[:, 0]
    np.testing.assert_allclose(water[:, 2], elevation)  # the water line sits at the elevation


def test_the_flap_turns_by_the_pitch_about_its_hinge(saved):
    """Rotating the box's top by the logged quaternion moves it down-wave by height sin(pitch)
    and drops it to height cos(pitch): a rotation about the hinge's y axis, + = top towards +x."""
    from scipy.spatial.transform import Rotation

    store, sent = saved
    scene = viz.FlapScene.from_device(load_device(DEVICE))
    pitch = np.array([m.pitch for topic, m in sent if topic == "/flap_state"])
    q = np.array(store.reader(index=viz.TIMELINE, contents=viz.FLAP).to_arrow_table()
                 .column(f"{viz.FLAP}:Transform3D:quaternion").to_pylist())[:, 0]
    top = Rotation.from_quat(q).apply([0.0, 0.0, scene.height])  # scipy: (x, y, z, w) as rerun
    np.testing.assert_allclose(top[:, 0], scene.height * np.sin(pitch), atol=1e-6)
    np.testing.assert_allclose(top[:, 2], scene.height * np.cos(pitch), atol=1e-6)
    assert scene.height == pytest.approx(2.1 + 10.9 - 2.0)  # freeboard + depth - hinge height
    assert scene.hinge_z == pytest.approx(-8.9)


def test_blueprint_puts_pitch_and_pto_torque_beside_the_3d_view():
    top, bottom = viz.blueprint().root_container.contents
    series, view3d = top.contents
    assert isinstance(top, rrb.Horizontal) and isinstance(view3d, rrb.Spatial3DView)
    assert [str(v.origin) for v in series.contents] == [viz.PITCH, viz.PTO_TORQUE]
    assert {str(v.origin) for v in bottom.contents} == {"/power", viz.ELEVATION, "/torque"}


def test_rerun_targets():
    assert viz.RerunTarget.parse("rerun+http://127.0.0.1:9999/proxy") == viz.RerunTarget(
        "connect", "rerun+http://127.0.0.1:9999/proxy")
    assert viz.RerunTarget.parse("connect").url == "rerun+http://127.0.0.1:9876/proxy"
    with pytest.raises(ValueError, match="expected one of spawn, web, connect, save"):
        viz.RerunTarget.parse("tv")
    with pytest.raises(ValueError, match="needs an .rrd path"):
        viz.open_recording("x", "save")


def listening(port: int) -> set[str]:
    """Local addresses listening on ``port`` (from /proc/net/tcp*)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hexport = local.rsplit(":", 1)
            if state == "0A" and int(hexport, 16) == port:
                found.add(address)
    return found


def test_web_viewer_listens_on_loopback_only(tmp_path):
    viewer = viz.start_viewer("web", log_file=tmp_path / "rerun.log")
    try:
        grpc_port = int(viewer.url.rsplit(":", 1)[1].split("/")[0])
        web_port = int(viewer.web_url.split(":")[2].split("/")[0])
        for port in (grpc_port, web_port):
            assert listening(port) == {"0100007F"}, (port, listening(port))  # 127.0.0.1, nothing else
        rec = viz.open_recording("live", "connect", url=viewer.url)
        logger = viz.TwinLogger(rec)
        for topic, msg in messages():
            logger.add(topic, msg)
        assert logger.flush() == 3 * N
        rec.flush(timeout_sec=10.0)
    finally:
        viewer.stop()
    assert viewer.process.poll() is not None
    with pytest.raises(ProcessLookupError):  # nothing of it is left
        os.killpg(viewer.process.pid, 0)
