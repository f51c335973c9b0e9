"""Validation of the hydro database against independent references.

    python -m oswec_ros.hydro.validate [--panel-size 0.5] [--quick]

1. WAMIT: WEC-Sim's ``oswec.1`` (flap + base, moments about the flap's
   centre of gravity) moved to the hinge with the lever rule, against the
   database of the shipped device file ``config/devices/wecsim_oswec.yaml``
   (``get_hydro(load_device(...))``, as ``oswec hydro --device`` builds it:
   flap 1.8 x 18 m resting on the base at z = -9.4 m, top +2.1 m; base
   1.8 x 18.04 x 1.5 m; hinge at -8.9 m), at T = 8 s and over the wave band.
2. Mesh convergence of A, B, |X| (hinge pitch, T = 8 s and band peaks).
3. Restoring of a box about the hinge vs the closed form
   ``rho g (w t^3/12 + t w h (z_B - z_h)) - m g (z_G - z_h)``.
4. Ogilvie round trip of K(t) (A and B back from K).
5. Haskind: ``B = k / (8 pi rho g C_g) int_0^2pi |X(beta)|^2 dbeta`` (finite
   depth group velocity C_g), from diffraction over all headings.

Each check is a function returning a dict, used by the tests too.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ..config import REPO_ROOT, load_device

DATA = REPO_ROOT.parent / "shared" / "data" / "wecsim_oswec"
DEVICE = REPO_ROOT / "config" / "devices" / "wecsim_oswec.yaml"
#: WEC-Sim's geometry, which WAMIT's oswec.1 was computed for (../shared/data/README.md)
WECSIM_GEOMETRY = {"water_depth": 10.9, "hinge_z": -8.9, "flap_bottom_z": -9.4, "flap_top_z": 2.1,
                   "flap_width": 18.0, "flap_thickness": 1.8, "base": (1.8, 18.04, 1.5), "cog_z": -3.9}
BAND = (0.2, 3.0)      # [rad/s] band of the WAMIT comparison
T_CHECK = 8.0          # [s] the WEC-Sim example's wave period


def data_dir() -> Path:
    """``shared/data/wecsim_oswec`` (beside the repository, or ``$OSWEC_SHARED_DATA``)."""
    import os

    env = os.environ.get("OSWEC_SHARED_DATA")
    return Path(env) / "wecsim_oswec" if env else DATA


def device_with(device=None, **hydro):
    device = device or load_device(DEVICE)
    return device.model_copy(update={"hydro": device.hydro.model_copy(update=hydro)}) if hydro else device


def device_geometry(device) -> dict:
    """The figures of :data:`WECSIM_GEOMETRY` for a device file (generated boxes)."""
    from .geometry import flap_bottom_z

    b = device.base
    return {"water_depth": device.water_depth, "hinge_z": device.hinge_z, "flap_bottom_z": flap_bottom_z(device),
            "flap_top_z": device.flap.freeboard, "flap_width": device.flap.width,
            "flap_thickness": device.flap.thickness, "base": (b.length, b.width, b.height) if b.present else None,
            "cog_z": device.mass.cog_z}


def _hinge(ds, var, infl="Hinge_pitch", omega=None):
    da = ds[var].sel(radiating_dof="Hinge_pitch", influenced_dof=infl)
    return np.asarray(da.sel(omega=omega).values if omega is not None else da.values)


# ----------------------------------------------------------------- WAMIT
def wamit_comparison(hydro) -> dict:
    """Hinge A and B of a database (:class:`HingeHydro`, e.g. ``get_hydro(load_device(DEVICE))``)
    against WAMIT ``oswec.1`` moved to the hinge.

    Band errors: largest |BEM - WAMIT| over the database's frequencies in :data:`BAND`,
    as a fraction of WAMIT's largest value there; T = 8 s: the database's curves
    (:mod:`oswec_ros.hydro.interpolate`) at 2 pi / 8 rad/s, WAMIT (500 frequencies) linearly."""
    from .wamit import read_wamit_1, to_hinge

    wam = read_wamit_1(data_dir() / "oswec.1", rho=hydro.rho)
    lever = WECSIM_GEOMETRY["cog_z"] - hydro.hinge_z
    a_ref, b_ref = to_hinge(wam["A"], lever), to_hinge(wam["B"], lever)
    band = (hydro.omega >= BAND[0] - 1e-9) & (hydro.omega <= BAND[1] + 1e-9)
    omega = hydro.omega[band]
    a, b = hydro.added_mass[band], hydro.radiation_damping[band]
    a_w, b_w = np.interp(omega, wam["omega"], a_ref), np.interp(omega, wam["omega"], b_ref)
    w8 = 2 * np.pi / T_CHECK
    at8 = {"A": float(hydro.added_mass_at(w8)), "B": float(hydro.damping_at(w8)),
           "X": float(abs(hydro.excitation_at(w8, float(hydro.wave_direction[0]))))}
    a_inf_w = float(to_hinge(wam["A_inf"], lever))
    return {"omega": omega, "A": a, "B": b, "A_wamit": a_w, "B_wamit": b_w,
            "A_inf": hydro.added_mass_inf, "A_inf_wamit": a_inf_w,
            "A_8s": at8["A"], "B_8s": at8["B"], "X_8s": at8["X"],
            "A_8s_wamit": float(np.interp(w8, wam["omega"], a_ref)),
            "B_8s_wamit": float(np.interp(w8, wam["omega"], b_ref)),
            "nb_panels": hydro.meta.get("nb_panels"), "time_s": hydro.meta.get("time_total_s"),
            "err_A_band": float(np.max(np.abs(a - a_w)) / np.max(np.abs(a_w))),
            "err_B_band": float(np.max(np.abs(b - b_w)) / np.max(np.abs(b_w))),
            "err_A_8s": at8["A"] / float(np.interp(w8, wam["omega"], a_ref)) - 1,
            "err_B_8s": at8["B"] / float(np.interp(w8, wam["omega"], b_ref)) - 1,
            "err_A_inf": hydro.added_mass_inf / a_inf_w - 1}


# ----------------------------------------------------------- convergence
def mesh_convergence(panel_sizes=(1.0, 0.7, 0.5), omega=None, *, device=None) -> list[dict]:
    """Hinge A, B, |X| for several panel sizes (finest last)."""
    from .bem import run_bem
    from .geometry import build_geometry

    omega = np.array([0.5, 0.785, 1.2, 2.0]) if omega is None else np.asarray(omega, float)
    out = []
    for ps in panel_sizes:
        dev = device_with(device, panel_size=ps)
        geom = build_geometry(dev)
        t0 = time.perf_counter()
        ds, _, _ = run_bem(dev, geom, omega=omega, radiating=("Hinge_pitch",))
        x = np.abs(np.asarray(ds.excitation_force.sel(influenced_dof="Hinge_pitch", omega=omega).values)).ravel()
        out.append({"panel_size": ps, "nb_panels": geom.nb_panels, "omega": omega,
                    "A": _hinge(ds, "added_mass", omega=omega), "B": _hinge(ds, "radiation_damping", omega=omega),
                    "X": x, "time_s": time.perf_counter() - t0})
    return out


def convergence_errors(runs: list[dict]) -> list[dict]:
    """Change of each run vs the finest, as a fraction of the finest's largest value."""
    ref = runs[-1]
    rows = []
    for r in runs:
        rows.append({"panel_size": r["panel_size"], "nb_panels": r["nb_panels"],
                     **{k: float(np.max(np.abs(r[k] - ref[k])) / np.max(np.abs(ref[k]))) for k in ("A", "B", "X")}})
    return rows


