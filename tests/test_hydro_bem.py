"""BEM sweep, database files, cache and CLI on coarse meshes (CI: ~1 minute in all).

Physics references: WAMIT's ``oswec.1`` (WEC-Sim), the Haskind relation, the
figures measured for this flap in ``shared/notes/capytaine.md``.
Heavier checks: ``tests/test_hydro_slow.py`` (marked slow) and
``python -m oswec_ros.hydro.validate``.
"""

import os
import time

import h5py
import numpy as np
import pytest

from oswec_ros.config import REPO_ROOT, load_device
from oswec_ros.hydro import HydroFileError, cache_key, get_hydro
from oswec_ros.hydro.bemio import hinge_from_bemio, read_bemio_h5, read_hinge_h5, read_netcdf

DEVICE = REPO_ROOT / "config" / "devices" / "wecsim_oswec.yaml"
DATA = REPO_ROOT.parent / "shared" / "data" / "wecsim_oswec"
needs_data = pytest.mark.skipif(not (DATA / "oswec.1").is_file(),
                                reason=f"reference data folder {DATA} absent (shared/data/wecsim_oswec)")
T8 = 2 * np.pi / 8


def coarse(dev=None, **hydro):
    dev = dev or load_device(DEVICE)
    settings = {"panel_size": 1.2, "n_omega": 15, **hydro}
    return dev.model_copy(update={"hydro": dev.hydro.model_copy(update=settings)})


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    cache = tmp_path_factory.mktemp("hydro_cache")
    dev = coarse()
    h = get_hydro(dev, cache_dir=cache)
    return dev, h, cache


# ------------------------------------------------------------- physics
def test_reference_figures_without_base():
    """Capytaine notes (1920 panels): A 59.2e6, B 11.3e6, |X| 8.84e6 at T = 8 s, A_inf 16.9e6,
    for the 1.8 x 18 x 8.9 m submerged box without base; coarse mesh within 4 %."""
    from oswec_ros.hydro.bem import run_bem

    dev = load_device(DEVICE)
    dev = dev.model_copy(update={"flap": dev.flap.model_copy(update={"freeboard": 1.0}),
                                 "base": dev.base.model_copy(update={"present": False}),
                                 "hydro": dev.hydro.model_copy(update={"panel_size": 1.0})})
    ds, hst, info = run_bem(dev, omega=[T8])
    sel = dict(radiating_dof="Hinge_pitch", influenced_dof="Hinge_pitch")
    a = ds.added_mass.sel(**sel)
    assert float(a.sel(omega=T8)) == pytest.approx(59.2e6, rel=0.04)
    assert float(ds.radiation_damping.sel(**sel).sel(omega=T8)) == pytest.approx(11.3e6, rel=0.04)
    assert abs(complex(ds.excitation_force.sel(influenced_dof="Hinge_pitch", omega=T8, wave_direction=0.0))) \
        == pytest.approx(8.84e6, rel=0.04)
    assert float(a.sel(omega=np.inf)) == pytest.approx(16.9e6, rel=0.04)
    assert hst["C_hinge"] == pytest.approx(6.44e6, rel=2e-3)
    # hinge dof vs the cog dofs moved by the lever rule: one solver, two boundary conditions
    d = dev.mass.cog_z - dev.hinge_z
    m = ds.added_mass.sel(omega=T8)
    lever = (m.sel(radiating_dof="Pitch", influenced_dof="Pitch") + d * (m.sel(radiating_dof="Surge", influenced_dof="Pitch")
             + m.sel(radiating_dof="Pitch", influenced_dof="Surge")) + d * d * m.sel(radiating_dof="Surge", influenced_dof="Surge"))
    assert float(lever) == pytest.approx(float(a.sel(omega=T8)), rel=1e-6)


