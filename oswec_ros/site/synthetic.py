"""A SYNTHETIC hourly wave hindcast for the three Caspian ports (demonstration only).

The study's SWAN hindcast is not public. This generator makes a reproducible
stand-in with the published bulk figures of the southern Caspian wave climate
(/work/shared/notes/caspian-climate.md); everything else is an assumption,
marked below. It is NOT data: use it to run the tool, not to draw conclusions.

Model, per port (a box of ``sites.yaml``) and point:
  ln Hs(t) = mu + A cos(2 pi (day - day_peak) / 365.25) + sigma x(t)
  x = 0.6 x_sea + 0.65 x_port + 0.45 x_point, each an AR(1) unit-variance process
  with an 18 h correlation time, so ports share Caspian-wide storms; mu sets
  the port's mean Hs; points scale it by a factor.
  Tp = (3.0 + 1.7 Hs^0.6) exp(0.08 n(t))  [s], clipped to [2, 14] s
  direction = port's prevailing direction + 25 n(t) [degrees, coming from]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr
from scipy.signal import lfilter

from ..config import SitesConfig
from ..power import DAYS_PER_YEAR

# Per-port parameters. Sources: mean Hs about 1 m over most of the Caspian (Giudici,
# Mannikus & Soomere, Ocean Eng. 2025); more power in the south-west (Anzali) than the
# south-east (Amini et al., arXiv:1912.13201); most energetic in November and winter
# 7-10 vs summer 2-5 kW/m (Kamranzad et al., Energy 97, 2016; Myslenkov & Kiseleva 2022);
# peak periods about 4 s (the study). The per-port mean Hs split, the directions and the
# design depths are ASSUMPTIONS; depths are those implied by the study's flap heights
# under its sizing rule (height = depth - 2 m hinge + 1 m freeboard): Nowshahr 7.2 m ->
# 8.2 m, Anzali 8.7 m -> 9.7 m, Amirabad 7 m -> 8 m.
PORTS = {
    "Anzali": {"mean_hs": 1.00, "design_depth": 9.7, "direction": 330.0},
    "Nowshahr": {"mean_hs": 0.95, "design_depth": 8.2, "direction": 350.0},
    "Amirabad": {"mean_hs": 0.80, "design_depth": 8.0, "direction": 10.0},
}
SIGMA_LN_HS = 0.5        # spread of ln Hs (assumption; storms of 5-7 m at the 1e-4 level)
SEASONAL_AMPLITUDE = 0.3  # of ln Hs: winter/summer J ratio ~ 3 (Myslenkov & Kiseleva 2022)
PEAK_DAY = 320.0          # mid-November (Kamranzad et al. 2016)
CORRELATION_HOURS = 18.0  # storm / calm persistence (assumption)
# point pattern within a box: depth factor and Hs factor (the design depth is the most energetic)
POINT_PATTERN = [(1.0, 1.0), (0.7, 0.92), (1.4, 0.96)]


def _ar1(rng: np.random.Generator, n: int, shape=()) -> np.ndarray:
    """Unit-variance AR(1) series along the last axis, 1 h step."""
    phi = np.exp(-1.0 / CORRELATION_HOURS)
    noise = rng.standard_normal((*shape, n)) * np.sqrt(1.0 - phi**2)
    noise[..., 0] = rng.standard_normal(shape)
    return _filter(noise, phi)


def _filter(noise: np.ndarray, phi: float) -> np.ndarray:
    out, _ = lfilter([1.0], [1.0, -phi], noise[..., 1:], axis=-1, zi=phi * noise[..., :1])
    return np.concatenate([noise[..., :1], out], axis=-1)


def _points(sites: SitesConfig, per_port: int, outside: int):
    """Point names, port names, lon, lat, depth and Hs factor (``outside`` points off every box)."""
    rows = []
    for site in sites.sites:
        if site.name not in PORTS:
            raise ValueError(f"no synthetic climate for site {site.name!r}; known: {', '.join(PORTS)}")
        b, p = site.box, PORTS[site.name]
        for k in range(per_port):
            depth_f, hs_f = POINT_PATTERN[k % len(POINT_PATTERN)]
            frac = (k + 1) / (per_port + 1)
            lon = b.lon_min + frac * (b.lon_max - b.lon_min)
            lat = b.lat_min + ((k * 0.618) % 1.0 * 0.8 + 0.1) * (b.lat_max - b.lat_min)
            rows.append((f"{site.name}-{k + 1}", site.name, lon, lat, p["design_depth"] * depth_f, hs_f))
    last = sites.sites[-1]
    for k in range(outside):  # east of the last box: exercises the port selection
        rows.append((f"outside-{k + 1}", last.name, last.box.lon_max + 0.5 + 0.01 * k,
                     last.box.lat_min, 20.0, 1.0))
    return rows


def _bad_records(hs, tp, point_depth, n_in_boxes, rng) -> dict[str, int]:
    """Overwrite a few in-box records with the faults QC must catch; returns how many of each."""
    nt = hs.shape[1]
    picks = rng.choice(n_in_boxes * nt, size=14, replace=False)
    faults = {"missing (NaN Hs)": picks[:4], "negative Hs": picks[4:7], "Tp = 0": picks[7:10],
              "too steep (Hs 3 m, Tp 1.5 s)": picks[10:12], "depth-limited (Hs = 0.9 depth)": picks[12:]}
    flat_hs, flat_tp = hs.reshape(-1), tp.reshape(-1)
    flat_hs[faults["missing (NaN Hs)"]] = np.nan
    flat_hs[faults["negative Hs"]] = -1.0
    flat_tp[faults["Tp = 0"]] = 0.0
    flat_hs[faults["too steep (Hs 3 m, Tp 1.5 s)"]], flat_tp[faults["too steep (Hs 3 m, Tp 1.5 s)"]] = 3.0, 1.5
    deep = faults["depth-limited (Hs = 0.9 depth)"]
    flat_hs[deep], flat_tp[deep] = 0.9 * point_depth[deep // nt], 9.0
    return {k: len(v) for k, v in faults.items()}


def synthetic_hindcast(sites: SitesConfig, *, start: str = "2005-01-01", years: int = 3,
                       points_per_port: int = 3, outside_points: int = 1, seed: int = 2024,
                       bad_records: bool = True) -> xr.Dataset:
    """The synthetic hindcast as a CF time-series Dataset (dims point, time), hourly."""
    rng = np.random.default_rng(seed)
    time = pd.date_range(start, pd.Timestamp(start) + pd.DateOffset(years=years), freq="h",
                         inclusive="left")
    pts = _points(sites, points_per_port, outside_points)
    names, ports, lon, lat, depth, factor = (np.array(c) for c in zip(*pts))
    port_names = list(PORTS)
    port_of = np.array([port_names.index(p) for p in ports])
    sea = _ar1(rng, time.size)
    port_x = _ar1(rng, time.size, (len(port_names),))
    point_x = _ar1(rng, time.size, (len(pts),))
    x = 0.6 * sea + 0.65 * port_x[port_of] + 0.45 * point_x
    day = time.dayofyear.to_numpy() + time.hour.to_numpy() / 24.0
    season = SEASONAL_AMPLITUDE * np.cos(2 * np.pi * (day - PEAK_DAY) / DAYS_PER_YEAR)
    mean_hs = np.array([PORTS[p]["mean_hs"] for p in ports])
    # exp(mu + sigma x) has mean exp(mu + (sigma^2 + A^2 / 2) / 2): pick mu for the target mean
    mu = np.log(mean_hs * factor) - 0.5 * (SIGMA_LN_HS**2 + SEASONAL_AMPLITUDE**2 / 2)
    hs = np.exp(mu[:, None] + season[None, :] + SIGMA_LN_HS * x)
    tp = np.clip((3.0 + 1.7 * hs**0.6) * np.exp(0.08 * rng.standard_normal(hs.shape)), 2.0, 14.0)
    prevailing = np.array([PORTS[p]["direction"] for p in ports])
    direction = (prevailing[:, None] + 25.0 * rng.standard_normal(hs.shape)) % 360.0
    faults = _bad_records(hs, tp, depth, len(pts) - outside_points, rng) if bad_records else {}
    return _dataset(time, names, lon, lat, depth, hs, tp, direction, faults, seed, start, years)


def _dataset(time, names, lon, lat, depth, hs, tp, direction, faults, seed, start, years) -> xr.Dataset:
    dims = ("point", "time")
    ds = xr.Dataset(
        {"hs": (dims, hs.astype(np.float32), {"standard_name": "sea_surface_wave_significant_height",
                                              "units": "m", "long_name": "Hm0 (SYNTHETIC)"}),
         "tp": (dims, tp.astype(np.float32), {
             "standard_name": "sea_surface_wave_period_at_variance_spectral_density_maximum",
             "units": "s", "long_name": "Tp (SYNTHETIC)"}),
         "direction": (dims, direction.astype(np.float32), {
             "standard_name": "sea_surface_wave_from_direction", "units": "degree"}),
         "depth": ("point", depth, {"standard_name": "sea_floor_depth_below_sea_surface", "units": "m"}),
         "point_id": ("point", names.astype(str), {"cf_role": "timeseries_id"})},
        coords={"time": ("time", time, {"standard_name": "time"}), "lon": ("point", lon, {"standard_name": "longitude",
                                                               "units": "degrees_east"}),
                "lat": ("point", lat, {"standard_name": "latitude", "units": "degrees_north"})},
        attrs={"title": "SYNTHETIC demonstration wave hindcast, southern Caspian ports (NOT real data)",
               "synthetic": "yes", "Conventions": "CF-1.8", "featureType": "timeSeries",
               "source": f"oswec_ros.site.synthetic, seed {seed}, start {start}, {years} years hourly",
               "comment": "Parameterised from published bulk figures (mean Hs ~1 m, November peak, "
                          "Tp ~4 s, south-west > south-east); per-port splits, directions, depths "
                          "and the stochastic model are assumptions. See docs/site.md.",
               "injected_faults": "; ".join(f"{k}: {v}" for k, v in faults.items()) or "none"})
    return ds


def encoding(ds: xr.Dataset, time_chunk: int = 8784) -> dict:
    """Compact NetCDF encoding: int16 packing (1 mm, 1 ms, 0.1 degree), zlib, point-wide chunks."""
    chunks = (ds.sizes["point"], min(time_chunk, ds.sizes["time"]))
    packed = {"dtype": "int16", "_FillValue": -32768, "zlib": True, "complevel": 6, "shuffle": True,
              "chunksizes": chunks}
    return {"hs": packed | {"scale_factor": 0.001}, "tp": packed | {"scale_factor": 0.001},
            "direction": packed | {"scale_factor": 0.1},
            "time": {"units": "hours since 1970-01-01", "dtype": "int32"}}


def write_hindcast(ds: xr.Dataset, path) -> None:
    """Write the synthetic hindcast as compressed NetCDF-4."""
    ds.to_netcdf(path, encoding=encoding(ds), engine="netcdf4")


def synthetic_title(path, fmt: str | None = None) -> str | None:
    """The title of a hindcast labelled synthetic (NetCDF attribute ``synthetic = yes``), else None."""
    path = Path(path)
    if fmt not in (None, "netcdf") or path.suffix.lower() not in (".nc", ".nc4"):
        return None
    try:
        with xr.open_dataset(path) as ds:
            return ds.attrs.get("title", "synthetic data") if ds.attrs.get("synthetic") == "yes" else None
    except (OSError, ValueError):
        return None  # the reader reports the real problem