# ------------------------------------------------------------- restoring
def box_restoring(device=None) -> dict:
    """Net pitch restoring about the hinge: capytaine (mesh integrals) vs closed form."""
    from .bem import hydrostatics
    from .geometry import build_geometry

    dev = device or load_device(DEVICE)
    geom = build_geometry(dev)
    hst = hydrostatics(dev, geom)
    f, rho, g = dev.flap, dev.hydro.rho, dev.hydro.g
    zb = geom.flap_bottom_z
    # waterplane inertia + displaced volume (bottom zb to still water) x lever of its centre
    buoy = rho * g * (f.width * f.thickness ** 3 / 12 + f.thickness * f.width * (-zb) * (0.5 * zb - dev.hinge_z))
    grav = dev.mass.mass * g * (dev.mass.cog_z - dev.hinge_z)
    return {"C_h": hst["C_hinge"], "C_h_closed_form": buoy - grav, "buoyancy_closed_form": buoy,
            "gravity": grav, "C33": float(hst["C6"][2, 2]), "C33_closed_form": rho * g * f.width * f.thickness,
            "err": abs(hst["C_hinge"] - (buoy - grav)) / abs(buoy - grav)}


# --------------------------------------------------------------- Haskind
def group_velocity(omega, k, depth):
    kh = k * depth
    return 0.5 * omega / k * (1 + 2 * kh / np.sinh(2 * kh))


