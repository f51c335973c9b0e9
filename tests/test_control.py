"""The controller API, the built-in controllers and the scorecard (issue 16, headless core)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from oswec_ros.chain import simulate
from oswec_ros.control import ControllerError, ControllerPto, Limits, load_controller, plant_description
from oswec_ros.control.limits import unconstrained_limit
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.waves import irregular_wave, regular_wave

ROOT = Path(__file__).resolve().parents[1]
DT = 0.1


def _run(hydro, wave, spec, params=None, limits=None, duration=300.0):
    pto = ControllerPto(load_controller(spec, params), plant_description(hydro, DT, limits=limits, sea_state=wave))
    return simulate(hydro, wave, pto, duration, DT, limits=limits, water_depth=hydro.water_depth), pto


def test_reactive_reaches_the_unconstrained_limit_in_regular_waves():
    hydro = analytic_hydro()
    wave = regular_wave(1.0, 8.0, water_depth=hydro.water_depth)
    result, _ = _run(hydro, wave, "reactive")
    assert result.summary.power.mean_power >= 0.98 * unconstrained_limit(hydro, wave)


def test_mpc_beats_optimal_passive_under_a_torque_limit_in_irregular_seas():
    hydro = analytic_hydro()
    wave = irregular_wave(1.5, 8.0, spectrum="jonswap", seed=1, n_components=200,
                          water_depth=hydro.water_depth, ramp_time=50.0)
    limits = Limits(torque_limit=1.0e6)
    passive, _ = _run(hydro, wave, "optimal_passive", limits=limits)
    mpc, pto = _run(hydro, wave, "mpc", limits=limits)
    gain = mpc.summary.power.mean_power / passive.summary.power.mean_power - 1.0
    print(f"MPC over optimal passive under a 1 MN m torque limit: {100 * gain:+.2f} %")  # measured: +2.3 %
    assert gain > 0.0
    assert mpc.summary.max_abs_torque_pto <= 1.0e6 * (1 + 1e-9)
    assert np.mean(pto.step_times) < 0.020


def test_latching_beats_the_passive_damper_in_long_period_regular_waves():
    hydro = analytic_hydro(stiffness=40.0e6)  # natural period 3.9 s
    wave = regular_wave(1.0, 14.0, water_depth=hydro.water_depth, ramp_time=50.0)
    damper, _ = _run(hydro, wave, "passive_damper", {"damping": 5.0e6})
    latched, _ = _run(hydro, wave, "latching", {"damping": 5.0e6})
    assert latched.summary.power.mean_power > 2.0 * damper.summary.power.mean_power  # measured: 3.4 x


def test_loader_errors_name_the_culprit(tmp_path):
    with pytest.raises(ControllerError, match="not found"):
        load_controller(str(tmp_path / "none.py") + ":X")
    (tmp_path / "c.py").write_text("class NotOne:\n    pass\n")
    with pytest.raises(ControllerError, match="no class 'Missing'"):
        load_controller(f"{tmp_path / 'c.py'}:Missing")
    with pytest.raises(ControllerError, match="not a subclass"):
        load_controller(f"{tmp_path / 'c.py'}:NotOne")
    with pytest.raises(ControllerError, match="bogus"):
        load_controller("passive_damper", {"bogus": 1})


def _docs_example() -> str:
    text = (ROOT / "docs" / "control.md").read_text()
    return re.search(r"```python\n(from oswec_ros.control import Controller.*?)```", text, re.S).group(1)


def test_a_controller_written_from_the_docs_runs_through_oswec_simulate(tmp_path):
    (tmp_path / "mine.py").write_text(_docs_example())
    cmd = [sys.executable, "-m", "oswec_ros.cli", "simulate", "--device", str(ROOT / "config/devices/wecsim_oswec.yaml"),
           "--wave", "regular", "--height", "1", "--period", "8", "--duration", "60", "--no-progress",
           "--controller", f"{tmp_path / 'mine.py'}:MyController", "--controller-param", "damping=2e7",
           "--json", str(tmp_path / "s.json")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["pto"] == "my_controller" and summary["pto_gains"]["damping"] == 2e7
    assert summary["mean_power"] > 0


def test_scorecard_ranks_the_builtins_as_physics_says(tmp_path):
    from oswec_ros.commands.score import run
    seas = ROOT / "config/score/ci.yaml"
    free = tmp_path / "free.yaml"
    free.write_text("device: config/devices/wecsim_oswec.yaml\n")
    # 0.35 rad with 2 MN m cannot be held in the CI irregular sea (the MPC reaches 0.43 rad);
    # 0.45 rad can: the MPC must keep it with its soft constraint
    limits = tmp_path / "limits.yaml"
    limits.write_text("device: config/devices/wecsim_oswec.yaml\ntorque_limit: 2.0e6\nstroke_limit: 0.45\n")
    docs = {}
    for name, lim in (("optimal_passive", free), ("reactive", free), ("mpc", limits)):
        assert run(name, [], seas, lim, None, tmp_path / name, []) == 0
        docs[name] = json.loads((tmp_path / name / "score.json").read_text())
        assert (tmp_path / name / "score.md").is_file() and (tmp_path / name / "ratios.png").is_file()
    ratio = {k: d["mean_ratio_unconstrained"] for k, d in docs.items()}
    assert ratio["optimal_passive"] < ratio["reactive"]
    assert ratio["reactive"] > 0.9
    torque, stroke = 2.0e6, 0.45
    for sea in docs["mpc"]["seas"]:
        assert sea["torque_violations"] == 0 and sea["torque_p95"] <= torque
        assert sea["stroke_violations"] == 0 and sea["pitch_p95"] <= stroke
    # WECCCOMP's criterion needs both limits; EC <= the electrical power, which is <= the absorbed
    assert docs["reactive"]["wecccomp_score"] is None and docs["mpc"]["efficiency"] == 0.7
    for sea in docs["mpc"]["seas"]:
        assert 0 < sea["ec"] <= sea["electrical_power"] <= 0.7 * sea["mean_power"] * 1.01  # (window ends)
    assert docs["mpc"]["wecccomp_score"] == pytest.approx(np.mean([s["ec"] for s in docs["mpc"]["seas"]]))
    assert run(None, [], seas, limits, None, None, [tmp_path / "reactive", tmp_path / "optimal_passive"]) == 0
