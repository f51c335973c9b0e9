"""The array's power matrices and MAEP at a port (IEC TS 62600-100), and q per sea state.

Per occupied Hm0 x Te bin of the port's records (the bins, occurrence and flux of
:mod:`oswec_ros.aep.matrices`), the bin's sea (:func:`oswec_ros.aep.sweep.bin_wave`'s spectrum
at Tp = Te / alpha, the components inside the hydro band) drives the array in the coupled
frequency domain (:func:`oswec_ros.array.interaction.interaction_factor`), every flap with the
isolated flap's optimal passive damping in that bin (or a given damping). Each flap's capture
width times the bin's mean flux J is its power matrix; the MAEP of each flap, of the array and
of N isolated flaps follow (:func:`oswec_ros.aep.matrices.annual_energy`), and q per bin and
over the year (q_annual = MAEP_array / (N MAEP_isolated)).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..aep.matrices import BIN_DIMS, Bins, SeaStateRecords, annual_energy, occurrence_matrix
from ..aep import AepSettings, bin_wave, within_band
from ..hydro.coefficients import ArrayHydro, HingeHydro
from ..power import incident_energy_flux
from ..progress import Progress, report
from .interaction import interaction_factor


def array_power_matrices(records: SeaStateRecords, hydro: ArrayHydro, isolated: HingeHydro, *,
                         settings: AepSettings = AepSettings(), damping: float | None = None,
                         progress: Progress | None = None) -> xr.Dataset:
    """Occurrence, per-flap capture width and power, q per bin, and the MAEPs (dims hm0, te, flap)."""
    bins = Bins.covering(records.hm0, records.te, hm0_width=settings.hm0_bin, te_width=settings.te_bin)
    occ = occurrence_matrix(records, bins)
    cells = np.argwhere(occ.record_count.values > 0)
    n = hydro.n_flaps
    width = np.full(occ.record_count.shape + (n,), np.nan)
    width_alone, pto = np.full_like(width, np.nan), np.full_like(width, np.nan)
    for done, (i, j) in enumerate(cells):
        report(progress, done, len(cells), "[bold]array bins[/]")
        wave = bin_wave(isolated, bins.hm0[i], bins.te[j] / settings.te_over_tp, 0, settings)
        flux = incident_energy_flux(wave, water_depth=isolated.water_depth, rho=isolated.rho, g=isolated.g)
        r = interaction_factor(hydro, isolated, within_band(wave, isolated), damping)
        width[i, j], width_alone[i, j], pto[i, j] = r.power / flux, r.isolated / flux, r.damping
    report(progress, len(cells), len(cells), "[bold]array bins[/]")
    dims = (*BIN_DIMS, "flap")
    ds = occ.assign_coords(flap=("flap", np.arange(1, n + 1)), flap_x=("flap", hydro.positions[:, 0], {"units": "m"}),
                           flap_y=("flap", hydro.positions[:, 1], {"units": "m"}))
    ds["capture_width"] = (dims, width, {"units": "m", "long_name": "capture width of each flap in the array"})
    ds["isolated_capture_width"] = (dims, width_alone, {"units": "m", "long_name": "the same flap alone"})
    ds["pto_damping"] = (dims, pto, {"units": "N m s/rad"})
    ds["mean_power"] = (ds.capture_width * ds.energy_flux).assign_attrs(units="W", long_name="mean power of each flap")
    ds["isolated_mean_power"] = (ds.isolated_capture_width * ds.energy_flux).assign_attrs(units="W")
    ds["array_mean_power"] = ds.mean_power.sum("flap", skipna=False).assign_attrs(units="W")
    ds["q"] = (ds.array_mean_power / ds.isolated_mean_power.sum("flap", skipna=False)).assign_attrs(
        units="1", long_name="interaction factor per bin")
    ds["maep"] = annual_energy(ds.occurrence, ds.mean_power).assign_attrs(long_name="MAEP of each flap")
    ds["maep_array"] = ds.maep.sum("flap").assign_attrs(units="J", long_name="MAEP of the array")
    ds["maep_isolated"] = annual_energy(ds.occurrence, ds.isolated_mean_power).sum("flap").assign_attrs(
        units="J", long_name="MAEP of as many flaps, each alone")
    ds["q_annual"] = (ds.maep_array / ds.maep_isolated).assign_attrs(units="1", long_name="MAEP_array / MAEP_isolated")
    ds.attrs = {"site": records.site, "point_id": records.point_id, "water_depth": records.depth,
                "hindcast": records.source, "synthetic": int(records.synthetic), "n_flaps": n,
                "method": "coupled frequency domain per bin (linear theory), isolated-optimal passive damping"
                          if damping is None else f"coupled frequency domain per bin, damping {damping:g} N m s/rad"}
    return ds
