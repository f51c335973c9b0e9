"""IEC TS 62600-100 matrices (oswec_ros.aep.matrices): bins, occurrence, statistics, MAEP; no Dask here."""

import math

import numpy as np
import pytest
import xarray as xr

from oswec_ros.aep import matrices as M
import oswec_ros.aep as S
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.waves import irregular_wave

SECONDS_PER_YEAR = 8766.0 * 3600.0


def records(hm0, te, flux):
    hm0, te, flux = (np.asarray(v, float) for v in (hm0, te, flux))
    return M.SeaStateRecords(hm0=hm0, te=te, tp=te / 0.857, energy_flux=flux, depth=8.2, rho=1025.0, g=9.81,
                             site="Nowshahr")


# ------------------------------------------------------------------ bins
def test_bins_cover_the_records_with_the_standard_widths():
    b = M.Bins.covering([0.1, 1.0, 2.49], [3.2, 5.0, 6.99])
    assert b.hm0_edges.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]
    assert b.te_edges.tolist() == [3.0, 4.0, 5.0, 6.0, 7.0]
    assert b.hm0.tolist() == [0.25, 0.75, 1.25, 1.75, 2.25]
    i, j = b.index([1.0, 0.49999, 2.5], [5.0, 3.0, 3.0])
    assert i.tolist() == [2, 0, -1] and j.tolist() == [2, 0, 0]  # [lower, upper): 1.0 opens bin 2
    assert M.Bins.covering([2.0], [5.0]).hm0_edges[-1] == 2.5  # a record on an edge opens a bin above it


@pytest.mark.parametrize("kwargs, match", [({"hm0_width": 0.6}, "Hm0 bin width"),
                                           ({"te_width": 1.5}, "Te bin width"),
                                           ({"te_width": 0.0}, "Te bin width")])
def test_bins_wider_than_the_standard_are_refused(kwargs, match):
    with pytest.raises(M.AepError, match=match):
        M.Bins.covering([1.0], [4.0], **kwargs)


def test_records_must_be_clean():
    with pytest.raises(M.AepError, match="NaN"):
        records([1.0, np.nan], [4.0, 4.0], [1e3, 1e3])
    with pytest.raises(M.AepError, match="depth"):
        M.SeaStateRecords(hm0=np.ones(1), te=np.ones(1), tp=np.ones(1), energy_flux=np.ones(1),
                          depth=math.nan, rho=1025.0, g=9.81)
    with pytest.raises(M.AepError, match="no sea-state records"):
        M.Bins.covering([], [])


# -------------------------------------------------------- hand-checked sample
def test_occurrence_and_flux_matrices_by_hand():
    # bins: Hm0 [0, .5) [.5, 1) [1, 1.5); Te [3, 4) [4, 5) [5, 6)
    rec = records(hm0=[0.2, 0.3, 0.7, 0.7, 1.2, 0.6, 0.2, 0.25],
                  te=[3.1, 3.9, 3.5, 4.2, 5.0, 3.0, 3.5, 3.7],
                  flux=[100.0, 300.0, 1000.0, 2000.0, 8000.0, 1500.0, 200.0, 400.0])
    occ = M.occurrence_matrix(rec, M.Bins.covering(rec.hm0, rec.te))
    expected = np.array([[4, 0, 0], [2, 1, 0], [0, 0, 1]])
    np.testing.assert_array_equal(occ.record_count.values, expected)
    np.testing.assert_allclose(occ.occurrence.values, expected / 8)
    np.testing.assert_allclose(occ.hours_per_year.values, 8766.0 * expected / 8)
    flux = occ.energy_flux.values
    assert flux[0, 0] == pytest.approx((100 + 300 + 200 + 400) / 4)
    assert flux[1, 0] == pytest.approx((1000 + 1500) / 2) and flux[1, 1] == 2000.0 and flux[2, 2] == 8000.0
    assert np.isnan(flux[0, 1]) and np.isnan(flux[2, 0])  # empty bins: NaN, not 0
    assert occ.record_te_mean.values[1, 0] == pytest.approx(3.25)
    assert occ.hm0_lower.values.tolist() == [0.0, 0.5, 1.0] and occ.te_upper.values.tolist() == [4.0, 5.0, 6.0]


def test_seed_statistics_by_hand():
    values = xr.DataArray([[1.0, 2.0, 3.0], [4.0, np.nan, 6.0], [np.nan] * 3, [5.0, np.nan, np.nan]],
                          dims=("bin", "seed"))
    s = M.seed_statistics(values)
    np.testing.assert_allclose(s["mean"].values, [2.0, 5.0, np.nan, 5.0])
    np.testing.assert_allclose(s["std"].values, [1.0, math.sqrt(2.0), np.nan, np.nan])  # sample std, ddof 1
    np.testing.assert_array_equal(s["count"].values, [3, 2, 0, 1])
    np.testing.assert_allclose(s["min"].values, [1.0, 4.0, np.nan, 5.0])
    np.testing.assert_allclose(s["max"].values, [3.0, 6.0, np.nan, 5.0])


