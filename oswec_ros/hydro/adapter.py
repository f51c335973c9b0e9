"""BEM dataset -> hinge coefficients: the adapter between capytaine's results and :class:`HingeHydro`
(:class:`ArrayHydro` for an array).

:func:`hinge_from_dataset` reads the hinge pitch dof (and the surge force it
causes) out of a capytaine dataset, converts its ``e^{-i w t}`` excitation to
``e^{+i w t}`` (WAMIT / WEC-Sim; :func:`oswec_ros.hydro.bemio.write_bemio_h5` does
the same for the BEMIO file), and adds the impulse responses (:func:`compute_irf`)
and the natural period. Used for fresh BEM results (:mod:`oswec_ros.hydro.database`)
and for NetCDF files read back (:mod:`oswec_ros.hydro.bemio`). :func:`array_from_dataset`
does the same for every flap's hinge dof of an array dataset (no impulse responses: the
time domain computes its kernels).
"""

from __future__ import annotations

import json
import logging
from dataclasses import replace

import numpy as np

from .bem import HINGE_DOF, dof_name
from .coefficients import ArrayHydro, HingeHydro, HingeIrf
from .irf import excitation_irf, fine_damping, fit_state_space, ogilvie_round_trip, radiation_irf

LOG = logging.getLogger(__name__)

#: impulse-response time spans of the database [s]: radiation K(t) on 0 .. IRF_T_END,
#: excitation f(t) on -EXCITATION_T_END .. EXCITATION_T_END, step IRF_DT
IRF_T_END = 60.0
EXCITATION_T_END = 30.0
IRF_DT = 0.05


def _sel(da, **kw):
    return np.asarray(da.sel(**kw).values)


def hinge_from_dataset(ds, *, state_space: bool = True) -> HingeHydro:
    """Hinge coefficients (SI, ``e^{+i w t}``) and IRFs from a database dataset.

    ``ds`` is a capytaine dataset as built by :func:`oswec_ros.hydro.database.build_dataset` (attrs
    ``oswec_ros`` holding the JSON of hydrostatics, inertia, geometry and
    provenance). Used for fresh results and for NetCDF files read back.
    """
    info = json.loads(ds.attrs["oswec_ros"])
    om_all = np.asarray(ds.omega.values, float)
    finite = np.isfinite(om_all)
    order = np.argsort(om_all[finite])
    w = om_all[finite][order]

    def rad(var, infl):
        v = _sel(ds[var], radiating_dof=HINGE_DOF, influenced_dof=infl)
        return v[finite][order], (float(v[~finite][0]) if (~finite).any() else float("nan"))

    a, a_inf = rad("added_mass", HINGE_DOF)
    b, _ = rad("radiation_damping", HINGE_DOF)
    a_s, a_s_inf = rad("added_mass", "Surge")
    b_s, _ = rad("radiation_damping", "Surge")
    dirs = np.asarray(ds.wave_direction.values, float)
    ex = ds.excitation_force.transpose("omega", "wave_direction", "influenced_dof")
    x = np.conj(_sel(ex, influenced_dof=HINGE_DOF)[finite][order])  # e^{-iwt} -> e^{+iwt}
    x_s = np.conj(_sel(ex, influenced_dof="Surge")[finite][order])

    hh = HingeHydro(
        omega=w, added_mass=a, radiation_damping=b, added_mass_inf=a_inf,
        excitation=x, wave_direction=dirs,
        added_mass_surge=a_s, radiation_damping_surge=b_s, added_mass_surge_inf=a_s_inf,
        excitation_surge=x_s,
        hydrostatic_stiffness=float(info["hydrostatics"]["C_hinge"]),
        inertia_hinge=float(info["inertia_hinge"]),
        water_depth=float(info["water_depth"]), rho=float(info["rho"]), g=float(info["g"]),
        flap_width=float(info["flap_width"]), hinge_z=float(info["hinge_z"]),
        flap_top_z=float(info["flap_top_z"]), meta=dict(info.get("meta", {})),
    )
    irf = compute_irf(hh, state_space=state_space)
    tn, wn, an = hh.natural_mode()
    meta = dict(hh.meta)
    meta.update({"natural_period_s": tn, "natural_omega_rad_s": wn, "added_mass_at_natural_kg_m2": an,
                 "ogilvie_error_added_mass": irf.ogilvie_error_added_mass,
                 "ogilvie_error_damping": irf.ogilvie_error_damping})
    return replace(hh, meta=meta, irf=irf)


