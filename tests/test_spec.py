"""One run spec: its defaults are everyone's, and the twin and `oswec simulate` run the same spec.

The defaults are defined once (oswec_ros.spec), the twin's params file states the same ones, and
the lockstep twin with no option gives `oswec simulate`'s numbers with no option (to 1e-9).
"""

from __future__ import annotations

import json
import math

import numpy as np

import pytest
from typer.testing import CliRunner

from oswec_ros.config import CONFIG_DIR, WaveSpec, read_yaml
from oswec_ros.spec import DEFAULT_DEVICE, DEFAULT_SETTINGS, RADIATION_KINDS, RunSettings, RunSpec

TWIN_CONFIG = CONFIG_DIR / "twin" / "default.yaml"


def test_the_twin_params_file_states_the_specs_defaults():
    params = read_yaml(TWIN_CONFIG)
    shared, wave = params["/**"]["ros__parameters"], params["sea_state"]["ros__parameters"]["wave"]
    assert CONFIG_DIR.parent / shared["device"] == CONFIG_DIR.parent / DEFAULT_DEVICE
    assert shared["dt"] == DEFAULT_SETTINGS.dt
    assert params["flap_dynamics"]["ros__parameters"]["duration"] == DEFAULT_SETTINGS.duration
    assert wave and all(value == getattr(WaveSpec(), name) for name, value in wave.items()), wave


def test_the_nodes_defaults_are_the_specs():
    from oswec_ros.nodes.flap_dynamics import FlapDynamicsNode
    from oswec_ros.nodes.params import DT_PARAM

    duration = next(p for p in FlapDynamicsNode.PARAMS if p.name == "duration")
    assert duration.default == DEFAULT_SETTINGS.duration and DT_PARAM.default == DEFAULT_SETTINGS.dt


def test_radiation_kinds_are_the_dynamics_registry():
    from oswec_ros.dynamics import RADIATION_MODELS

    assert RADIATION_KINDS == tuple(RADIATION_MODELS)


@pytest.mark.parametrize("settings, message", [
    ({"duration": 10.05, "dt": 0.1}, "multiple of dt"),
    ({"duration": math.nan}, "finite"),
    ({"dt": 0.0}, "greater than 0"),
    ({"radiation": "magic"}, "convolution"),
])
def test_bad_settings_are_refused(settings, message):
    with pytest.raises(ValueError, match=message):
        RunSettings(**settings)


def test_unknown_pto_field_is_refused():
    with pytest.raises(ValueError, match="no field dampng"):
        RunSpec(pto={"dampng": 3.0})


def test_limits_none_is_the_devices_zero_is_none():
    spec = RunSpec()
    device = spec.load_device().model_copy(update={"pto": spec.load_device().pto.model_copy(
        update={"torque_limit": 5e5, "stroke_limit": 0.4})})
    assert spec.limits(device).torque_limit == 5e5 and spec.limits(device).stroke_limit == 0.4
    off = RunSpec(torque_limit=0, stroke_limit=0.3).limits(device)
    assert math.isinf(off.torque_limit) and off.stroke_limit == 0.3


def test_twin_overrides_carry_every_field_or_only_the_given():
    from oswec_ros.nodes.launch import TwinConfig

    spec = RunSpec(wave={"hs": 1.5, "tp": 7.0, "seed": 4}, pto={"damping": 2e6}, torque_limit=1e6,
                   settings={"duration": 50.0})
    assert spec.twin_overrides(only_given=True) == [
        "sea_state.wave.hs=1.5", "sea_state.wave.tp=7.0", "sea_state.wave.seed=4", "pto_controller.pto.damping=2000000.0",
        "/**.torque_limit=1000000.0", "flap_dynamics.duration=50.0"]
    data = TwinConfig(TWIN_CONFIG, spec.twin_overrides()).parameters()
    assert WaveSpec(**data["sea_state"]["ros__parameters"]["wave"]) == spec.wave
    assert data["/**"]["ros__parameters"]["stroke_limit"] == -1.0  # the device file's
    with pytest.raises(ValueError, match="settings.drag"):
        RunSpec(settings={"drag": 1e5}).twin_overrides()


@pytest.mark.parametrize("args, message", [
    (["--dt", "0.3", "--duration", "1"], "duration (1.0 s) must be a positive multiple of dt (0.3 s)"),
    (["--hs", "-1"], "--hs must be > 0 [m] (got -1.0)"),
    (["--torque-limit", "-1"], "--torque-limit must be >= 0 [N m]"),
    (["--damping", "-5"], "--damping"),
    (["--controller-param", "k=1"], "--controller-param needs --controller"),
])
def test_options_name_what_was_wrong(args, message):
    from oswec_ros.cli import app

    res = CliRunner().invoke(app, ["simulate", "--no-progress", *args])
    assert res.exit_code == 2, res.output
    assert message in " ".join(res.output.split())


@pytest.mark.ros
def test_the_twin_and_simulate_with_no_option_give_the_same_run(tmp_path):
    """The first thing a user runs: `oswec simulate` and `oswec twin`, both bare (400 s, lockstep)."""
    from oswec_ros.cli import app

    sim_json, twin_json = tmp_path / "simulate.json", tmp_path / "twin.json"
    res = CliRunner().invoke(app, ["simulate", "--no-progress", "--json", str(sim_json)])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(app, ["twin", "--no-record", "--no-standard-topics", "--json", str(twin_json)])
    assert res.exit_code == 0, res.output
    headless, twin = json.loads(sim_json.read_text()), json.loads(twin_json.read_text())
    assert twin["complete"] and twin["steps"] == headless["n_steps"] == DEFAULT_SETTINGS.n_steps
    assert (twin["run"]["seed"], twin["run"]["pto"]) == (headless["seed"], headless["pto"]) == (0, "damper")
    for key in ("mean_power", "energy", "max_abs_pitch", "max_abs_torque_pto", "capture_factor"):
        assert twin["run"][key] == pytest.approx(headless[key], rel=1e-9), key


def test_a_run_says_when_it_left_linear_theory_and_the_stroke():
    """Reactive control of the WEC-Sim flap at T 12 s drives it far past 20 deg: the summary counts
    the steps; the same flap with the study's damper in a small sea stays inside (no note)."""
    from oswec_ros.chain import LINEAR_PITCH, validity_note
    from oswec_ros.model_chain import Chain

    wild = RunSpec(wave={"kind": "regular", "height": 1.5, "period": 12.0}, controller="reactive",
                   settings={"duration": 200.0})
    result = Chain(wild).run()
    s, pitch = result.summary, np.abs(result.dataset.pitch.values[1:])
    assert s.steps_beyond_linear == np.count_nonzero(pitch > LINEAR_PITCH) > 0
    assert s.steps_beyond_stroke == 0 and s.stroke_limit is None
    assert "outside linear theory's range" in validity_note(s.to_dict())
    stopped = Chain(wild.model_copy(update={"controller": None, "stroke_limit": 0.2})).run()  # the study's damper
    pitch = np.abs(stopped.dataset.pitch.values[1:])
    assert stopped.summary.steps_beyond_stroke == np.count_nonzero(pitch > 0.2) > 0
    assert "the end stop acting" in validity_note(stopped.summary.to_dict())
    calm = Chain(RunSpec(wave={"hs": 0.5}, settings={"duration": 200.0})).run().summary
    assert calm.steps_beyond_linear == calm.steps_beyond_stroke == 0 and validity_note(calm.to_dict()) == ""
