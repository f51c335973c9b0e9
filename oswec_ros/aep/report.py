"""Outputs of a sweep: the NetCDF Dataset, CSV tables and PNG heat maps (``oswec aep`` prints the summary).

Files written by :func:`write_report` into the output folder:

aep.nc               the whole Dataset (bins x designs x seeds), units on every variable
designs.csv          one row per design: MAEP [MWh] and its uncertainty, the frequency-domain
                     MAEP and the difference, capture width ratio, peak PTO torque, max pitch
bins.csv             one row per design and occupied bin: occurrence, J, capture width
                     statistics, mean power, frequency-domain values, damping used
occurrence.csv, energy_flux.csv, capture_width.csv, mean_power.csv
                     the IEC matrices (rows Hm0 bins, columns Te bins, empty bins blank);
                     capture width and power of the best design by MAEP
occurrence.png, energy_flux.png, capture_width.png, power.png, maep.png   heat maps
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .matrices import BIN_DIMS, SECONDS_PER_HOUR
from .sweep import SweepResult

J_PER_MWH = 1e6 * SECONDS_PER_HOUR
BIN_COLUMNS = ("occurrence", "hours_per_year", "energy_flux", "capture_width_mean", "capture_width_std",
               "capture_width_count", "capture_width_min", "capture_width_max", "mean_power", "fd_capture_width",
               "fd_mean_power", "td_fd_difference", "pto_damping", "flux_in_band", "peak_pto_torque",
               "diverged_runs")


def write_report(result: SweepResult, out_dir) -> list[Path]:
    """Write every output of :mod:`oswec_ros.aep.report` into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ds, best = result.dataset, result.best["maep"]
    paths = [_netcdf(ds, out / "aep.nc"), _csv(design_table(ds), out / "designs.csv"),
             _csv(bin_table(ds), out / "bins.csv")]
    matrices = {"occurrence": ds.occurrence, "energy_flux": ds.energy_flux}
    if best is not None:  # None: every design blew up somewhere, no best design
        design = ds.sel(width=best["width"], damping=best["damping"])
        matrices |= {"capture_width": design.capture_width_mean, "mean_power": design.mean_power}
    for name, da in matrices.items():
        paths.append(_csv(matrix_table(da), out / f"{name}.csv", index=True))
    paths += heat_maps(ds, result.best, out)
    return paths


def _netcdf(ds: xr.Dataset, path: Path) -> Path:
    tmp = path.with_suffix(".nc.tmp")
    ds.to_netcdf(tmp)
    os.replace(tmp, path)
    return path


def _csv(table: pd.DataFrame, path: Path, index: bool = False) -> Path:
    table.to_csv(path, index=index, float_format="%.6g", na_rep="")
    return path


def design_table(ds: xr.Dataset) -> pd.DataFrame:
    """One row per design (width, damping)."""
    rows = []
    for w in ds.width.values:
        for d in ds.damping.values:
            s = ds.sel(width=w, damping=d)
            rows.append({"width_m": w, "damping": d, "maep_MWh": float(s.maep) / J_PER_MWH,
                         "maep_uncertainty_MWh": float(s.maep_uncertainty) / J_PER_MWH,
                         "maep_fd_MWh": float(s.maep_fd) / J_PER_MWH,
                         "td_fd_difference": float(s.maep_td_fd_difference),
                         "mean_annual_power_W": float(s.mean_annual_power),
                         "capture_width_ratio": float(s.capture_width_ratio),
                         "peak_pto_torque_Nm": float(s.design_peak_pto_torque),
                         "max_abs_pitch_rad": float(s.design_max_abs_pitch),
                         "diverged_bins": int(s.diverged_bins),
                         "natural_period_s": float(s.natural_period)})
    return pd.DataFrame(rows)


def bin_table(ds: xr.Dataset) -> pd.DataFrame:
    """One row per design and occupied bin (units in :data:`BIN_COLUMNS`' variable attributes)."""
    table = ds[list(BIN_COLUMNS)].to_dataframe().reset_index()
    table = table[table["occurrence"] > 0]
    keep = ["width", "damping", "hm0", "te", "hm0_lower", "hm0_upper", "te_lower", "te_upper", "tp", *BIN_COLUMNS]
    return table[keep].reset_index(drop=True)


def matrix_table(da: xr.DataArray) -> pd.DataFrame:
    """A (hm0, te) matrix as a table: rows 'lower-upper' of Hm0 [m], columns of Te [s]."""
    frame = pd.DataFrame(da.transpose(*BIN_DIMS).values,
                         index=[f"{a:g}-{b:g}" for a, b in zip(da.hm0_lower.values, da.hm0_upper.values)],
                         columns=[f"{a:g}-{b:g}" for a, b in zip(da.te_lower.values, da.te_upper.values)])
    frame.index.name = f"Hm0 [m] \\ Te [s] ({da.attrs.get('units', '')})"
    return frame