@needs_data
def test_wamit_shipped_device_coarse(db):
    """The shipped config/devices/wecsim_oswec.yaml through get_hydro (here at 1.2 m panels, 15
    frequencies: the db fixture) vs WAMIT oswec.1 moved to the hinge (lever 5 m). That mesh
    gives (measured) A -3.4 %, B -2.2 % at T = 8 s, 3.7 % / 6.2 % of the peaks over 0.2-3 rad/s,
    A_inf +0.7 %; the flap left 0.5 m above the base instead gave B -25 % at T = 8 s. The default
    mesh and its tighter targets: tests/test_hydro_slow.py."""
    from oswec_ros.hydro.validate import wamit_comparison

    r = wamit_comparison(db[1])
    assert abs(r["err_A_8s"]) < 0.05 and abs(r["err_B_8s"]) < 0.05
    assert r["err_A_band"] < 0.05 and r["err_B_band"] < 0.08
    assert abs(r["err_A_inf"]) < 0.03
    assert r["A_8s_wamit"] == pytest.approx(67.3e6, rel=0.01)  # the reference itself, moved to the hinge


def test_haskind_relation_coarse():
    """B from radiation vs k/(8 pi rho g C_g) int |X|^2 from diffraction over all headings."""
    from oswec_ros.hydro.validate import haskind

    r = haskind(1.2, omega=[T8, 1.2], n_dirs=5)
    assert np.all(r["err"] < 0.03), r


# -------------------------------------------------------------- database
def test_database_contract(db):
    dev, h, _ = db
    nw = dev.hydro.n_omega
    assert h.omega.shape == (nw,) and np.all(np.diff(h.omega) > 0)
    assert h.omega[0] == pytest.approx(dev.hydro.omega_min) and h.omega[-1] == pytest.approx(dev.hydro.omega_max)
    for name in ("added_mass", "radiation_damping", "added_mass_surge", "radiation_damping_surge"):
        v = getattr(h, name)
        assert v.shape == (nw,) and np.all(np.isfinite(v)), name
    assert h.excitation.shape == (nw, 1) and h.excitation_surge.shape == (nw, 1)
    assert np.all(h.radiation_damping >= 0)
    assert h.inertia_hinge == pytest.approx(1.85e6 + 127000 * 5.0 ** 2)  # 5.025e6, parallel axis
    assert "parallel-axis" in h.meta["inertia_note"]
    assert h.hydrostatic_stiffness == pytest.approx(6.405e6, rel=5e-3)  # flap resting on the base, top 2.1 m
    assert h.hinge_z == pytest.approx(-8.9) and h.flap_top_z == pytest.approx(2.1)
    assert h.water_depth == 10.9 and h.rho == 1000.0 and h.flap_width == 18.0
    for key in ("hash", "path", "netcdf_path", "nb_panels", "time_solve_s", "time_total_s", "cache_hit",
                "natural_period_s", "ogilvie_error_added_mass"):
        assert key in h.meta, key
    assert h.meta["cache_hit"] is False
    assert 300 < h.meta["nb_panels"] < 600


def test_excitation_phase_convention(db):
    """e^{+iwt}: in long waves the surge force and the pitch moment follow the fluid
    acceleration, a quarter period ahead of the crest at x = 0: phase -> +90 deg."""
    _, h, _ = db
    for x in (h.excitation[0, 0], h.excitation_surge[0, 0]):
        assert np.degrees(np.angle(x)) == pytest.approx(90.0, abs=10.0)
    # and excitation_at interpolates the same numbers
    assert h.excitation_at(h.omega[3]) == pytest.approx(h.excitation[3, 0])


def test_natural_period_self_consistent(db):
    _, h, _ = db
    tn, wn = h.meta["natural_period_s"], h.meta["natural_omega_rad_s"]
    a = float(h.added_mass_at(wn))  # the database's own curve
    assert tn == pytest.approx(2 * np.pi * np.sqrt((h.inertia_hinge + a) / h.hydrostatic_stiffness), rel=1e-6)
    assert h.natural_period == pytest.approx(tn)
    assert 10 < tn < 30


