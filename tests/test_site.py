"""Site assessment: wave power J, QC, statistics, the assess pass, the demo data and the CLI."""

import json

import numpy as np
import pandas as pd
import pytest
import typer
from scipy.integrate import quad
from scipy.optimize import brentq
from typer.testing import CliRunner

from oswec_ros.commands.site import DEMO_HINDCAST
from oswec_ros.config import load_sites
from oswec_ros.site import AssessmentError, assess, assess_file
from oswec_ros.site.energy import energy_flux, energy_flux_deep, energy_flux_spectrum, periods
from oswec_ros.site.qc import REASONS, qc_codes
from oswec_ros.waves import energy_period_factor, jonswap, pierson_moskowitz

RHO, G = 1025.0, 9.81
SITES = load_sites()
ANZALI = (49.46, 37.64)  # inside the Anzali box
DEMO = DEMO_HINDCAST


# ------------------------------------------------------------------ energy flux
def _j_reference(hs, tp, depth, spectrum):
    """rho g int c_g S dw by adaptive quadrature, k from brentq: independent of the table."""
    def cg(w):
        k = brentq(lambda kk: G * kk * np.tanh(kk * depth) - w * w, 1e-12, 1e4, xtol=1e-15)
        return 0.5 * w / k * (1 + (2 * k * depth / np.sinh(2 * k * depth) if k * depth < 300 else 0.0))
    wp = 2 * np.pi / tp
    parts = [(0.05 * wp, wp), (wp, 3 * wp), (3 * wp, 60 * wp)]
    return RHO * G * sum(quad(lambda w: cg(w) * spectrum(w), a, b, limit=200, epsrel=1e-10)[0]
                         for a, b in parts)


@pytest.mark.parametrize("depth,tp", [(0.5, 12.0), (3.0, 8.0), (10.0, 4.0), (10.0, 9.0), (60.0, 6.0)])
@pytest.mark.parametrize("shape", ["pm", "jonswap"])
def test_energy_flux_against_quadrature(depth, tp, shape):
    hs = 1.3
    spec = (lambda w: pierson_moskowitz(w, hs, tp)) if shape == "pm" else (lambda w: jonswap(w, hs, tp))
    if shape == "jonswap":  # J is defined for the record's Hm0: renormalise C(gamma)'s 0.24 %
        wp = 2 * np.pi / tp
        m0 = sum(quad(spec, a, b, limit=200)[0] for a, b in [(0, wp), (wp, np.inf)])
        spec = (lambda f, c=hs**2 / 16 / m0: (lambda w: c * f(w)))(spec)
    j = energy_flux(hs, tp, depth, rho=RHO, g=G, spectrum=shape)
    assert j == pytest.approx(_j_reference(hs, tp, depth, spec), rel=1e-5)


@pytest.mark.parametrize("shape", ["pm", "jonswap"])
def test_energy_flux_deep_water_closed_form(shape):
    hs, tp = np.array([0.5, 1.0, 2.5]), np.array([3.0, 5.0, 8.0])
    te = energy_period_factor(shape) * tp
    deep = energy_flux_deep(hs, te, rho=RHO, g=G)
    np.testing.assert_allclose(energy_flux(hs, tp, np.inf, rho=RHO, g=G, spectrum=shape), deep, rtol=1e-6)
    np.testing.assert_allclose(energy_flux(hs, tp, 5000.0, rho=RHO, g=G, spectrum=shape), deep, rtol=1e-6)
    np.testing.assert_allclose(energy_flux(hs, tp, np.nan, rho=RHO, g=G, spectrum=shape), deep, rtol=1e-6)
    assert deep[1] == pytest.approx(RHO * G**2 * 1.0 * te[1] / (64 * np.pi))


def test_energy_flux_shallow_limit():
    # every component travels at sqrt(g d): J = rho g sqrt(g d) Hs^2 / 16
    tp = 10.0
    depth = 2e-5 * G * tp**2 / (2 * np.pi) ** 2  # mu = wp^2 d / g = 2e-5
    j = energy_flux(1.0, tp, depth, rho=RHO, g=G)
    assert j == pytest.approx(RHO * G * np.sqrt(G * depth) / 16, rel=1e-4)


def test_energy_flux_of_discrete_spectrum_matches_shape_table():
    w = np.linspace(0.05, 30.0, 200001)
    s = pierson_moskowitz(w, 1.1, 5.0)
    assert energy_flux_spectrum(w, s, 9.0, rho=RHO, g=G) == pytest.approx(
        energy_flux(1.1, 5.0, 9.0, rho=RHO, g=G), rel=1e-5)


def test_periods_fill_with_the_shape_factor():
    tp, te = periods(np.array([5.0, np.nan]), np.array([np.nan, 4.0]))
    assert te[0] == pytest.approx(0.857222 * 5.0, rel=1e-6) and tp[1] == pytest.approx(4.0 / 0.857222, rel=1e-6)


