"""Heavy hydro checks (minutes): run with ``OSWEC_SLOW=1 pytest -m slow tests/test_hydro_slow.py``.

Skipped in CI; their figures are in docs/hydro.md (from ``python -m oswec_ros.hydro.validate``).
"""

import os

import numpy as np
import pytest

from oswec_ros.config import REPO_ROOT, load_device

DATA = REPO_ROOT.parent / "shared" / "data" / "wecsim_oswec"
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not os.environ.get("OSWEC_SLOW"), reason="heavy BEM check: set OSWEC_SLOW=1 to run"),
    pytest.mark.skipif(not (DATA / "oswec.1").is_file(), reason=f"reference data folder {DATA} absent"),
]
T8 = 2 * np.pi / 8


def test_wamit_band_2000_panels():
    """~2000 panels: hinge pitch A and B within 3 % of WAMIT at T = 8 s, within 4 % of the
    peaks over 0.2-3 rad/s."""
    from oswec_ros.hydro.validate import wamit_comparison

    om = np.unique(np.concatenate([np.linspace(0.2, 3.0, 15), [T8]]))
    r = wamit_comparison(0.5, om)
    i = int(np.argmin(np.abs(om - T8)))
    assert r["A"][i] == pytest.approx(r["A_wamit"][i], rel=0.03)
    assert r["B"][i] == pytest.approx(r["B_wamit"][i], rel=0.03)
    assert r["err_A_band"] < 0.04 and r["err_B_band"] < 0.04


def test_mesh_convergence():
    """Refining 0.7 -> 0.5 -> 0.35 m changes A, B, |X| by less than 1.5 % of their peaks,
    and each refinement changes them less than the previous one."""
    from oswec_ros.hydro.validate import convergence_errors, mesh_convergence

    rows = convergence_errors(mesh_convergence((0.7, 0.5, 0.35)))
    for k in ("A", "B", "X"):
        assert rows[1][k] < 0.015, rows
        assert rows[1][k] < rows[0][k], rows


def test_wecsim_stl_bem_vs_wamit():
    """WEC-Sim's own flap.stl and base.stl imported (no symmetry): A and B at T = 8 s within
    6 % of WAMIT (the STL's facets differ from WAMIT's panels by ~2 % of volume)."""
    from oswec_ros.hydro.bem import run_bem
    from oswec_ros.hydro.wamit import read_wamit_1, to_hinge

    dev = load_device(REPO_ROOT / "config" / "devices" / "wecsim_oswec.yaml")
    dev = dev.model_copy(update={"flap": dev.flap.model_copy(update={"stl": DATA / "flap.stl"}),
                                 "base": dev.base.model_copy(update={"stl": DATA / "base.stl"}),
                                 "hydro": dev.hydro.model_copy(update={"panel_size": 1.0})})
    ds, _, info = run_bem(dev, omega=[T8], wave_directions=[], radiating=("Hinge_pitch",), progress=False)
    w = read_wamit_1(DATA / "oswec.1")
    sel = dict(radiating_dof="Hinge_pitch", influenced_dof="Hinge_pitch", omega=T8)
    assert float(ds.added_mass.sel(**sel)) == pytest.approx(np.interp(T8, w["omega"], to_hinge(w["A"], 5.0)), rel=0.06)
    assert float(ds.radiation_damping.sel(**sel)) == pytest.approx(np.interp(T8, w["omega"], to_hinge(w["B"], 5.0)),
                                                                   rel=0.06)
