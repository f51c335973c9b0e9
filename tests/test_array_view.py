"""The viewers of an array run: the Rerun view (live bridge and replay) draws every flap at its
centre and logs each flap's series under /flap_N; standard_topics' /joint_states carry one joint
per flap (flap_N_hinge) with that flap's pitch, its /markers each flap at its centre, its
/diagnostics one status per flap. One lockstep twin of two coarse flaps (tests/data/coarse_pair.yaml)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from oswec_ros import viz
from oswec_ros.array.layout import load_array
from oswec_ros.record import Bag

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[1]
PAIR = REPO / "tests" / "data" / "coarse_pair.yaml"
STEPS = 200  # 20 s at 0.1 s
FLAPS = (1, 2)


def oswec(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "oswec_ros.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=600)


@pytest.fixture(scope="module")
def pair():
    return load_array(PAIR)


@pytest.fixture(scope="module")
def hydro_cache(tmp_path_factory, pair):
    """The pair's multi-body database, built (seconds) before the twin starts: in the shared cache
    when there is one, else in this module's own."""
    from oswec_ros.hydro import get_array_hydro
    cache = Path(os.environ.get("OSWEC_HYDRO_CACHE") or tmp_path_factory.mktemp("hydro"))
    get_array_hydro(pair, cache_dir=cache)
    return cache


@pytest.fixture(scope="module")
def array_run(tmp_path_factory, hydro_cache):
    """`oswec twin --array coarse_pair.yaml --rerun save`, lockstep, recorded with the standard topics."""
    bags = tmp_path_factory.mktemp("array_view") / "bags"
    result = oswec("twin", "--array", PAIR, "--duration", STEPS * 0.1, "--name", "pair", "--bags", bags,
                   "--rerun", "save", "--set", f"/**.hydro_cache={hydro_cache}",
                   "--set", "sea_state.wave.n_components=50", "--allow-faults")
    assert result.returncode == 0, result.stdout + result.stderr
    bag = Bag(bags / "pair")
    assert json.loads((bags / "pair" / "summary.json").read_text())["complete"]
    return bag


def flap_states(bag: Bag, flap: int) -> list:
    return [msg for _, msg in bag.decoded([f"/flap_{flap}/flap_state"])]


def stamp_of(msg) -> tuple[int, int]:
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def series(store, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time [s], values) of a scalar series read back from an .rrd."""
    table = store.reader(index=viz.TIMELINE, contents=entity).to_arrow_table()
    t = table.column(viz.TIMELINE).to_numpy().astype("timedelta64[ns]").astype(np.int64) * 1e-9
    return t, np.array([v[0] for v in table.column(f"{entity}:Scalars:scalars").to_pylist()])


def static(store, entity: str, component: str) -> np.ndarray:
    """The instances of a static component (logged once, on no timeline)."""
    return np.array(store.reader(index=None, contents=entity).to_arrow_table()
                    .column(f"{entity}:{component}").to_pylist()[0])


def entities(store) -> set[str]:
    return {str(c.entity_path) for c in store.schema().component_columns()}


def check_rrd_shows_both_flaps(rrd: Path, bag: Bag, pair) -> None:
    """Each flap's pitch, PTO torque and power series equal its own topics in the bag; its 3-D flap
    turns about a hinge at its centre; nothing is logged under the single flap's entities."""
    from rerun.chunk import RrdReader

    store = RrdReader(rrd).stream().collect()
    logged = entities(store)
    assert viz.PITCH not in logged and viz.FLAP not in logged  # no single flap beside the two
    scene = viz.FlapScene.from_array(pair)
    for flap, (x, y) in zip(FLAPS, pair.positions):
        states = flap_states(bag, flap)
        t, pitch = series(store, f"/flap_{flap}/pitch")
        np.testing.assert_allclose(t, [s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec for s in states],
                                   atol=1e-9)
        np.testing.assert_array_equal(pitch, [s.pitch for s in states])
        np.testing.assert_array_equal(series(store, f"/flap_{flap}/pto/torque")[1], [s.torque_pto for s in states])
        np.testing.assert_array_equal(series(store, f"/flap_{flap}/torque/excitation")[1],
                                      [s.torque_excitation for s in states])
        power = [msg.power for _, msg in bag.decoded([f"/flap_{flap}/power"])]
        np.testing.assert_array_equal(series(store, f"/flap_{flap}/power/absorbed")[1], power)
        hinge = static(store, f"/world/flap_{flap}/hinge", "Transform3D:translation")[0]
        np.testing.assert_allclose(hinge, [x, y, scene.hinge_z], rtol=1e-6)  # (float32)
        base = static(store, f"/world/flap_{flap}/base", "Boxes3D:centers")[0]
        np.testing.assert_allclose(base[:2], [x, y])
        turns = store.reader(index=viz.TIMELINE, contents=f"/world/flap_{flap}/hinge/flap").to_arrow_table()
        assert turns.num_rows == len(states)


