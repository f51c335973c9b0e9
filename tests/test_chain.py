"""The headless chain (simulate -> Dataset + summary) and the `oswec simulate` command."""

import json
import math

import numpy as np
import pytest
import typer
import xarray as xr
from typer.testing import CliRunner

import oswec_ros.hydro as hydro_pkg
from oswec_ros.chain import simulate
from oswec_ros.commands import simulate as simulate_cmd
from oswec_ros.config import CONFIG_DIR
from oswec_ros.dynamics import OUTPUT_FIELDS
from oswec_ros.frequency import frequency_response, intrinsic_impedance
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.control import Limits, controller_pto
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.run import TwinSummary
from oswec_ros.waves import group_velocity, irregular_wave, regular_wave

HYDRO = analytic_hydro()
DEVICE = CONFIG_DIR / "devices" / "wecsim_oswec.yaml"


def test_regular_run_dataset_and_summary():
    c, h, period = 5e6, 2.0, 8.0
    result = simulate(HYDRO, regular_wave(h, period, ramp_time=48.0, water_depth=10.9), ImpedanceCommand(damping=c), 400.0)
    ds, s = result.dataset, result.summary
    assert ds.sizes["time"] == 4001 and float(ds.time[-1]) == pytest.approx(400.0)
    for name in OUTPUT_FIELDS[1:] + ("power_mean", "energy", "capture_factor_step", "elevation"):
        assert "units" in ds[name].attrs, name
    assert ds.pitch.attrs["units"] == "rad" and ds.power.attrs["units"] == "W"
    # the summary's mean power: window after the ramp, vs the frequency-domain value (44 periods)
    w = 2 * math.pi / period
    fd_power = 0.5 * c * w**2 * abs(frequency_response(HYDRO, w, damping=c)[()] * h / 2) ** 2
    assert s.power.window_start == pytest.approx(48.0)
    assert s.power.mean_power == pytest.approx(fd_power, rel=0.01)
    # capture figures from the incident flux in the hydro's depth and density
    flux = 0.5 * HYDRO.rho * HYDRO.g * (h / 2) ** 2 * group_velocity(w, 10.9, HYDRO.g)
    assert s.power.energy_flux == pytest.approx(flux)
    assert s.power.capture_width == pytest.approx(s.power.mean_power / flux)
    assert s.power.capture_factor == pytest.approx(s.power.mean_power / (flux * 18.0))
    np.testing.assert_allclose(ds.capture_factor_step, ds.power / (flux * 18.0))
    # the running mean ends at the whole-run mean; elevation is the wave's
    assert float(ds.power_mean[-1]) == pytest.approx(s.power.energy_total / 400.0)
    np.testing.assert_allclose(ds.elevation, regular_wave(h, period, ramp_time=48.0).elevation(ds.time.values))


def test_optimal_passive_capture_factor_matches_an_optimal_passive_run():
    """The summary's optimal-passive estimate (frequency domain) of a run with the study's tiny damping
    against the time-domain capture factor of an optimal_passive run of the same sea (another code path:
    the Cummins stepping and the power window). The window is the sea's repeat period 2 pi / d_omega
    = 300 s, so the cross terms between components average out of the time-domain mean."""
    wave = irregular_wave(1.0, 6.0, seed=4, n_components=150, omega_min=0.3, omega_max=0.3 + math.pi,
                          ramp_time=40.0, water_depth=10.9)
    study = simulate(HYDRO, wave, controller_pto("damper", {"damping": 12000.0}, HYDRO, 0.1, wave, Limits()),
                     340.0).summary
    best = simulate(HYDRO, wave, controller_pto("optimal_passive", {}, HYDRO, 0.1, wave, Limits()), 340.0).summary
    assert study.power.capture_factor < 0.01 * best.power.capture_factor  # the estimate is needed
    assert study.optimal_passive_capture_factor == pytest.approx(best.power.capture_factor, rel=0.02)
    assert best.optimal_passive_capture_factor == study.optimal_passive_capture_factor  # a property of the sea
    twin = TwinSummary(run=study, mode="lockstep", complete=True, steps=study.n_steps, wall_time=1.0,
                       steps_per_second=1.0, faults={}, fault_examples={})
    assert (f"capture factor {100 * study.power.capture_factor:.4g} % (with its optimal passive damping: "
            f"{100 * study.optimal_passive_capture_factor:.3g} %)") in twin.text()
    assert math.isnan(simulate(HYDRO, None, ImpedanceCommand(damping=12000.0), 10.0).summary.optimal_passive_capture_factor)


def test_netcdf_round_trip(tmp_path):
    wave = irregular_wave(1.5, 6.0, seed=2, water_depth=10.9, ramp_time=20.0, n_components=100)
    result = simulate(HYDRO, wave, controller_pto("damper", {"damping": 3e6}, HYDRO, 0.1, wave, Limits()), 60.0)
    result.to_netcdf(tmp_path / "run.nc")
    back = xr.load_dataset(tmp_path / "run.nc")
    xr.testing.assert_allclose(back, result.dataset)
    assert back.attrs["seed"] == 2 and back.attrs["pto"] == "damper"
    assert back.attrs["capture_factor"] == pytest.approx(result.summary.power.capture_factor)