def test_irf_stored_and_round_trip(db):
    _, h, _ = db
    irf = h.irf
    assert irf is not None and irf.t[0] == 0 and irf.K.shape == irf.t.shape
    # 15 frequencies (0.35 rad/s apart) under-resolve the damping peak: a few % only here,
    # see test_ogilvie_round_trip_40_frequencies for the resolved case
    assert irf.ogilvie_error_added_mass < 0.10 and irf.ogilvie_error_damping < 0.01
    assert abs(irf.K[-1]) < 1e-2 * abs(irf.K).max()  # decayed by t_end
    assert irf.f_excitation.shape == (len(irf.t_excitation), 1)
    ss = irf.state_space
    assert ss is not None and ss["r2"] > 0.99 and ss["stable"]


def test_ogilvie_round_trip_40_frequencies(tmp_path):
    """A(w) and B(w) back from K(t) (Ogilvie) against the BEM values, 40 frequencies 0.05-5 rad/s."""
    h = get_hydro(coarse(panel_size=1.5, n_omega=40), cache_dir=tmp_path)
    assert h.irf.ogilvie_error_added_mass < 0.015  # 0.6 % at 60 frequencies, see docs/hydro.md
    assert h.irf.ogilvie_error_damping < 0.015
    assert h.meta["ogilvie_error_added_mass"] == h.irf.ogilvie_error_added_mass  # reported in the database


def test_bemio_layout_and_normalisation(db):
    dev, h, _ = db
    rho, g = dev.hydro.rho, dev.hydro.g
    with h5py.File(h.meta["path"], "r") as f:
        for key in ["simulation_parameters/" + k for k in ("scaled", "g", "rho", "T", "w", "water_depth", "wave_dir")] + \
                   ["bem_data/code"] + \
                   ["body1/properties/" + k for k in ("name", "body_number", "cg", "cb", "disp_vol", "dof",
                                                      "dof_start", "dof_end")] + \
                   ["body1/hydro_coeffs/" + k for k in (
                       "linear_restoring_stiffness", "added_mass/all", "added_mass/inf_freq", "radiation_damping/all",
                       "radiation_damping/impulse_response_fun/K", "radiation_damping/impulse_response_fun/t",
                       "radiation_damping/impulse_response_fun/w", "radiation_damping/state_space/A/all",
                       "radiation_damping/state_space/B/all", "radiation_damping/state_space/C/all",
                       "radiation_damping/state_space/D/all", "radiation_damping/state_space/it",
                       "excitation/re", "excitation/im", "excitation/mag", "excitation/phase",
                       "excitation/impulse_response_fun/f", "excitation/impulse_response_fun/t",
                       "excitation/impulse_response_fun/w")]:
            assert key in f, key
        assert f["body1/hydro_coeffs/added_mass/all"].shape == (6, 12, len(h.omega))  # flap + base columns
        assert f["body1/hydro_coeffs/excitation/re"].shape == (6, 1, len(h.omega))
        assert f["body1/properties/cg"][()].ravel() == pytest.approx([0, 0, -3.9])
        assert f["body1/hydro_coeffs/radiation_damping/all"].attrs["units"] == "N-s/m"
    b = read_bemio_h5(h.meta["path"])
    sp = b["simulation_parameters"]
    assert sp["w"] == pytest.approx(h.omega) and sp["T"] == pytest.approx(2 * np.pi / h.omega)
    assert sp["wave_dir"] == pytest.approx([0.0]) and sp["rho"] == rho and sp["g"] == g and sp["water_depth"] == 10.9
    hc = b["body1"]["hydro_coeffs"]
    # heave restoring of the flap / (rho g) is its waterplane area, 1.8 x 18 m
    assert hc["linear_restoring_stiffness"][2, 2] == pytest.approx(1.8 * 18.0, rel=1e-9)
    # the BEMIO 6-dof data moved to the hinge reproduce the hinge group (denormalised)
    hb = hinge_from_bemio(h.meta["path"], hinge_z=h.hinge_z)
    assert hb["lever_m"] == pytest.approx(5.0)
    assert hb["added_mass"] == pytest.approx(h.added_mass, rel=1e-5)
    assert hb["radiation_damping"] == pytest.approx(h.radiation_damping, rel=1e-5, abs=1e-6 * h.radiation_damping.max())
    assert hb["added_mass_inf"] == pytest.approx(h.added_mass_inf, rel=1e-5)
    assert np.allclose(hb["excitation"], h.excitation, rtol=1e-5, atol=1e-6 * np.abs(h.excitation).max())
    # mag/phase consistent with re/im, e^{+iwt}
    x = hc["excitation"]["re"] + 1j * hc["excitation"]["im"]
    assert np.allclose(np.abs(x), hc["excitation"]["mag"]) and np.allclose(np.angle(x), hc["excitation"]["phase"])


