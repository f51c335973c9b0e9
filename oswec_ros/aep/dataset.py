"""The sweep's Dataset: every run's values assembled over (width, damping, hm0, te, seed), the bin
matrices, the designs' annual figures and the best designs beside the study's widths."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import xarray as xr

from .matrices import (BIN_DIMS, HOURS_PER_YEAR, SECONDS_PER_HOUR, SeaStateRecords, annual_energy,
                       annual_energy_uncertainty, mean_power_matrix, seed_statistics)
from .runs import RUN_FIELDS, RUN_UNITS, DesignModel
from .settings import OPTIMAL, AepSettings, damping_label

DESIGN_DIMS = ("width", "damping")


def assemble(occ: xr.Dataset, runs: np.ndarray, seeds: np.ndarray, widths: list[float], dampings: list,
             models: list[DesignModel], records: SeaStateRecords, settings: AepSettings) -> xr.Dataset:
    """One Dataset over (width, damping, hm0, te[, seed]) from the run values (NaN where not run)."""
    dims = (*DESIGN_DIMS, *BIN_DIMS, "seed")
    labels = [damping_label(d) for d in dampings]
    coords = {"width": ("width", widths, {"units": "m", "long_name": "flap width"}),
              "damping": ("damping", labels, {"units": "1",
                                              "long_name": "PTO damping setting ('optimal': each bin's)"}),
              "damping_value": ("damping", [math.nan if d == OPTIMAL else d for d in dampings],
                                {"units": "N m s/rad"}),
              "seed": ("seed", np.arange(settings.seeds), {"units": "1", "long_name": "run index in the bin"}),
              "tp": ("te", occ.te.values / settings.te_over_tp, {"units": "s", "long_name": "simulated Tp"})}
    ds = occ.assign_coords(coords)
    run = {name: xr.DataArray(runs[..., f], dims=dims, attrs={"units": unit})
           for f, (name, unit) in enumerate(zip(RUN_FIELDS, RUN_UNITS))}
    ds["wave_seed"] = (("hm0", "te", "seed"), seeds, {"units": "1",
                                                      "long_name": "wave phase seed (-1: empty bin, not run)"})
    for name in ("mean_power", "energy_flux", "capture_width", "max_abs_torque_pto", "max_abs_pitch"):
        ds[f"run_{name}"] = run[name].assign_attrs(long_name=f"{name} of each run, simulated sea state")
    ds = ds.merge(_bin_matrices(ds, run))
    ds = ds.merge(_design_figures(ds))
    ds["natural_period"] = ("width", [m.hydro.natural_period for m in models], {"units": "s"})
    ds["hydro_digest"] = ("width", [m.digest for m in models], {"units": "1", "long_name": "sha256 of the hydro"})
    ds.attrs = _provenance(records, settings, ds)
    return ds


def _bin_matrices(ds: xr.Dataset, run: dict) -> xr.Dataset:
    diverged = run["diverged"].sum("seed").astype(np.int64)
    # a bin where some runs blew up has no capture width: the survivors are the calmer seas
    stats = {k: v if k == "count" else v.where(diverged == 0) for k, v in seed_statistics(run["capture_width"]).items()}
    out = xr.Dataset({f"capture_width_{k}": v.assign_attrs(units="1" if k == "count" else "m")
                      for k, v in stats.items()})
    out["capture_width_count"] = out.capture_width_count.astype(np.int64)
    out["diverged_runs"] = diverged.assign_attrs(units="1", long_name="runs whose flap blew up (|pitch| > pi/2)")
    out["mean_power"] = mean_power_matrix(out.capture_width_mean, ds.energy_flux)
    first = {k: run[k].isel(seed=0, drop=True) for k in ("fd_mean_power", "energy_flux", "pto_damping",
                                                          "flux_in_band")}
    out["fd_capture_width"] = (first["fd_mean_power"] / first["energy_flux"]).assign_attrs(
        units="m", long_name="frequency-domain capture width of the same components and damping")
    out["fd_mean_power"] = mean_power_matrix(out.fd_capture_width, ds.energy_flux)
    out["td_fd_difference"] = (out.capture_width_mean / out.fd_capture_width - 1.0).assign_attrs(
        units="1", long_name="time-domain / frequency-domain capture width - 1")
    out["pto_damping"] = first["pto_damping"].assign_attrs(units="N m s/rad", long_name="PTO damping used")
    out["flux_in_band"] = first["flux_in_band"].assign_attrs(
        units="1", long_name="share of the simulated flux inside the hydro band (the rest: no excitation)")
    out["peak_pto_torque"] = run["max_abs_torque_pto"].max("seed").where(diverged == 0).assign_attrs(units="N m")
    return out


def _design_figures(ds: xr.Dataset) -> xr.Dataset:
    """Per design; NaN (except the FD MAEP) for a design that blew up in some occupied bin."""
    occ = ds.occurrence
    diverged = ((ds.diverged_runs > 0) & (occ > 0)).sum(BIN_DIMS)
    ok = diverged == 0
    maep = annual_energy(occ, ds.mean_power)
    maep_fd = annual_energy(occ, ds.fd_mean_power)
    mean_flux = float((occ * ds.energy_flux).where(occ > 0, 0.0).sum())
    annual_power = maep / (HOURS_PER_YEAR * SECONDS_PER_HOUR)
    return xr.Dataset({
        "maep": maep,
        "maep_uncertainty": annual_energy_uncertainty(occ, ds.energy_flux, ds.capture_width_std,
                                                      ds.capture_width_count),
        "maep_fd": maep_fd.assign_attrs(long_name="MAEP of the frequency-domain estimate"),
        "maep_td_fd_difference": (maep / maep_fd - 1.0).assign_attrs(units="1"),
        "mean_annual_power": annual_power.assign_attrs(units="W", long_name="sum occurrence x mean power"),
        "capture_width_ratio": (annual_power / (mean_flux * ds.width)).assign_attrs(
            units="1", long_name="mean annual power / (mean J x width)"),
        "design_peak_pto_torque": ds.peak_pto_torque.max(BIN_DIMS).where(ok).assign_attrs(
            units="N m", long_name="largest |PTO torque| of all runs"),
        "design_max_abs_pitch": ds.run_max_abs_pitch.max((*BIN_DIMS, "seed")).where(ok).assign_attrs(units="rad"),
        "diverged_bins": diverged.astype(np.int64).assign_attrs(
            units="1", long_name="occupied bins where some run blew up: no time-domain MAEP"),
    })


def _provenance(records: SeaStateRecords, settings: AepSettings, ds: xr.Dataset) -> dict:
    return {
        "title": f"IEC TS 62600-100 power matrices and MAEP, {records.site}"
                 + (" (SYNTHETIC hindcast)" if records.synthetic else ""),
        "site": records.site, "point_id": records.point_id, "water_depth": records.depth,
        "hindcast": records.source, "synthetic": int(records.synthetic), "records": int(records.hm0.size),
        "records_dropped_by_qc": records.n_dropped, "rho": records.rho, "g": records.g,
        "spectrum": settings.spectrum, "te_over_tp": settings.te_over_tp,
        "hours_per_year": HOURS_PER_YEAR, "settings": json.dumps(dataclasses.asdict(settings)),
        "occupied_bins": int((ds.record_count > 0).sum()), "empty_bins_skipped": int((ds.record_count == 0).sum()),
        "conventions": "bins [lower, upper); empty bins NaN and skipped; MAEP = 8766 h x sum occurrence x "
                       "capture width x J over the occupied bins; absorbed power > 0",
    }


def best_designs(ds: xr.Dataset) -> dict:
    """Best design by MAEP and by capture width ratio (None if no design has one), beside the study's widths."""
    from ..design import STUDY_DESIGNS

    out = {}
    for name in ("maep", "capture_width_ratio"):
        flat = ds[name].stack(design=DESIGN_DIMS)
        if flat.isnull().all():  # every design blew up somewhere
            out[name] = None
            continue
        pick = flat.isel(design=int(np.nanargmax(flat.values)))
        width = float(pick.width)
        out[name] = {"width": width, "damping": str(pick.damping.values), "value": float(pick),
                     "at_sweep_edge": len(ds.width) > 1 and width in (float(ds.width[0]), float(ds.width[-1]))}
    study = [w for w, _ in STUDY_DESIGNS.values()]
    out["study_width"] = STUDY_DESIGNS.get(ds.attrs.get("site"), (math.nan,))[0]
    out["study_range"] = [min(study), max(study)]
    return out
