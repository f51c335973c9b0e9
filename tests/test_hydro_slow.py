"""Heavy hydro checks (minutes): ``bash scripts/test.sh -m slow tests/test_hydro_slow.py``.

Deselected in CI (``-m "not slow"``); their figures are in docs/hydro.md (from
``python -m oswec_ros.hydro.validate``).
"""

import numpy as np
import pytest

from oswec_ros.config import REPO_ROOT, load_device

DATA = REPO_ROOT.parent / "shared" / "data" / "wecsim_oswec"
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not (DATA / "oswec.1").is_file(), reason=f"reference data folder {DATA} absent"),
]
T8 = 2 * np.pi / 8


def test_the_shipped_databases_are_what_the_bem_computes_now(tmp_path):
    """Every shipped database (oswec_ros/hydro/shipped/, read by get_hydro on a cache miss)
    equals a fresh BEM run of its device file (minutes: one BEM per device)."""
    from oswec_ros.hydro import get_hydro

    for path in sorted((REPO_ROOT / "config" / "devices").glob("*.yaml")):
        device = load_device(path)
        shipped = get_hydro(device, cache_dir=tmp_path / "empty")
        fresh = get_hydro(device, cache_dir=tmp_path / "fresh", force=True)
        assert shipped.meta["source"] == "shipped" and fresh.meta["source"] == "bem"
        for name in ("added_mass", "radiation_damping", "excitation"):
            np.testing.assert_allclose(getattr(fresh, name), getattr(shipped, name), rtol=1e-9,
                                       atol=1e-9 * np.max(np.abs(getattr(shipped, name))), err_msg=path.name)


def test_mesh_convergence():
    """Refining 0.7 -> 0.5 -> 0.35 m changes A, B, |X| by less than 1.5 % of their peaks,
    and each refinement changes them less than the previous one."""
    from oswec_ros.hydro.validate import convergence_errors, mesh_convergence

    rows = convergence_errors(mesh_convergence((0.7, 0.5, 0.35)))
    for k in ("A", "B", "X"):
        assert rows[1][k] < 0.015, rows
        assert rows[1][k] < rows[0][k], rows


def test_wecsim_stl_bem_vs_wamit():
    """WEC-Sim's own flap.stl and base.stl imported (no symmetry, 3921 panels at 1 m): the
    import runs and gives A within 5 % of WAMIT at T = 8 s (measured -3.3 %), A_inf within 3 %
    (-1.5 %), but B only within 15 % (measured -13 %; -2.4 % at 1.2 rad/s). Known gap, not
    understood yet: the STL loses ~2 % of volume in its facets, and the line contact of the
    rounded flap bottom on the base is handled by dropping the base faces under it (a leak).
    The equivalent boxes are within 4 % (test_wamit_band_2000_panels)."""
    from oswec_ros.hydro.bem import run_bem
    from oswec_ros.hydro.wamit import read_wamit_1, to_hinge

    dev = load_device(REPO_ROOT / "config" / "devices" / "wecsim_oswec.yaml")
    dev = dev.model_copy(update={"flap": dev.flap.model_copy(update={"stl": DATA / "flap.stl"}),
                                 "base": dev.base.model_copy(update={"stl": DATA / "base.stl"}),
                                 "hydro": dev.hydro.model_copy(update={"panel_size": 1.0})})
    ds, _, info = run_bem(dev, omega=[T8], wave_directions=[], radiating=("Hinge_pitch",))
    w = read_wamit_1(DATA / "oswec.1")
    sel = dict(radiating_dof="Hinge_pitch", influenced_dof="Hinge_pitch", omega=T8)
    assert float(ds.added_mass.sel(**sel)) == pytest.approx(np.interp(T8, w["omega"], to_hinge(w["A"], 5.0)), rel=0.05)
    assert float(ds.radiation_damping.sel(**sel)) == pytest.approx(np.interp(T8, w["omega"], to_hinge(w["B"], 5.0)),
                                                                   rel=0.15)
    a_inf = float(ds.added_mass.sel(radiating_dof="Hinge_pitch", influenced_dof="Hinge_pitch", omega=np.inf))
    assert a_inf == pytest.approx(to_hinge(w["A_inf"], 5.0), rel=0.03)