def _wecsim_reads(f, n, nw, nh):
    """Every dataset WEC-Sim's readBEMIOH5.m reads for body ``n`` (meanDrift = 0, no GBM, no
    QTF), with the shape MATLAB gets after its reverseDimensionOrder (= the h5py shape) for a
    file of 2 bodies; the state-space order ``o`` is the file's."""
    o = f[f"body{n}/hydro_coeffs/radiation_damping/state_space/A/all"].shape[-1]
    nk = f[f"body{n}/hydro_coeffs/radiation_damping/impulse_response_fun/t"].shape[0]
    nx = f[f"body{n}/hydro_coeffs/excitation/impulse_response_fun/t"].shape[0]
    b, c, ss = f"body{n}/properties/", f"body{n}/hydro_coeffs/", f"body{n}/hydro_coeffs/radiation_damping/state_space/"
    return {
        "simulation_parameters/scaled": (1, 1), "simulation_parameters/wave_dir": (nh, 1),
        "simulation_parameters/water_depth": (1, 1), "simulation_parameters/w": (nw, 1),
        "simulation_parameters/T": (nw, 1),
        b + "name": (), b + "body_number": (1, 1), b + "cg": (3, 1), b + "cb": (3, 1), b + "disp_vol": (1, 1),
        b + "dof": (1, 1), b + "dof_start": (1, 1), b + "dof_end": (1, 1),
        c + "linear_restoring_stiffness": (6, 6),
        c + "excitation/re": (6, nh, nw), c + "excitation/im": (6, nh, nw),
        c + "excitation/impulse_response_fun/f": (6, nh, nx), c + "excitation/impulse_response_fun/t": (nx, 1),
        c + "added_mass/all": (6, 12, nw), c + "added_mass/inf_freq": (6, 12),
        c + "radiation_damping/all": (6, 12, nw),
        c + "radiation_damping/impulse_response_fun/K": (6, 12, nk),
        c + "radiation_damping/impulse_response_fun/t": (nk, 1),
        ss + "it": (6, 12), ss + "A/all": (6, 12, o, o), ss + "B/all": (6, 12, o, 1),
        ss + "C/all": (6, 12, 1, o), ss + "D/all": (6, 12),
    }