def compute_irf(h: HingeHydro, *, state_space: bool = True, t_end: float = IRF_T_END,
                dt: float = IRF_DT, t_end_excitation: float = EXCITATION_T_END) -> HingeIrf:
    """Radiation kernels (pitch, surge coupling) with the Ogilvie round trip,
    excitation kernels, and optionally a state-space fit of the pitch kernel."""
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    k = radiation_irf(h.omega, h.radiation_damping, t)
    k_s = radiation_irf(h.omega, h.radiation_damping_surge, t)
    w_fine, _ = fine_damping(h.omega, h.radiation_damping)
    rt = ogilvie_round_trip(t, k, h.omega, h.added_mass, h.radiation_damping, h.added_mass_inf)
    te = np.arange(-t_end_excitation, t_end_excitation + 0.5 * dt, dt)
    f = excitation_irf(h.omega, h.excitation, te)
    f_s = excitation_irf(h.omega, h.excitation_surge, te)
    ss = None
    if state_space:
        try:
            fit = fit_state_space(t, k)
            ss = {"A": fit.A, "B": fit.B, "C": fit.C, "D": fit.D, "order": fit.order, "r2": fit.r2,
                  "stable": fit.stable}
        except ValueError as e:  # keep the database; the fit is optional
            LOG.warning("state-space fit of K failed: %s", e)
    return HingeIrf(t=t, K=k, K_surge=k_s, omega_fine=w_fine, t_excitation=te, f_excitation=f,
                    f_excitation_surge=f_s, ogilvie_error_added_mass=rt.error_added_mass,
                    ogilvie_error_damping=rt.error_damping, state_space=ss)


def array_from_dataset(ds) -> ArrayHydro:
    """The :class:`ArrayHydro` (``e^{+i w t}``) of an array dataset with its ``oswec_ros`` JSON attrs."""
    info = json.loads(ds.attrs["oswec_ros"])
    n = int(info["n_flaps"])
    om = np.asarray(ds.omega.values, float)
    finite = np.isfinite(om)
    order = np.argsort(om[finite])
    hinge = [dof_name(i, HINGE_DOF) for i in range(n)]
    surge = [dof_name(i, "Surge") for i in range(n)]

    def rad(var, infl):
        v = np.asarray(ds[var].sel(influenced_dof=infl, radiating_dof=hinge)
                       .transpose("omega", "influenced_dof", "radiating_dof").values, float)
        return v[finite][order], (v[~finite][0] if (~finite).any() else np.full((n, n), np.nan))

    def exc(infl):
        x = ds.excitation_force.sel(influenced_dof=infl).transpose("omega", "wave_direction", "influenced_dof")
        return np.conj(np.asarray(x.values)[finite][order])  # e^{-iwt} -> e^{+iwt}

    a, a_inf = rad("added_mass", hinge)
    a_s, a_s_inf = rad("added_mass", surge)
    meta = dict(info.get("meta", {}))
    return ArrayHydro(
        omega=om[finite][order], wave_direction=np.asarray(ds.wave_direction.values, float),
        positions=np.asarray(info["positions"], float), added_mass=a, radiation_damping=rad("radiation_damping", hinge)[0],
        added_mass_inf=a_inf, excitation=exc(hinge), added_mass_surge=a_s,
        radiation_damping_surge=rad("radiation_damping", surge)[0], added_mass_surge_inf=a_s_inf,
        excitation_surge=exc(surge), hydrostatic_stiffness=np.full(n, float(info["hydrostatics"]["C_hinge"])),
        inertia_hinge=np.full(n, float(info["inertia_hinge"])), water_depth=float(info["water_depth"]),
        rho=float(info["rho"]), g=float(info["g"]), flap_width=float(info["flap_width"]),
        hinge_z=float(info["hinge_z"]), flap_top_z=float(info["flap_top_z"]), meta=meta)
