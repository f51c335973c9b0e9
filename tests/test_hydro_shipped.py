"""The hydro databases shipped for the device files: present for every device, current (the
device file's cache key), read without a BEM run, and the WEC-Sim flap's validated against WAMIT
at its default mesh (issue 14's targets). `tests/test_hydro_slow.py` checks that a fresh BEM run
gives the shipped numbers."""

from pathlib import Path

import pytest

from oswec_ros.config import CONFIG_DIR, REPO_ROOT, load_device
from oswec_ros.hydro import get_hydro
from oswec_ros.hydro.database import SHIPPED_DIR, cache_paths

DEVICES = sorted((CONFIG_DIR / "devices").glob("*.yaml"))
WAMIT = REPO_ROOT.parent / "shared" / "data" / "wecsim_oswec" / "oswec.1"


def test_every_device_file_has_its_current_database_and_nothing_else_is_shipped():
    expected = set()
    for path in DEVICES:
        _, h5, nc = cache_paths(load_device(path), SHIPPED_DIR)
        assert h5.is_file() and nc.is_file(), (
            f"{path.name}: no shipped database for its current settings: run scripts/ship_hydro.py")
        expected |= {h5.name, nc.name}
    assert {p.name for p in SHIPPED_DIR.iterdir()} == expected


@pytest.mark.parametrize("path", DEVICES, ids=[p.stem for p in DEVICES])
def test_a_first_run_reads_the_shipped_database(path, tmp_path):
    h = get_hydro(load_device(path), cache_dir=tmp_path)
    assert h.meta["source"] == "shipped" and Path(h.meta["path"]).parent == SHIPPED_DIR
    assert not any(tmp_path.iterdir())  # nothing computed, nothing copied


@pytest.mark.skipif(not WAMIT.is_file(), reason=f"reference data {WAMIT} absent")
def test_the_shipped_wecsim_flap_meets_the_wamit_targets_at_its_default_mesh(tmp_path):
    """config/devices/wecsim_oswec.yaml as `oswec hydro --device` gives it, vs WAMIT oswec.1
    moved to the hinge: A and B within 3 % of their peaks over 0.2-3 rad/s, within 5 % at
    T = 8 s, A_inf within 3 %. Measured at 0.4 m (2924 panels): A 2.0 %, B 2.9 % of the peaks,
    -1.9 % and -3.4 % at T = 8 s, A_inf -1.4 % (docs/hydro.md)."""
    from oswec_ros.hydro.validate import wamit_comparison

    r = wamit_comparison(get_hydro(load_device(CONFIG_DIR / "devices" / "wecsim_oswec.yaml"),
                                   cache_dir=tmp_path))
    assert r["err_A_band"] < 0.03 and r["err_B_band"] < 0.03
    assert abs(r["err_A_8s"]) < 0.05 and abs(r["err_B_8s"]) < 0.05
    assert abs(r["err_A_inf"]) < 0.03


@pytest.mark.parametrize("path", DEVICES, ids=[p.stem for p in DEVICES])
def test_the_shipped_database_is_derived_by_todays_code(path, tmp_path):
    """What the database derives from its BEM results (impulse responses, natural period) is what
    this code derives now: a change of the interpolant or the IRFs fails here until
    ``scripts/ship_hydro.py --rederive`` rewrites the files."""
    import numpy as np

    from oswec_ros.hydro.adapter import compute_irf

    h = get_hydro(load_device(path), cache_dir=tmp_path)
    now = compute_irf(h)
    # to round-off: another CPU's FFT and BLAS paths differ in the last bits
    np.testing.assert_allclose(now.K, h.irf.K, rtol=1e-9, atol=1e-12 * np.max(np.abs(h.irf.K)))
    fe = h.irf.f_excitation
    np.testing.assert_allclose(now.f_excitation, fe, rtol=1e-9, atol=1e-12 * np.max(np.abs(fe)))
    assert h.meta["natural_period_s"] == h.natural_period
