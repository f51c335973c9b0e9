"""Generic formats as tidy chunks: a CSV with a header row, a NetCDF with CF standard names."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd

from .chunks import DEFAULT_CHUNK, HindcastError, check_file, check_text_file, text_chunks
from .tidy import NUMERIC, tidy


# ------------------------------------------------------------------------ CSV
CSV_ALIASES = {
    "time": ("time", "datetime", "date", "time_index", "timestamp"),
    "lon": ("lon", "longitude"), "lat": ("lat", "latitude"),
    "depth": ("depth", "water_depth", "d"),
    "hs": ("hs", "hm0", "hsig", "swh", "significant_wave_height"),
    "h": ("h", "height", "wave_height"),
    "tp": ("tp", "peak_period"), "te": ("te", "energy_period", "tm_10", "tm-10"),
    "tm": ("tm", "tm01", "tm02", "mean_period"),
    "direction": ("direction", "dir", "mwd", "mean_wave_direction"),
    "point_id": ("point_id", "point", "station", "gid", "id"),
}


def _csv_header(path: Path):
    """The column names of a CSV's header row; HindcastError when there is none."""
    try:
        return pd.read_csv(path, nrows=0, comment="#").columns
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise HindcastError(f"{path}: line 1: no readable CSV header row: {e}") from None


def _csv_mapping(path: Path, header) -> dict[str, str]:
    lower = {c.strip().lower(): c for c in header}
    mapping = {key: lower[a] for key, alts in CSV_ALIASES.items() for a in alts if a in lower}
    if not ({"hs", "h"} & set(mapping)) or not ({"tp", "te"} & set(mapping)):
        raise HindcastError(
            f"{path}: a wave CSV needs a height column ({', '.join(CSV_ALIASES['hs'] + CSV_ALIASES['h'])}) "
            f"and a period column ({', '.join(CSV_ALIASES['tp'] + CSV_ALIASES['te'])}); "
            f"found {', '.join(map(str, header))}")
    return mapping


def read_csv(path, *, chunk_size: int = DEFAULT_CHUNK, depth: float | None = None,
             **_) -> Iterator[pd.DataFrame]:
    """A generic CSV with a header row; column names are matched case-insensitively
    against :data:`CSV_ALIASES` (SI units: m, s, degrees). Empty fields, NaN
    and MM are missing values."""
    path = check_text_file(path)
    mapping = _csv_mapping(path, _csv_header(path))
    numeric = {mapping[k]: float for k in NUMERIC if k in mapping}
    if "point_id" in mapping:
        numeric[mapping["point_id"]] = str
    for first, chunk in text_chunks(path, 1, comment="#", usecols=list(mapping.values()),
                                    na_values=["MM", "NaN", "nan", "NA"], dtype=numeric,
                                    chunksize=chunk_size):
        cols = {k: chunk[c].to_numpy() for k, c in mapping.items() if k not in ("time", "point_id")}
        if "time" in mapping:
            try:
                cols["time"] = pd.to_datetime(chunk[mapping["time"]], utc=True).dt.tz_localize(None).to_numpy()
            except (ValueError, TypeError) as e:
                raise HindcastError(f"{path}: lines {first}-{first + len(chunk) - 1}: "
                                    f"unreadable time: {e}") from None
        if depth is not None and "depth" not in cols:
            cols["depth"] = depth
        pid = chunk[mapping["point_id"]].to_numpy(object) if "point_id" in mapping else None
        yield tidy(len(chunk), "csv", point_id=pid, **cols)


# --------------------------------------------------------------------- NetCDF
CF_NAMES = {
    "sea_surface_wave_significant_height": "hs",
    "sea_surface_wave_period_at_variance_spectral_density_maximum": "tp",
    "sea_surface_wave_mean_period_from_variance_spectral_density_inverse_frequency_moment": "te",
    "sea_surface_wave_mean_period_from_variance_spectral_density_first_frequency_moment": "tm",
    "sea_surface_wave_from_direction": "direction",
    "sea_floor_depth_below_sea_surface": "depth",
    "sea_floor_depth_below_mean_sea_level": "depth",
    "longitude": "lon", "latitude": "lat", "time": "time",
}