def test_bemio_file_has_the_flap_and_the_fixed_base_as_wecsim_reads_them(db):
    """WEC-Sim's OSWEC example reads body1 (flap) and body2 (base) from one file: every path and
    shape of readBEMIOH5.m, dof ranges 1-6 and 7-12, the base's geometry, zero base coefficients
    (it is fixed and radiates nothing), and body1's columns of the base's dofs zero."""
    dev, h, _ = db
    nw, nh = len(h.omega), len(h.wave_direction)
    with h5py.File(h.meta["path"], "r") as f:
        for n in (1, 2):
            for key, shape in _wecsim_reads(f, n, nw, nh).items():
                assert key in f, key
                assert f[key].shape == shape, (key, f[key].shape, shape)
            start, end = int(f[f"body{n}/properties/dof_start"][0, 0]), int(f[f"body{n}/properties/dof_end"][0, 0])
            assert (int(f[f"body{n}/properties/body_number"][0, 0]), start, end) == (n, 6 * n - 5, 6 * n)
            # bodyClass takes its own columns: added_mass.inf_freq(:, dofStart:dofEnd)
            assert f[f"body{n}/hydro_coeffs/added_mass/inf_freq"][:, start - 1:end].shape == (6, 6)
        assert f["body2/properties/name"][()].decode() == "base"
        b = dev.base
        assert f["body2/properties/disp_vol"][0, 0] == pytest.approx(b.length * b.width * b.height, rel=1e-9)
        assert f["body2/properties/cb"][()].ravel() == pytest.approx([0, 0, -dev.water_depth + b.height / 2], abs=1e-9)
        assert f["body2/properties/cg"][()].ravel() == pytest.approx([0, 0, -dev.water_depth])
        for key in ("added_mass/all", "radiation_damping/all", "excitation/re", "excitation/im",
                    "linear_restoring_stiffness", "radiation_damping/impulse_response_fun/K"):
            assert not np.any(f[f"body2/hydro_coeffs/{key}"][()]), key
        for key in ("added_mass/all", "radiation_damping/all", "radiation_damping/impulse_response_fun/K"):
            v = f[f"body1/hydro_coeffs/{key}"][()]
            assert np.any(v[:, :6]) and not np.any(v[:, 6:]), key
        assert np.array_equal(f["body2/hydro_coeffs/radiation_damping/impulse_response_fun/t"][()],
                              f["body1/hydro_coeffs/radiation_damping/impulse_response_fun/t"][()])
    # the project's readers still read the file
    assert read_bemio_h5(h.meta["path"])["body2"]["properties"]["dof_start"] == 7
    assert np.array_equal(read_hinge_h5(h.meta["path"]).added_mass, h.added_mass)


def test_netcdf_is_enough_for_capytaine_rao(db):
    """capytaine.post_pro.rao on the NetCDF read back, restricted to the hinge dof (the rigid
    dofs and Hinge_pitch are redundant motions of one flap), equals the project's pitch RAO with
    no PTO. Both use the same A, B, X, C_h and I_h (float64 in the NetCDF), so they agree to
    round-off: rtol 1e-9."""
    from capytaine.post_pro.rao import rao

    from oswec_ros.frequency import frequency_response
    from oswec_ros.hydro.bem import HINGE_DOF, RIGID_DOFS

    dev, h, _ = db
    _, ds = read_netcdf(h.meta["netcdf_path"])
    hinge = ds.sel(omega=h.omega, radiating_dof=[HINGE_DOF], influenced_dof=[HINGE_DOF])
    theta = rao(hinge).sel(radiating_dof=HINGE_DOF).transpose("omega", "wave_direction").values[:, 0]
    expected = frequency_response(h, h.omega)  # e^{+iwt}; capytaine's is e^{-iwt}
    assert np.allclose(np.conj(theta), expected, rtol=1e-9, atol=0)
    assert np.abs(expected).max() > 0.01  # rad/m: a real response, not zeros
    m, c = ds.inertia_matrix, ds.hydrostatic_stiffness
    assert float(m.sel(influenced_dof=HINGE_DOF, radiating_dof=HINGE_DOF)) == pytest.approx(dev.pitch_inertia_hinge)
    assert float(c.sel(influenced_dof=HINGE_DOF, radiating_dof=HINGE_DOF)) == pytest.approx(h.hydrostatic_stiffness)
    # the hinge mode is d Surge + Pitch about the centre of gravity: its inertia row follows
    d = dev.mass.cog_z - dev.hinge_z
    assert float(m.sel(influenced_dof=HINGE_DOF, radiating_dof="Surge")) == pytest.approx(dev.mass.mass * d)
    assert float(m.sel(influenced_dof=HINGE_DOF, radiating_dof="Pitch")) == pytest.approx(dev.mass.pitch_inertia_cog)
    # the rigid block of the stiffness is the BEMIO file's (denormalised)
    with h5py.File(h.meta["path"], "r") as f:
        c6 = f["body1/hydro_coeffs/linear_restoring_stiffness"][()] * dev.hydro.rho * dev.hydro.g
    rigid = list(RIGID_DOFS)
    assert np.allclose(c.sel(influenced_dof=rigid, radiating_dof=rigid).values, c6, rtol=1e-12, atol=1e-6)