# -------------------------------------------------------------------------- QC
def test_qc_codes_each_reason():
    nan = np.nan
    height = np.array([1.0, nan, -0.5, 1.0, 3.0, 6.0, 30.0, 1.0])
    tp = np.array([5.0, 5.0, 5.0, 0.0, 1.5, 9.0, 12.0, nan])
    te = np.full(8, nan)
    depth = np.array([10.0, 10.0, 10.0, 10.0, 10.0, 7.0, 200.0, 10.0])
    codes = qc_codes(height, tp, te, depth, G)
    names = ["ok", *REASONS]
    assert [names[c] for c in codes] == ["ok", "missing", "non_physical", "non_physical", "too_steep",
                                         "depth_limited", "non_physical", "missing"]


def test_steepness_uses_finite_depth_wavelength():
    # Tp 3 s: L = 14.05 m deep, 13.2 m in 3 m of water; H = 1.95 m is between L/7 of each
    lengths = [2 * np.pi / brentq(lambda k: G * k * np.tanh(k * d) - (2 * np.pi / 3) ** 2, 1e-6, 50)
               for d in (1e4, 3.0)]
    h = 0.5 * (lengths[0] + lengths[1]) / 7
    codes = qc_codes(np.array([h, h]), np.array([3.0, 3.0]), np.full(2, np.nan), np.array([np.nan, 3.0]), G)
    assert codes.tolist() == [0, 1 + REASONS.index("too_steep")]


# ----------------------------------------------------------------- statistics
def _frame(n, *, lon=ANZALI[0], lat=ANZALI[1], point="P", **cols):
    from oswec_ros.site.readers import tidy
    return tidy(n, "test", point_id=point, lon=lon, lat=lat, **cols)