def haskind(panel_size: float = 1.0, omega=None, n_dirs: int = 7, *, device=None) -> dict:
    """Radiation damping vs the Haskind relation from diffraction over all headings.

    The flap and base are symmetric about x = 0 and y = 0, so
    ``|X(beta)| = |X(-beta)| = |X(pi - beta)|`` and the integral over 2 pi is
    4x the Simpson integral over [0, pi/2]."""
    from scipy.integrate import simpson

    from .bem import run_bem

    dev = device_with(device, panel_size=panel_size)
    omega = np.array([0.5, 0.785, 1.2, 2.0]) if omega is None else np.asarray(omega, float)
    betas = np.linspace(0.0, np.pi / 2, n_dirs)
    ds, _, _ = run_bem(dev, omega=omega, wave_directions=betas, radiating=("Hinge_pitch",))
    b = _hinge(ds, "radiation_damping", omega=omega)
    x = np.asarray(ds.excitation_force.sel(influenced_dof="Hinge_pitch", omega=omega)
                   .transpose("omega", "wave_direction").values)
    k = np.asarray(ds.wavenumber.sel(omega=omega).values)
    cg = group_velocity(omega, k, dev.water_depth)
    integral = 4 * simpson(np.abs(x) ** 2, x=betas, axis=1)
    b_h = k / (8 * np.pi * dev.hydro.rho * dev.hydro.g * cg) * integral
    return {"omega": omega, "B": b, "B_haskind": b_h, "err": np.abs(b_h - b) / np.abs(b)}