def test_duration_must_be_a_multiple_of_dt():
    with pytest.raises(ValueError, match="multiple of dt"):
        simulate(HYDRO, regular_wave(1.0, 8.0, water_depth=10.9), ImpedanceCommand(damping=12000.0), 10.05, 0.1)


# ----------------------------------------------------------------- the CLI
@pytest.fixture
def cli(monkeypatch):
    """`oswec simulate` registered on a fresh app, with get_hydro replaced by the analytic database."""
    calls = []

    def fake_get_hydro(device, *, cache_dir=None, force=False, progress=None):
        calls.append(device.name)
        return HYDRO

    monkeypatch.setattr(hydro_pkg, "get_hydro", fake_get_hydro)
    app = typer.Typer()
    simulate_cmd.register(app)
    app.command("noop", hidden=True)(lambda: None)  # keeps `simulate` a subcommand
    return app, calls


def test_cli_regular_writes_netcdf_and_json(cli, tmp_path):
    app, calls = cli
    out, js = tmp_path / "run.nc", tmp_path / "summary.json"
    res = CliRunner().invoke(app, ["simulate", "--device", str(DEVICE), "--wave", "regular", "--height", "2.5",
                                   "--period", "8", "--duration", "200", "--ramp", "50", "--pto", "damper",
                                   "--damping", "12000", "--out", str(out), "--json", str(js), "--no-progress"])
    assert res.exit_code == 0, res.output
    assert calls == ["wecsim_oswec"]
    assert "capture factor" in res.output and "mean power" in res.output
    assert "with its optimal passive damping" in res.output
    summary = json.loads(js.read_text())
    # regular wave: the optimum is |Z_i(w)|, the power |X a|^2 / (4 (B + |Z_i|))
    w = 2 * math.pi / 8.0
    z = intrinsic_impedance(HYDRO, w)
    best = abs(HYDRO.excitation_at(np.array([w]))[0] * 1.25) ** 2 / (4 * (z.real + abs(z)))
    assert summary["optimal_passive_capture_factor"] == pytest.approx(
        best / (summary["energy_flux"] * summary["flap_width"]), rel=1e-6)
    assert summary["device"] == "wecsim_oswec" and summary["pto_gains"] == {"damping": 12000.0}
    assert summary["n_steps"] == 2000 and summary["mean_power"] > 0
    ds = xr.load_dataset(out)
    assert ds.sizes["time"] == 2001 and ds.torque_pto.attrs["units"] == "N m"
    # the study's damper against the frequency-domain power at this tiny damping
    w = 2 * math.pi / 8.0
    fd = 0.5 * 12000 * w**2 * abs(frequency_response(HYDRO, w, damping=12000)[()] * 1.25) ** 2
    assert summary["mean_power"] == pytest.approx(fd, rel=0.02)


def test_cli_irregular_with_optimal_damping(cli, tmp_path):
    app, _ = cli
    js = tmp_path / "s.json"
    res = CliRunner().invoke(app, ["simulate", "-d", str(DEVICE), "--wave", "irregular", "--hs", "1.5", "--tp",
                                   "6", "--spectrum", "jonswap", "--seed", "3", "--duration", "150", "--ramp",
                                   "30", "--pto", "optimal_passive", "--radiation", "state_space", "--json", str(js),
                                   "--no-progress"])
    assert res.exit_code == 0, res.output
    summary = json.loads(js.read_text())
    assert summary["wave_kind"] == "jonswap" and summary["seed"] == 3 and summary["pto"] == "optimal_passive"
    assert 0 < summary["capture_factor"] < 1


@pytest.mark.parametrize("args, message", [
    (["--height", "2", "--period", "8", "--damping", "-5"], "damping"),
    (["--height", "2", "--period", "8", "--dt", "1.0"], "too coarse"),
    (["--height", "-2", "--period", "8"], "--height must be > 0 [m] (got -2.0)"),
    (["--height", "2", "--period", "8", "--torque-limit", "-1"], "--torque-limit must be >= 0 [N m]"),
    (["--height", "2", "--period", "8", "--pto", "magic"], "'magic' is not one of"),
])
def test_cli_bad_input(cli, args, message):
    app, _ = cli
    res = CliRunner().invoke(app, ["simulate", "-d", str(DEVICE), "--no-progress", *args])
    assert res.exit_code == 2
    assert message in " ".join(res.output.split())


def test_cli_bad_device_file(cli, tmp_path):
    app, _ = cli
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nwater_depth: -3\n")
    res = CliRunner().invoke(app, ["simulate", "-d", str(bad), "--height", "1", "--period", "8", "--no-progress"])
    assert res.exit_code == 2 and "water_depth" in res.output


def test_cli_hydro_for_another_depth(cli, tmp_path):
    app, _ = cli
    deeper = tmp_path / "deep.yaml"
    deeper.write_text(DEVICE.read_text().replace("water_depth: 10.9", "water_depth: 20.0"))
    res = CliRunner().invoke(app, ["simulate", "-d", str(deeper), "--height", "1", "--period", "8", "--no-progress"])
    assert res.exit_code == 2 and "water depth 10.9 m" in " ".join(res.output.split())
