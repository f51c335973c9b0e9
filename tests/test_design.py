"""Flap sizing per port (oswec_ros.design): geometry rule, mass scaling, sweep, device file."""

import json

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from oswec_ros import design as D
from oswec_ros.config import load_device
from oswec_ros.hydro.analytic import analytic_hydro

SEA = D.SeaState(port="Nowshahr", point_id="Nowshahr-1", depth=8.2, hm0=1.0, tp=4.6, te=3.95,
                 flux=3300.0, source="test")


def fake_hydro(device):
    """Closed-form hydro whose radiation grows with the width (fast stand-in for the BEM)."""
    w = device.flap.width / 18.0
    return analytic_hydro(inertia=device.pitch_inertia_hinge, added_mass_inf=17e6 * w**1.5,
                          stiffness=6.44e6 * w, radiation_gain=40e6 * w**1.5,
                          water_depth=device.water_depth, rho=device.hydro.rho, g=device.hydro.g,
                          flap_width=device.flap.width, hinge_z=device.hinge_z)


def fake_period(width, depth=SEA.depth):
    return fake_hydro(D.flap_device("x", depth, width, rho=1025.0, g=9.81)).natural_period


def test_mass_scaling_reproduces_the_wecsim_flap():
    m = D.scaled_mass(width=18.0, height=11.0, thickness=1.8, hinge_z=-8.9)
    assert m.mass == pytest.approx(127000.0)
    assert m.cog_z == pytest.approx(-3.9)
    assert m.pitch_inertia_cog == pytest.approx(1.85e6)


def test_flap_follows_the_study_rule():
    dev = D.flap_device("x", 8.2, 21.0, rho=1025.0, g=9.81)
    assert dev.flap_height == pytest.approx(7.2)  # the study's Nowshahr height at 8.2 m depth
    assert dev.hinge_z == pytest.approx(-6.2) and dev.flap.freeboard == 1.0 and dev.flap.thickness == 1.8
    assert dev.mass.mass == pytest.approx(D.WECSIM_DENSITY * 21.0 * 1.8 * 7.2)
    assert dev.hinge_z < dev.mass.cog_z < dev.flap.freeboard
    # the study's base (Table 4-2), whatever the flap width; the flap starts at its hinge, 0.2 m above it
    assert (dev.base.width, dev.base.length, dev.base.height) == (18.0, 1.8, 1.8) and dev.base.present
    from oswec_ros.hydro.geometry import flap_bottom_z
    assert dev.flap.base_gap == pytest.approx(0.2) and flap_bottom_z(dev) == pytest.approx(dev.hinge_z)
    with pytest.raises(D.DesignError, match="too shallow"):
        D.flap_device("x", 2.5, 18.0, rho=1025.0, g=9.81)


def test_width_power_below_the_optimal_control_bound():
    dev = D.flap_device("x", SEA.depth, 18.0, rho=1025.0, g=9.81)
    hydro = fake_hydro(dev)
    r = D.evaluate_width(hydro, SEA)
    from oswec_ros.waves import irregular_wave
    wave = irregular_wave(SEA.hm0, SEA.tp, n_components=200, water_depth=SEA.depth, ramp_time=0.0)
    x = np.abs(hydro.excitation_at(wave.omega)) * wave.amplitude
    b = np.interp(wave.omega, hydro.omega, hydro.radiation_damping)
    bound = np.sum(x**2 / (8 * b))  # complex-conjugate control, component by component
    assert 0 < r.power < bound
    assert r.capture_factor == pytest.approx(r.capture_width / 18.0)
    # the damping is optimal: 10 % either side absorbs less
    from oswec_ros.frequency import frequency_response
    def power(c):
        return np.sum(0.5 * c * (wave.omega * np.abs(frequency_response(hydro, wave.omega, damping=c))
                                 * wave.amplitude) ** 2)
    assert power(0.9 * r.damping) < r.power and power(1.1 * r.damping) < r.power


def test_capture_factor_criterion_picks_the_best_swept_width():
    design = D.design_for_site("Nowshahr", SEA, widths=[10, 14, 18, 22, 26], hydro_fn=fake_hydro,
                               criterion="capture_factor")
    best = max(design.sweep, key=lambda r: r.capture_factor)
    assert design.device.flap.width == best.width and design.chosen is best
    assert [r.width for r in design.sweep] == [10, 14, 18, 22, 26]
    assert design.device.pto.damping == pytest.approx(best.damping)