def test_maep_and_its_uncertainty_by_hand():
    dims = M.BIN_DIMS
    occ = xr.DataArray([[0.5, 0.0], [0.25, 0.25]], dims=dims)
    flux = xr.DataArray([[1000.0, np.nan], [2000.0, 4000.0]], dims=dims)
    cw = xr.DataArray([[0.1, np.nan], [0.1, 0.1]], dims=dims)
    power = M.mean_power_matrix(cw, flux)
    assert power.attrs["units"] == "W"
    maep = M.annual_energy(occ, power)  # the empty bin is skipped, not a NaN
    assert float(maep) == pytest.approx(SECONDS_PER_YEAR * (0.5 * 100 + 0.25 * 200 + 0.25 * 400))
    std = xr.DataArray([[0.02, np.nan], [0.04, 0.0]], dims=dims)
    count = xr.DataArray([[4, 0], [4, 4]], dims=dims)
    u = M.annual_energy_uncertainty(occ, flux, std, count)
    terms = [0.5 * 1000 * 0.02 / 2, 0.25 * 2000 * 0.04 / 2, 0.0]
    assert float(u) == pytest.approx(SECONDS_PER_YEAR * math.sqrt(sum(t * t for t in terms)))
    single = M.annual_energy_uncertainty(occ, flux, std.where(False), count * 0 + 1)
    assert np.isnan(float(single))  # one run per bin: no spread, no uncertainty (not zero)


def test_an_occupied_bin_without_power_gives_no_maep_not_a_smaller_one():
    dims = ("design", *M.BIN_DIMS)
    occ = xr.DataArray([[0.5, 0.5, 0.0]], dims=M.BIN_DIMS)
    power = xr.DataArray([[[100.0, np.nan, np.nan]], [[100.0, 300.0, np.nan]]], dims=dims)
    maep = M.annual_energy(occ, power)
    assert np.isnan(float(maep[0]))
    assert float(maep[1]) == pytest.approx(SECONDS_PER_YEAR * 200.0)


# ---------------------------------------------------------- run settings
@pytest.mark.parametrize("kwargs, match", [({"seeds": 0}, "seeds"), ({"duration": 100.05}, "multiple of dt"),
                                           ({"duration": 100.0}, "outlast the ramp"),
                                           ({"spectrum": "x"}, "spectrum"), ({"chunk_runs": 0}, "chunk_runs")])
def test_bad_settings(kwargs, match):
    with pytest.raises(M.AepError, match=match):
        S.AepSettings(**kwargs)


def test_design_lists():
    assert S.parse_dampings("opt, 1e7,2.5e6") == [S.OPTIMAL, 1e7, 2.5e6]
    assert S.parse_widths("22,14") == [14.0, 22.0]
    for bad in ("1e7,1e7", "-3", "fast", ""):
        with pytest.raises(M.AepError):
            S.parse_dampings(bad)
    with pytest.raises(M.AepError):
        S.parse_widths("14,x")


def test_frequency_domain_power_of_a_regular_wave():
    """One component: P = c w^2 |X a|^2 / (2 |i w (Z_i + c)|^2), the closed form of a damped oscillator."""
    from oswec_ros.frequency import intrinsic_impedance, passive_mean_power
    from oswec_ros.waves import regular_wave

    h = analytic_hydro()
    wave, c = regular_wave(2.0, 8.0), 3e7
    w = 2 * np.pi / 8.0
    x = abs(h.excitation_at(w)[()])
    expected = 0.5 * c * (x * 1.0 / abs(intrinsic_impedance(h, w) + c)) ** 2
    assert passive_mean_power(h, wave, c) == pytest.approx(expected, rel=1e-12)


def test_components_above_the_hydro_band_are_dropped_not_the_flux():
    h = analytic_hydro(omega=np.linspace(0.05, 3.0, 300))
    wave = irregular_wave(1.0, 2.5, water_depth=10.9)
    sea = S.within_band(wave, h)
    assert sea.omega.max() <= 3.0 < wave.omega.max()
    np.testing.assert_array_equal(sea.phase, wave.phase[wave.omega <= 3.0])  # same realisation


# ---------------------------------------------------------- port records
def test_port_records_are_the_site_assessments_records():
    """The most energetic point's records pass the same QC as in `oswec site assess`: same count, same J."""
    from oswec_ros.commands.site import DEMO_HINDCAST
    from oswec_ros.site import assess_file

    rec = M.port_records(DEMO_HINDCAST, "nowshahr")
    point = assess_file(DEMO_HINDCAST).points.set_index("point_id").loc[rec.point_id]
    assert rec.site == "Nowshahr" and rec.point_id == "Nowshahr-1" and rec.synthetic
    assert rec.hm0.size == point.n_used and rec.n_dropped == point.n_dropped
    assert rec.depth == pytest.approx(point.depth)
    assert rec.energy_flux.mean() == pytest.approx(point.J, rel=1e-9)
    assert rec.te.mean() == pytest.approx(point.Te, rel=1e-9)
    with pytest.raises(Exception, match="unknown site"):
        M.port_records(DEMO_HINDCAST, "Baku")