# ---------------------------------------------------------------- report
def _fmt(v, scale=1e6):
    return f"{v / scale:8.3f}"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--panel-size", type=float, default=None,
                   help="panel size of the WAMIT comparison [m] (default: the device file's)")
    p.add_argument("--quick", action="store_true", help="coarser meshes, fewer frequencies")
    args = p.parse_args(argv)
    quick = args.quick

    print("# Hydro validation (oswec_ros.hydro.validate)\n")
    from .database import get_hydro

    dev = load_device(DEVICE)
    ps = 1.2 if quick else (args.panel_size or dev.hydro.panel_size)
    print(f"## 1. {DEVICE.relative_to(REPO_ROOT)} (get_hydro, panel size {ps} m) vs WAMIT oswec.1 "
          f"moved to the hinge (lever 5 m)")
    t0 = time.perf_counter()
    h = get_hydro(device_with(dev, panel_size=ps, **({"n_omega": 15} if quick else {})))
    r = wamit_comparison(h)
    print(f"panels {r['nb_panels']}, {len(h.omega)} frequencies, BEM {r['time_s']:.1f} s"
          f"{' (cache hit)' if h.meta['cache_hit'] else ''}, get_hydro {time.perf_counter() - t0:.1f} s")
    print(f"{'w rad/s':>8} {'T s':>6} {'A 1e6':>8} {'A_WAMIT':>8} {'dA %':>6} {'B 1e6':>8} {'B_WAMIT':>8} {'dB %':>6}")
    for w, a, aw, b, bw in zip(r["omega"], r["A"], r["A_wamit"], r["B"], r["B_wamit"]):
        print(f"{w:8.3f} {2 * np.pi / w:6.2f} {_fmt(a)} {_fmt(aw)} {100 * (a - aw) / aw:6.1f} "
              f"{_fmt(b)} {_fmt(bw)} {100 * (b - bw) / bw:6.1f}")
    print(f"T = 8 s: A {_fmt(r['A_8s'])} vs {_fmt(r['A_8s_wamit'])} ({100 * r['err_A_8s']:+.1f} %), "
          f"B {_fmt(r['B_8s'])} vs {_fmt(r['B_8s_wamit'])} ({100 * r['err_B_8s']:+.1f} %), |X| {_fmt(r['X_8s'])} N m/m")
    print(f"band {BAND[0]}-{BAND[1]} rad/s: max |dA| = {100 * r['err_A_band']:.1f} % of max A, "
          f"max |dB| = {100 * r['err_B_band']:.1f} % of max B; A_inf {_fmt(r['A_inf'])} vs WAMIT "
          f"{_fmt(r['A_inf_wamit'])} ({100 * r['err_A_inf']:+.1f} %)\n")

    print("## 2. Mesh convergence (device config geometry, hinge pitch; change vs finest, % of its max)")
    sizes = (1.4, 1.0) if quick else (1.0, 0.7, 0.5, 0.35)
    rows = convergence_errors(mesh_convergence(sizes))
    for row in rows:
        print(f"panel {row['panel_size']:4.2f} m  {row['nb_panels']:5d} panels  A {100 * row['A']:5.2f} %  "
              f"B {100 * row['B']:5.2f} %  |X| {100 * row['X']:5.2f} %")
    print()

    print("## 3. Box restoring about the hinge")
    rb = box_restoring()
    print(f"C_h capytaine {rb['C_h']:.6g} N m/rad, closed form {rb['C_h_closed_form']:.6g} "
          f"(buoyancy {rb['buoyancy_closed_form']:.6g} - gravity {rb['gravity']:.6g}); "
          f"rel. error {rb['err']:.1e}; C33 {rb['C33']:.6g} vs {rb['C33_closed_form']:.6g} N/m\n")

    print(f"## 4. Ogilvie round trip (the database of 1, {len(h.omega)} frequencies "
          f"{h.omega[0]:g}-{h.omega[-1]:g} rad/s)")
    print(f"panels {h.meta['nb_panels']}: A from K within {100 * h.irf.ogilvie_error_added_mass:.2f} % of max A, "
          f"B within {100 * h.irf.ogilvie_error_damping:.3f} % of max B; T_n = {h.meta['natural_period_s']:.2f} s; "
          f"state-space order {h.irf.state_space['order'] if h.irf.state_space else '-'} "
          f"(R^2 {h.irf.state_space['r2'] if h.irf.state_space else float('nan'):.4f})\n")

    print("## 5. Haskind relation (13 headings over 0..pi/2, x4 by symmetry)")
    hk = haskind(1.0 if quick else 0.7, n_dirs=7 if quick else 13)
    for w, b, bh, e in zip(hk["omega"], hk["B"], hk["B_haskind"], hk["err"]):
        print(f"w {w:5.3f}: B {_fmt(b)}  Haskind {_fmt(bh)}  ({100 * e:.2f} %)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