# ---------------------------------------------------------------- figures
def heat_maps(ds: xr.Dataset, best: dict, out: Path) -> list[Path]:
    """The matrix heat maps of the best design by MAEP (``best`` of :func:`best_designs`) and
    MAEP over width x damping."""
    import matplotlib

    matplotlib.use("Agg")
    tag = f"{ds.attrs['site']}" + (" - SYNTHETIC hindcast" if ds.attrs.get("synthetic") else "")
    study_range = best["study_range"]
    best = best["maep"]
    figures = [("occurrence.png", ds.hours_per_year, "hours per year [h] (log scale)", f"{tag}: occurrence"),
               ("energy_flux.png", ds.energy_flux / 1e3, "mean J [kW/m]", f"{tag}: wave energy flux")]
    if best is not None:
        design = ds.sel(width=best["width"], damping=best["damping"])
        name = f"width {best['width']:g} m, damping {best['damping']}"
        figures += [("capture_width.png", design.capture_width_mean, "mean capture width [m]",
                     f"{tag}: capture width, {name}"),
                    ("power.png", design.mean_power / 1e3, "mean power [kW]", f"{tag}: mean power, {name}")]
    occupied = ds.record_count > 0  # empty bins stay blank
    paths = [_matrix_png(da.where(occupied), label, title, out / fname, log=fname == "occurrence.png")
             for fname, da, label, title in figures]
    paths.append(_maep_png(ds, best, study_range, tag, out / "maep.png"))
    return paths


def _matrix_png(da: xr.DataArray, label: str, title: str, path: Path, log: bool = False) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    from matplotlib.patheffects import withStroke

    values = np.ma.masked_invalid(da.transpose(*BIN_DIMS).values)
    hm0_edges = np.append(da.hm0_lower.values, da.hm0_upper.values[-1])
    te_edges = np.append(da.te_lower.values, da.te_upper.values[-1])
    fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    mesh = ax.pcolormesh(te_edges, hm0_edges, values, cmap="viridis", shading="flat",
                         norm=LogNorm() if log else None)
    fig.colorbar(mesh, ax=ax, label=label)
    for (i, j), v in np.ndenumerate(values.filled(np.nan)):
        if np.isfinite(v):
            ax.text(da.te.values[j], da.hm0.values[i], f"{v:.3g}", ha="center", va="center", fontsize=6,
                    color="white", path_effects=[withStroke(linewidth=1.5, foreground="black")])
    ax.set(xlabel="Te [s]", ylabel="Hm0 [m]")
    ax.set_title(title, fontsize=9)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _maep_png(ds: xr.Dataset, best: dict, study_range, tag: str, path: Path) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.patheffects import withStroke

    from .settings import OPTIMAL

    widths = ds.width.values
    edges = _cell_edges(widths)
    values = ds.maep.transpose("damping", "width").values / J_PER_MWH
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    mesh = ax.pcolormesh(edges, np.arange(len(ds.damping) + 1), np.ma.masked_invalid(values), cmap="magma",
                         shading="flat")
    fig.colorbar(mesh, ax=ax, label="MAEP [MWh]")
    for (b, a), v in np.ndenumerate(values):
        text = f"{v:.3g}" if np.isfinite(v) else "blew up"
        ax.text(widths[a], b + 0.5, text, ha="center", va="center", fontsize=7, color="white",
                path_effects=[withStroke(linewidth=1.5, foreground="black")])
    lo, hi = study_range
    ax.axvline(lo, color="deepskyblue", ls="--", lw=1.2)
    ax.axvline(hi, color="deepskyblue", ls="--", lw=1.2, label=f"study's widths {lo:g}-{hi:g} m")
    if best is not None:
        b = list(ds.damping.values).index(best["damping"])
        ax.plot(best["width"], b + 0.5, marker="s", mfc="none", mec="lime", ms=18, mew=2, ls="none",
                label="best MAEP")
    labels = [OPTIMAL if d == OPTIMAL else f"{float(v):.3g}" for d, v in zip(ds.damping.values,
                                                                             ds.damping_value.values)]
    ax.set_yticks(np.arange(len(labels)) + 0.5, labels)
    ax.set(xlabel="flap width [m]", ylabel="PTO damping [N m s/rad]")
    ax.set_title(f"{tag}: MAEP vs width and PTO damping", fontsize=9)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2, fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _cell_edges(x: np.ndarray) -> np.ndarray:
    """Cell edges midway between the values (a cell of 2 m around a single value)."""
    if x.size == 1:
        return np.array([x[0] - 1.0, x[0] + 1.0])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])