def test_readers_round_trip(db):
    _, h, _ = db
    h2 = read_hinge_h5(h.meta["path"], expected_hash=h.meta["hash"])
    h3, ds = read_netcdf(h.meta["netcdf_path"], expected_hash=h.meta["hash"])
    for other in (h2, h3):
        for name in ("omega", "added_mass", "radiation_damping", "excitation", "added_mass_surge",
                     "radiation_damping_surge", "excitation_surge"):
            assert np.allclose(getattr(other, name), getattr(h, name), rtol=1e-12, atol=0), name
        assert other.added_mass_inf == pytest.approx(h.added_mass_inf)
        assert other.hydrostatic_stiffness == pytest.approx(h.hydrostatic_stiffness)
        assert other.inertia_hinge == pytest.approx(h.inertia_hinge)
    # the NetCDF keeps capytaine's e^{-iwt}: conjugate of the hinge excitation
    x = ds.excitation_force.sel(influenced_dof="Hinge_pitch").transpose("omega", "wave_direction")
    assert np.allclose(np.conj(x.sel(omega=h.omega).values), h.excitation)
    assert np.allclose(h2.irf.K, h.irf.K)


def test_corrupt_and_mismatched_files(db, tmp_path):
    _, h, _ = db
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
    with pytest.raises(HydroFileError, match="not a readable HDF5"):
        read_hinge_h5(bad)
    with pytest.raises(HydroFileError, match="no such"):
        read_hinge_h5(tmp_path / "none.h5")
    with pytest.raises(HydroFileError, match="does not match"):
        read_hinge_h5(h.meta["path"], expected_hash="0" * 64)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    with pytest.raises(HydroFileError, match="missing dataset /hinge/omega"):
        read_hinge_h5(other)
    import shutil

    broken = tmp_path / "broken.h5"
    shutil.copyfile(h.meta["path"], broken)
    with h5py.File(broken, "a") as f:
        del f["hinge/added_mass"]
        f["hinge/added_mass"] = np.zeros(3)
    with pytest.raises(HydroFileError, match="shape"):
        read_hinge_h5(broken)
    (tmp_path / "bad.nc").write_bytes(b"garbage")
    with pytest.raises(HydroFileError, match="NetCDF"):
        read_netcdf(tmp_path / "bad.nc")


# ------------------------------------------------------------------ cache
def test_cache_hit_is_fast_and_equal(db):
    dev, h, cache = db
    t0 = time.perf_counter()
    h2 = get_hydro(dev, cache_dir=cache)
    assert time.perf_counter() - t0 < 1.0
    assert h2.meta["cache_hit"] is True and h2.meta["hash"] == h.meta["hash"]
    assert np.array_equal(h2.added_mass, h.added_mass)