def test_natural_period_criterion_hits_the_target(tmp_path):
    sweep = D.design_for_site("Nowshahr", SEA, widths=[10, 30], hydro_fn=fake_hydro).sweep
    target = 0.5 * (sweep[0].natural_period + sweep[1].natural_period)
    design = D.design_for_site("Nowshahr", SEA, widths=[10, 14, 18, 22, 26, 30], hydro_fn=fake_hydro,
                               target_period=target)
    # the final width is re-evaluated: its T_n is within the 0.5 m rounding of the target
    slope = (sweep[1].natural_period - sweep[0].natural_period) / 20.0
    assert design.chosen.natural_period == pytest.approx(target, abs=0.25 * slope + 0.05)
    assert design.device.flap.width % D.WIDTH_STEP == 0
    with pytest.raises(D.DesignError, match="outside the sweep"):
        D.design_for_site("Nowshahr", SEA, widths=[10, 12], hydro_fn=fake_hydro, target_period=100.0)
    with pytest.raises(D.DesignError, match="unknown sizing criterion"):
        D.design_for_site("Nowshahr", SEA, hydro_fn=fake_hydro, criterion="cheapest")


def test_design_device_file(tmp_path):
    design = D.design_for_site("Nowshahr", SEA, hydro_fn=fake_hydro, target_period=fake_period(21.0))
    path = D.write_design(design, tmp_path / "nowshahr.yaml")
    back = load_device(path)
    assert back == design.device
    text = path.read_text()
    assert "Nowshahr-1" in text and "WEC-Sim" in text and "natural_period criterion" in text
    assert back.flap.width == pytest.approx(21.0, abs=D.WIDTH_STEP)


def _summary(tmp_path, **row):
    base = {"port": "Nowshahr", "point_id": "P", "depth": 8.2, "Hm0": 1.0, "Tp": 4.6, "Te": 3.9,
            "J": 3000.0, "note": ""}
    p = tmp_path / "summary.json"
    p.write_text(json.dumps({"meta": {"source": "demo.nc", "synthetic": True}, "ports": [base | row]}))
    return p


def test_read_sea_state_and_errors(tmp_path):
    sea = D.read_sea_state(_summary(tmp_path), "nowshahr")
    assert sea.depth == 8.2 and sea.tp == 4.6 and "SYNTHETIC" in sea.source
    with pytest.raises(D.DesignError, match="no port 'Anzali'"):
        D.read_sea_state(_summary(tmp_path), "Anzali")
    with pytest.raises(D.DesignError, match="no usable point"):
        D.read_sea_state(_summary(tmp_path, note="no points in the box"), "Nowshahr")
    with pytest.raises(D.DesignError, match="not a site assessment"):
        D.read_sea_state(tmp_path / "missing.json", "Nowshahr")
    with pytest.raises(D.DesignError, match="at least two"):
        D.design_for_site("Nowshahr", SEA, widths=[18], hydro_fn=fake_hydro)


def test_cli_design_with_stand_in_hydro(tmp_path, monkeypatch):
    import oswec_ros.hydro
    from oswec_ros.commands import design

    monkeypatch.setattr(oswec_ros.hydro, "get_hydro", lambda device, **kw: fake_hydro(device))
    app = typer.Typer()
    design.register(app)
    app.command("noop")(lambda: None)  # a second command, so `design` stays a named subcommand
    out = tmp_path / "amirabad.yaml"
    result = CliRunner().invoke(app, ["design", "--site", "amirabad", "--assessment",
                                      str(tmp_path / "assess" / "summary.json"), "--widths", "12,18,24",
                                      "--criterion", "capture_factor",
                                      "--out", str(out), "--no-progress"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "SYNTHETIC demo" in result.output and "study" in result.output
    assert load_device(out).water_depth == pytest.approx(8.0)  # the demo's Amirabad design point
    bad = CliRunner().invoke(app, ["design", "--site", "Atlantis"])
    assert bad.exit_code == 2 and "unknown site 'Atlantis'" in bad.output


@pytest.mark.slow
def test_bem_sweep_natural_period_grows_with_width(tmp_path):
    from oswec_ros.hydro import get_hydro

    periods = [get_hydro(D.flap_device(f"w{w}", 8.2, w, rho=1025.0, g=9.81, panel_size=1.0, n_omega=20),
                         cache_dir=tmp_path).natural_period for w in (12.0, 24.0)]
    assert np.all(np.isfinite(periods)) and periods[1] > periods[0]


def test_gap_sensitivity_changes_only_the_gap():
    dev = D.flap_device("x", SEA.depth, 18.0, rho=1025.0, g=9.81)
    seen = []

    def hydro_fn(d):
        seen.append(d)
        return fake_hydro(d)

    rows = D.gap_sensitivity(dev, SEA, gaps=(0.0, 0.2), hydro_fn=hydro_fn)
    assert [r.gap for r in rows] == [0.0, 0.2] and [d.flap.base_gap for d in seen] == [0.0, 0.2]
    assert all(d.model_copy(update={"flap": dev.flap}) == dev for d in seen)
    ref = D.evaluate_width(fake_hydro(dev), SEA)
    assert rows[1].pto_damping == pytest.approx(ref.damping) and rows[1].capture_factor == pytest.approx(ref.capture_factor)
    h = fake_hydro(dev)
    assert rows[1].damping == pytest.approx(np.interp(2 * np.pi / 8, h.omega, h.radiation_damping), rel=1e-2)