def test_the_two_flaps_differ_so_that_a_swap_would_show(array_run):
    """The row is symmetric, but the BEM mesh is not exactly: the flaps' pitches differ in the last
    digits, so every equality below tells flap 1 from flap 2."""
    one, two = ([s.pitch for s in flap_states(array_run, f)] for f in FLAPS)
    assert len(one) == len(two) == STEPS + 1
    assert np.max(np.abs(one)) > 0 and sum(a != b for a, b in zip(one, two)) > STEPS // 2


def test_the_bridge_logs_each_flap_under_its_own_entities(array_run, pair):
    check_rrd_shows_both_flaps(array_run.mcap_path.parent / "pair.rrd", array_run, pair)


def test_joint_states_carry_every_flaps_pitch_step_by_step(array_run):
    joints = [msg for _, msg in array_run.decoded(["/joint_states"])]
    one, two = (flap_states(array_run, f) for f in FLAPS)
    assert len(joints) == len(one) == STEPS + 1
    for joint, a, b in zip(joints, one, two):
        assert list(joint.name) == ["flap_1_hinge", "flap_2_hinge"]
        assert stamp_of(joint) == stamp_of(a) == stamp_of(b)
        assert list(joint.position) == [a.pitch, b.pitch]
        assert list(joint.velocity) == [a.pitch_rate, b.pitch_rate]
        assert list(joint.effort) == [a.torque_pto, b.torque_pto]


def test_markers_draw_each_flap_at_its_centre_and_diagnostics_each_flap(array_run, pair):
    """Every /markers turns each flap about its own hinge by its own pitch of that step."""
    scene = viz.FlapScene.from_array(pair)
    markers = [msg for _, msg in array_run.decoded(["/markers"])]
    assert len(markers) == STEPS // 5 + 1  # every 0.5 s of simulation time
    for flap, (x, y) in zip(FLAPS, pair.positions):
        pitch = {stamp_of(s): s.pitch for s in flap_states(array_run, flap)}
        for array in markers:
            drawn = {m.ns: m for m in array.markers}
            assert set(drawn) == {"flap_1", "flap_2", "flap_1_base", "flap_2_base", "seabed", "water_line"}
            box, base = drawn[f"flap_{flap}"].pose, drawn[f"flap_{flap}_base"].pose.position
            p = pitch[stamp_of(drawn[f"flap_{flap}"])]
            assert (box.position.x, box.position.y) == pytest.approx((x + 0.5 * scene.height * np.sin(p), y), abs=1e-12)
            assert box.orientation.y == pytest.approx(np.sin(p / 2), abs=1e-15)
            assert (base.x, base.y) == pytest.approx((x, y))
    seabed = {m.ns: m for m in markers[0].markers}["seabed"].scale
    assert seabed.y / 2 > np.max(np.abs(pair.positions[:, 1])) + scene.width / 2  # under every flap
    last = [msg for _, msg in array_run.decoded(["/diagnostics"])][-1]
    status = {s.name: {kv.key: kv.value for kv in s.values} for s in last.status}
    assert set(status) == {"oswec_ros: twin run", "oswec_ros: flap_1", "oswec_ros: flap_2"}
    assert status["oswec_ros: twin run"]["steps"] == str(STEPS + 1)
    for flap in FLAPS:
        assert status[f"oswec_ros: flap_{flap}"]["steps"] == str(STEPS + 1)
        assert status[f"oswec_ros: flap_{flap}"]["invalid flap states"] == "0"


def test_replay_of_the_array_bag_shows_both_flaps(array_run, pair, tmp_path):
    rrd = tmp_path / "replay.rrd"
    result = oswec("replay", array_run.path, "--fast", "--rerun", "save", "--rrd", rrd)
    assert result.returncode == 0, result.stdout + result.stderr
    check_rrd_shows_both_flaps(rrd, array_run, pair)
    # the standard topics carry no run id: replayed, not skipped as another run's
    out = result.stdout + result.stderr
    assert "another run" not in out and "/joint_states" in out, out


def test_array_entities_and_blueprint(pair):
    """Flap N's entities are the single flap's under /flap_N; the single flap's stay as they were;
    the array's blueprint overlays every flap's pitch and gives each its torque tab."""
    assert viz.flap_entity(viz.PITCH, None) == "/flap/pitch"
    assert viz.flap_entity(viz.PITCH, 2) == "/flap_2/pitch"
    assert viz.flap_entity(viz.PTO_TORQUE, 2) == "/flap_2/pto/torque"
    assert viz.flap_entity(viz.FLAP, 2) == "/world/flap_2/hinge/flap"
    assert viz.torque_entity("drag", 1) == "/flap_1/torque/drag"
    assert viz.flap_of("/flap_12/power") == 12 and viz.flap_of("/power") is None and viz.flap_of("/sea_state") is None
    assert viz.logs("/flap_2/flap_state") and not viz.logs("/flap_2/pto_command")
    top, bottom = viz.blueprint(viz.FlapScene.from_array(pair)).root_container.contents
    pitch, torque = top.contents[0].contents
    assert pitch.contents == ["/flap_1/pitch", "/flap_2/pitch"]
    assert torque.contents == ["/flap_1/pto/torque", "/flap_2/pto/torque"]
    tabs = bottom.contents[2]
    assert [str(v.origin) for v in tabs.contents] == ["/flap_1/torque", "/flap_2/torque"]