def test_cache_key_covers_what_changes_the_result(db, tmp_path):
    dev = db[0]
    k0 = cache_key(dev)[0]
    same = [dev.model_copy(update={"name": "other"}),
            dev.model_copy(update={"pto": dev.pto.model_copy(update={"damping": 1e7})})]
    for d in same:
        assert cache_key(d)[0] == k0
    changed = [coarse(dev, panel_size=1.1), coarse(dev, omega_max=4.0), coarse(dev, n_omega=16),
               coarse(dev, wave_directions=[0.0, 0.3]), coarse(dev, rho=1025.0), coarse(dev, g=9.8),
               coarse(dev, lid=False), coarse(dev, symmetry=False),
               dev.model_copy(update={"water_depth": 11.0}),
               dev.model_copy(update={"flap": dev.flap.model_copy(update={"width": 17.0})}),
               dev.model_copy(update={"base": dev.base.model_copy(update={"present": False})}),
               dev.model_copy(update={"mass": dev.mass.model_copy(update={"mass": 1.3e5})})]
    keys = {cache_key(d)[0] for d in changed}
    assert k0 not in keys and len(keys) == len(changed)
    # an STL's bytes enter the key, not only its path
    stl = tmp_path / "f.stl"
    stl.write_text("solid a\nendsolid a\n")
    d1 = dev.model_copy(update={"flap": dev.flap.model_copy(update={"stl": stl})})
    ka = cache_key(d1)[0]
    stl.write_text("solid b\nendsolid b\n")
    assert cache_key(d1)[0] != ka


def test_cache_dir_from_environment(db, tmp_path, monkeypatch):
    from oswec_ros.hydro.database import cache_paths, default_cache_dir

    monkeypatch.setenv("OSWEC_HYDRO_CACHE", str(tmp_path / "env_cache"))
    assert default_cache_dir() == tmp_path / "env_cache"
    _, h5, nc = cache_paths(db[0])
    assert h5.parent == tmp_path / "env_cache" and h5.suffix == ".h5" and nc.suffix == ".nc"
    monkeypatch.delenv("OSWEC_HYDRO_CACHE")
    assert str(default_cache_dir()).endswith(os.path.join(".cache", "oswec_ros", "hydro"))


def test_corrupt_cache_entry_is_recomputed(tmp_path):
    dev = coarse(n_omega=4, panel_size=1.5)
    h = get_hydro(dev, cache_dir=tmp_path)
    with open(h.meta["path"], "r+b") as f:
        f.truncate(200)
    h2 = get_hydro(dev, cache_dir=tmp_path)
    # recomputed; single-precision Green function with threads: reproducible to ~1e-5, not bit for bit
    assert h2.meta["cache_hit"] is False and np.allclose(h2.added_mass, h.added_mass, rtol=1e-4)
    h3 = get_hydro(dev, cache_dir=tmp_path, force=True)
    assert h3.meta["cache_hit"] is False


# -------------------------------------------------------------------- CLI
def test_cli_summary_and_out(db, tmp_path, capsys):
    from oswec_ros.commands.hydro import run

    dev, h, cache = db
    yaml_path = tmp_path / "coarse.yaml"
    text = DEVICE.read_text().replace("panel_size: 0.4", "panel_size: 1.2").replace("n_omega: 60", "n_omega: 15")
    yaml_path.write_text(text)
    out = tmp_path / "out" / "flap.h5"
    code = run(yaml_path, out=out, cache_dir=cache, progress=False, stl=tmp_path / "stl")
    printed = capsys.readouterr().out
    assert code == 0
    for word in ("panels", "frequencies", "A_inf", "C_h", "T_n", "time", "database"):
        assert word in printed, word
    assert "from the cache" in printed  # same settings as the fixture: a cache hit
    assert out.is_file() and out.with_suffix(".nc").is_file()
    assert read_hinge_h5(out).added_mass == pytest.approx(h.added_mass)
    assert (tmp_path / "stl" / "flap.stl").is_file() and (tmp_path / "stl" / "base.stl").is_file()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("width: 18.0", "width: -18.0", 1))
    assert run(bad, cache_dir=cache, progress=False) == 2
    assert "flap.width" in capsys.readouterr().err