def test_hs_from_rayleigh_individual_heights():
    rng = np.random.default_rng(1)
    hrms = 1.2
    h = rng.rayleigh(hrms / np.sqrt(2), 200_000)  # Rayleigh: E[H^2] = Hrms^2
    chunk = _frame(h.size, h=h, tp=6.0, depth=50.0)
    res = assess(lambda _: [chunk], SITES, outlier_sigma=None)
    p = res.points.iloc[0]
    h13 = np.sort(h)[-h.size // 3:].mean()  # H1/3, the classical significant height
    assert p["Hrms"] == pytest.approx(hrms, rel=0.005)
    assert p["Hm0"] == pytest.approx(np.sqrt(2) * p["Hrms"], rel=1e-12)
    assert p["Hm0"] == pytest.approx(h13, rel=0.01)
    assert p["J"] == pytest.approx(energy_flux(p["Hm0"], 6.0, 50.0, rho=RHO, g=G), rel=1e-9)


def test_point_statistics_annual_means_and_best_point():
    time = pd.date_range("2001-01-01", "2003-01-01", freq="6h", inclusive="left").to_numpy()
    n = time.size
    year2 = time >= np.datetime64("2002-01-01")
    a = _frame(n, point="A", time=time, hs=np.where(year2, 2.0, 1.0), tp=5.0, depth=12.0)
    b = _frame(n, point="B", time=time, hs=0.5, te=4.0, depth=12.0)
    res = assess(lambda _: [a, b], SITES, outlier_sigma=None)
    pts = res.points.set_index("point_id")
    assert pts.loc["A", "Hm0"] == pytest.approx(np.where(year2, 2.0, 1.0).mean(), rel=1e-12)
    assert pts.loc["A", "Te"] == pytest.approx(energy_period_factor("pm") * 5.0, rel=1e-12)
    assert pts.loc["B", "Tp"] == pytest.approx(4.0 / energy_period_factor("pm"), rel=1e-12)
    j1, j2 = (energy_flux(h, 5.0, 12.0, rho=RHO, g=G) for h in (1.0, 2.0))
    annual = res.annual.set_index(["point_id", "year"])
    assert annual.loc[("A", 2001), "J"] == pytest.approx(j1, rel=1e-9)
    assert annual.loc[("A", 2002), "J"] == pytest.approx(j2, rel=1e-9)
    assert annual.loc[("A", 2002), "Hm0"] == pytest.approx(2.0)
    summary = res.summary.set_index("port")
    assert summary.loc["Anzali", "point_id"] == "A" and summary.loc["Anzali", "n_points"] == 2
    assert summary.loc["Nowshahr", "note"] == "no points in the box"


def test_bad_records_are_counted_not_used():
    hs = np.array([1.0, np.nan, -1.0, 1.0, 1.0])
    tp = np.array([5.0, 5.0, 5.0, 0.0, -3.0])
    res = assess(lambda _: [_frame(5, hs=hs, tp=tp, depth=10.0)], SITES, outlier_sigma=None)
    p = res.points.iloc[0]
    assert p["n_used"] == 1 and p["drop_missing"] == 1 and p["drop_non_physical"] == 3
    assert p["Hm0"] == 1.0 and np.isfinite(p["J"])


def test_all_dropped_port_is_reported():
    res = assess(lambda _: [_frame(3, hs=np.full(3, np.nan), tp=5.0)], SITES, outlier_sigma=None)
    row = res.summary.set_index("port").loc["Anzali"]
    assert row["note"] == "every record dropped by QC" and np.isnan(row["J"]) and row["drop_missing"] == 3


def test_outliers_flagged_from_point_statistics():
    rng = np.random.default_rng(2)
    hs = np.exp(rng.normal(0.0, 0.4, 5000))
    hs[[100, 2000]] = 14.0  # ln 14 = 2.6 = 6.6 sigma: spikes, still below every physical limit
    tp = np.full(hs.size, 14.0)
    res = assess(lambda _: [_frame(hs.size, hs=hs, tp=tp, depth=100.0)], SITES, outlier_sigma=5.0)
    p = res.points.iloc[0]
    assert p["drop_outlier"] == 2 and p["n_dropped"] == 2
    assert p["Hm0"] == pytest.approx(np.delete(hs, [100, 2000]).mean(), rel=1e-12)


def test_no_record_in_any_box_is_an_error():
    with pytest.raises(AssessmentError, match="none of its 4 records lies in a port box"):
        assess(lambda _: [_frame(4, lon=10.0, lat=10.0, hs=1.0, tp=5.0)], SITES, outlier_sigma=None)
    with pytest.raises(AssessmentError, match="no geographic coordinates"):
        assess(lambda _: [_frame(4, lon=np.nan, lat=np.nan, hs=1.0, tp=5.0)], SITES, outlier_sigma=None)


# ------------------------------------------------------------------- demo data
def test_demo_hindcast_is_synthetic_small_and_reproducible():
    import xarray as xr

    from oswec_ros.site.synthetic import synthetic_hindcast

    assert DEMO.is_file() and DEMO.stat().st_size < 3e6
    with xr.open_dataset(DEMO) as ds:
        assert ds.attrs["synthetic"] == "yes" and "SYNTHETIC" in ds.attrs["title"]
        fresh = synthetic_hindcast(SITES)
        np.testing.assert_allclose(ds["hs"].values, fresh["hs"].values, atol=6e-4)
        np.testing.assert_allclose(ds["tp"].values, fresh["tp"].values, atol=6e-4)


def test_demo_assessment_figures_and_faults():
    res = assess_file(DEMO, sites=SITES)
    s = res.summary.set_index("port")
    assert (s["n_points"] == 3).all() and res.meta["records_outside_boxes"] > 0
    assert s["Hm0"].between(0.7, 1.1).all() and s["Tp"].between(4.0, 6.0).all()
    assert s["J"].between(1000, 6000).all()
    assert s.loc["Anzali", "J"] > s.loc["Amirabad", "J"]  # south-west above south-east
    totals = {r: int(s[f"drop_{r}"].sum()) for r in REASONS}
    assert totals["missing"] >= 4 and totals["non_physical"] >= 6 and totals["too_steep"] >= 2
    assert totals["depth_limited"] >= 2


def test_chunk_size_does_not_change_results():
    small = assess_file(DEMO, sites=SITES, reader_options={"chunk_size": 5000})
    big = assess_file(DEMO, sites=SITES, reader_options={"chunk_size": 10**7})
    cols = ["Hm0", "Te", "Tp", "J", "n_used", "n_dropped"]
    np.testing.assert_allclose(small.points[cols].to_numpy(float), big.points[cols].to_numpy(float), rtol=1e-10)


# ------------------------------------------------------------------------ CLI
@pytest.fixture()
def cli():
    from oswec_ros.commands import site

    app = typer.Typer()
    site.register(app)
    return app


def test_cli_site_assess_demo(cli, tmp_path):
    result = CliRunner().invoke(cli, ["site", "assess", "--out", str(tmp_path), "--no-progress"],
                                env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "SYNTHETIC" in result.output and "Amirabad" in result.output
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert [p["port"] for p in doc["ports"]] == ["Anzali", "Nowshahr", "Amirabad"]
    assert doc["meta"]["synthetic"] is True and doc["units"]["J"] == "W/m"
    points = pd.read_csv(tmp_path / "points.csv")
    assert len(points) == 9 and {"Hm0", "Te", "Tp", "J", "drop_outlier"} <= set(points.columns)


def test_cli_bad_input_exits_1(cli, tmp_path, shared_data):
    swan = shared_data / "mhkit_wave" / "SWANOUT.DAT"
    result = CliRunner().invoke(cli, ["site", "assess", "--hindcast", str(swan), "--out", str(tmp_path),
                                      "--no-progress"])
    assert result.exit_code == 2 and "no geographic coordinates" in result.output
    result = CliRunner().invoke(cli, ["site", "assess", "--hindcast", str(swan), "--format", "grib"])
    assert result.exit_code == 2  # typer rejects the unknown format name


def test_cli_design_help():
    from oswec_ros.cli import app

    result = CliRunner().invoke(app, ["design", "--help"])
    assert result.exit_code == 0 and "--site" in result.output