def _cf_variables(path: Path, ds) -> dict[str, str]:
    found = {}
    for name, var in ds.variables.items():
        key = CF_NAMES.get(var.attrs.get("standard_name", ""))
        if key and key not in found:
            found[key] = name
    if "time" not in found:  # CF also identifies time by its axis or its decoded type
        found.update({"time": n for n, v in ds.variables.items()
                      if v.attrs.get("axis") == "T" or np.issubdtype(v.dtype, np.datetime64)})
    for key in ("hs", "time"):
        if key not in found:
            want = [n for n, k in CF_NAMES.items() if k == key]
            raise HindcastError(f"{path}: no variable with standard_name {want[0]!r}; "
                                f"variables: {', '.join(map(str, ds.variables))}")
    if not ({"tp", "te"} & set(found)):
        raise HindcastError(f"{path}: no wave period variable (CF standard names for Tp or Te)")
    return found


def _point_dimension(path: Path, ds, found: dict[str, str]) -> str | None:
    tdim = ds[found["time"]].dims[0]
    dims = [d for d in ds[found["hs"]].dims if d != tdim]
    if len(dims) > 1:
        raise HindcastError(f"{path}: {found['hs']} has dims {ds[found['hs']].dims}; "
                            "expected (time,) or (time, point) in either order")
    return dims[0] if dims else None


def read_netcdf(path, *, chunk_size: int = DEFAULT_CHUNK, columns=None, **_) -> Iterator[pd.DataFrame]:
    """NetCDF with CF standard names: time series at one point (time) or many
    (point, time) / (time, point); lon, lat, depth per point or scalar. Point
    labels from a ``cf_role = timeseries_id`` variable, else the point index.
    ``columns``: load only these tidy columns (and the position); others are NaN."""
    import xarray as xr

    path = check_file(path)
    try:
        ds = xr.open_dataset(path, decode_timedelta=False)
    except (OSError, ValueError) as e:
        raise HindcastError(f"{path}: cannot open as NetCDF: {e}") from None
    with ds:
        found = _cf_variables(path, ds)
        tdim, pdim = ds[found["time"]].dims[0], _point_dimension(path, ds, found)
        n_points = ds.sizes[pdim] if pdim else 1
        ids = [n for n, v in ds.variables.items() if v.attrs.get("cf_role") == "timeseries_id"]
        labels = ([str(v) for v in ds[ids[0]].values] if ids
                  else [f"point {i}" for i in range(n_points)])
        static = {k: ds[found[k]].values for k in ("lon", "lat", "depth")
                  if k in found and tdim not in ds[found[k]].dims}
        step = max(1, chunk_size // n_points)
        time_chunk = (ds[found["hs"]].encoding.get("chunksizes") or [None])[-1]
        if time_chunk and step > time_chunk:  # whole file chunks: each is decompressed once
            step -= step % time_chunk
        for start in range(0, ds.sizes[tdim], step):
            part = ds.isel({tdim: slice(start, start + step)})
            nt = part.sizes[tdim]

            def values(key):
                arr = part[found[key]]
                arr = arr.transpose(tdim, pdim) if pdim and pdim in arr.dims else arr
                v = np.asarray(arr.values, dtype=float)
                return np.broadcast_to(v.reshape(nt, -1), (nt, n_points)).ravel()

            wanted = [k for k in found if columns is None or k in (*columns, "lon", "lat")]
            cols = {k: values(k) for k in wanted if k not in ("time", *static)}
            cols.update({k: np.tile(np.broadcast_to(v, (n_points,)), nt) for k, v in static.items()
                         if k in wanted})
            if "time" in wanted:
                cols["time"] = np.repeat(part[found["time"]].values, n_points)
            codes = np.tile(np.arange(n_points), nt)
            yield tidy(nt * n_points, "netcdf", point_id=(codes, labels), **cols)
