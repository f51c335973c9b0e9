"""Readers of wave hindcasts and measurements into one tidy table, chunk by chunk.

Every reader is a generator of pandas DataFrames with the columns of
:data:`COLUMNS` (one row per record, missing values NaN):

=========  =====================================================================
time       datetime64[ns], UTC, naive
lon, lat   geographic position [degrees east / north] (NaN for cartesian SWAN)
x, y       cartesian position [m] (SWAN cartesian grids only)
depth      still-water depth [m]
hs         significant wave height Hm0 [m] (spectral, 4 sqrt(m0))
h          individual wave height [m] (when the source gives heights, not Hs)
tp         peak period Tp [s]
te         energy period Te = m_{-1} / m0 [s]
tm         mean period as the source defines it (SWAN Tm01, NDBC APD) [s]
direction  mean wave direction, coming from, clockwise from north [degrees]
source     format name (categorical)
point_id   point label (categorical): a station id, a grid id or "lon,lat"
=========  =====================================================================

Chunks hold at most ``chunk_size`` records, so memory does not grow with
the file. Errors name the file and, where it can be known, the line.
"""

from __future__ import annotations

import codecs

from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pandas as pd

NUMERIC = ["lon", "lat", "x", "y", "depth", "hs", "h", "tp", "te", "tm", "direction"]
COLUMNS = ["time", *NUMERIC, "source", "point_id"]
DEFAULT_CHUNK = 500_000


class HindcastError(ValueError):
    """A hindcast file is missing, malformed or lacks the columns it needs."""


# ---------------------------------------------------------------- tidy frame
def _point_labels(lon, lat, x, y):
    """Integer point codes and their labels from coordinates (rounded to 1e-5)."""
    geo = np.isfinite(lon).any()
    a, b = (lon, lat) if geo else (x, y)
    if not (np.isfinite(a).any() and np.isfinite(b).any()):
        return np.zeros(len(a), dtype=np.int64), ["point"]
    keys = np.column_stack([np.round(a, 5), np.round(b, 5)])
    uniq, codes = np.unique(keys, axis=0, return_inverse=True)
    fmt = "{:.4f},{:.4f}" if geo else "x={:g},y={:g}"
    return codes.ravel(), [fmt.format(u, v) for u, v in uniq]


def tidy(n: int, source: str, point_id=None, **cols) -> pd.DataFrame:
    """A tidy chunk of ``n`` records; absent numeric columns become NaN.

    ``point_id`` is an array of labels, a (codes, labels) pair, or None (labels
    from the coordinates).
    """
    unknown = set(cols) - set(NUMERIC) - {"time"}
    if unknown:
        raise ValueError(f"unknown tidy columns {sorted(unknown)}")
    # one float block, filled in place: pandas keeps it without consolidation copies
    block = np.empty((len(NUMERIC), n))
    for j, c in enumerate(NUMERIC):
        v = cols.get(c)
        block[j] = np.nan if v is None else np.asarray(v, dtype=float)
    frame = pd.DataFrame(block.T, columns=NUMERIC, copy=False)
    if point_id is None:
        point_id = _point_labels(block[0], block[1], block[2], block[3])
    if isinstance(point_id, tuple):
        codes, labels = point_id
        pid = pd.Categorical.from_codes(np.broadcast_to(codes, (n,)), categories=labels)
    else:
        pid = pd.Categorical(np.broadcast_to(np.asarray(point_id, dtype=object), (n,)))
    time = cols.get("time")
    time = (np.full(n, np.datetime64("NaT"), dtype="datetime64[ns]") if time is None
            else np.asarray(time).astype("datetime64[ns]", copy=False))
    frame.insert(0, "time", time)
    frame["source"] = pd.Categorical.from_codes(np.zeros(n, dtype=np.int8), categories=[source])
    frame["point_id"] = pid
    return frame


def _check_file(path: Path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise HindcastError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise HindcastError(f"{path}: empty file")
    return path


def _check_text_file(path: Path, sniff: int = 65536) -> Path:
    """:func:`_check_file`, and the start of the file must be UTF-8 text without NUL bytes."""
    path = _check_file(path)
    with open(path, "rb") as f:
        head = f.read(sniff)
    nul = head.find(b"\0")
    try:
        codecs.getincrementaldecoder("utf-8")().decode(head, final=len(head) < sniff)
    except UnicodeDecodeError as e:
        nul = e.start if nul < 0 else min(nul, e.start)
    if nul >= 0:
        raise HindcastError(f"{path}: byte {nul}: not a text file (binary data); a text hindcast "
                            f"(SWAN, NDBC, WPTO, CSV) is UTF-8, a binary one is NetCDF (--format netcdf)")
    return path


def _locate(path: Path, token: str, skip: int = 0) -> str:
    """'line N' of the first field equal to ``token`` (for error messages)."""
    with open(path, errors="replace") as f:
        for i, line in enumerate(f, start=1):
            if i > skip and token in line.replace(",", " ").split():
                return f"line {i}"
    return "somewhere"


def _text_chunks(path: Path, skip_header: int, **kwargs) -> Iterator[tuple[int, pd.DataFrame]]:
    """pandas text chunks with the file line of each chunk's first row; clear errors."""
    line = skip_header + 1
    try:
        for chunk in pd.read_csv(path, **kwargs):
            yield line, chunk
            line += len(chunk)
    except ValueError as e:
        msg = str(e)
        token = msg.rsplit(":", 1)[-1].strip().strip("'\"") if "could not convert" in msg else ""
        where = _locate(path, token, skip_header) if token else f"after line {line}"
        raise HindcastError(f"{path}: {where}: {msg}") from None
    except pd.errors.ParserError as e:
        raise HindcastError(f"{path}: malformed table after line {line}: {e}") from None
    except UnicodeDecodeError as e:
        raise HindcastError(f"{path}: after line {line}: not UTF-8 text (binary data?): {e.reason}") from None


def _require_complete(path: Path, chunk: pd.DataFrame, first_line: int) -> None:
    """A row with fewer fields than the header (a truncated file) is an error."""
    short = chunk.isna().to_numpy().any(axis=1)
    if short.any():
        i = int(np.flatnonzero(short)[0])
        raise HindcastError(f"{path}: line {first_line + i}: fewer fields than the header "
                            f"(truncated file?)")


# ----------------------------------------------------------------------- SWAN
# SWAN TABLE output quantities -> tidy columns (SWAN user manual, BLOCK/TABLE keywords)
SWAN_NAMES = {"xp": "x", "yp": "y", "hsig": "hs", "hswell": None, "dir": "direction",
              "rtpeak": "tp", "tpsmoo": "tp", "tm01": "tm", "tm_10": "te", "depth": "depth",
              "time": "time"}
SWAN_EXCEPTION = -9.0  # SWAN writes exception values (dry or undefined points) as <= -9


def _swan_header(path: Path) -> tuple[list[str], list[str], int]:
    """Column names, units and number of header lines of a SWAN TABLE file."""
    names, units, n = [], [], 0
    with open(path, errors="replace") as f:
        for line in f:
            if not line.startswith("%"):
                break
            n += 1
            tokens = line[1:].split()
            if tokens and tokens[0].startswith("["):
                units = tokens
            elif tokens and tokens[0].lower() in SWAN_NAMES:
                names = tokens
    if not names:
        raise HindcastError(f"{path}: no SWAN TABLE header (a '%' line naming Xp, Yp, Hsig, ...); "
                            "write the table with the HEADER option")
    return names, units, n


def read_swan(path, *, chunk_size: int = DEFAULT_CHUNK, depth: float | None = None,
              **_) -> Iterator[pd.DataFrame]:
    """SWAN TABLE output (HEADER option). Xp/Yp are lon/lat when their unit is
    [degr] (spherical runs), else cartesian x/y [m]. Exception values become NaN.
    ``depth`` [m] fills a missing Depth column."""
    path = _check_text_file(path)
    names, units, n_header = _swan_header(path)
    spherical = len(units) > 0 and units[0].strip("[]").lower().startswith("deg")
    dtype = {c: (str if c.lower() == "time" else float) for c in names}
    for first, chunk in _text_chunks(path, n_header, sep=r"\s+", comment="%", header=None,
                                     names=names, dtype=dtype, chunksize=chunk_size):
        _require_complete(path, chunk, first)
        cols = {}
        for name in names:
            key = SWAN_NAMES.get(name.lower())
            if key is None:
                continue
            v = chunk[name]
            if key == "time":
                cols["time"] = pd.to_datetime(v, format="%Y%m%d.%H%M%S").to_numpy()
                continue
            v = v.to_numpy(float)
            cols[key] = np.where(v <= SWAN_EXCEPTION, np.nan, v)
        if spherical:
            cols["lon"], cols["lat"] = cols.pop("x"), cols.pop("y")
        cols.setdefault("depth", np.nan if depth is None else depth)
        yield tidy(len(chunk), "swan", **cols)


# ----------------------------------------------------------------------- NDBC
# NDBC stdmet missing markers: "MM" (realtime files) and 99/999 (historical files)
NDBC_MISSING = {"WVHT": [99.0], "DPD": [99.0], "APD": [99.0], "MWD": [999.0]}


def read_ndbc(path, *, chunk_size: int = DEFAULT_CHUNK, lon: float | None = None,
              lat: float | None = None, depth: float | None = None, point_id: str | None = None,
              **_) -> Iterator[pd.DataFrame]:
    """An NDBC standard meteorological file (realtime or historical layout).

    WVHT -> hs, DPD -> tp, APD -> tm, MWD -> direction; 'MM' and 99/999 are
    missing. The file has no position: give ``lon``, ``lat``, ``depth`` and
    ``point_id`` (the station) from the station's metadata.
    """
    path = _check_text_file(path)
    with open(path, errors="replace") as f:
        header = f.readline().lstrip("#").split()
        second = f.readline()
    if "WVHT" not in header:
        raise HindcastError(f"{path}: not an NDBC stdmet file (no WVHT column in the first line)")
    n_header = 2 if second.startswith("#") else 1
    year = "YY" if "YY" in header else "YYYY"
    minute = ["mm"] if "mm" in header else []
    use = [year, "MM", "DD", "hh", *minute, "WVHT", "DPD", "APD", "MWD"]
    for first, chunk in _text_chunks(path, n_header, sep=r"\s+", header=None, names=header,
                                     skiprows=n_header, usecols=use, na_values=["MM"],
                                     dtype={c: float for c in use}, chunksize=chunk_size):
        for col, bad in NDBC_MISSING.items():
            chunk[col] = chunk[col].where(~chunk[col].isin(bad))
        stamp = chunk[[year, "MM", "DD", "hh", *minute]]
        if stamp.isna().to_numpy().any():
            i = int(np.flatnonzero(stamp.isna().to_numpy().any(axis=1))[0])
            raise HindcastError(f"{path}: line {first + i}: incomplete date/time (truncated file?)")
        years = stamp[year].to_numpy(int)
        years = np.where(years < 100, years + 1900, years)  # two-digit years of pre-1999 files
        time = pd.to_datetime(dict(year=years, month=stamp["MM"], day=stamp["DD"], hour=stamp["hh"],
                                   minute=stamp[minute[0]] if minute else 0))
        yield tidy(len(chunk), "ndbc", point_id=point_id or path.stem, time=time.to_numpy(),
                   lon=lon, lat=lat, depth=depth, hs=chunk["WVHT"], tp=chunk["DPD"],
                   tm=chunk["APD"], direction=chunk["MWD"])


# ----------------------------------------------------------------------- WPTO
WPTO_NAMES = {"significant_wave_height": "hs", "peak_period": "tp", "energy_period": "te",
              "mean_absolute_period": "tm", "mean_wave_direction": "direction"}


def _wpto_meta(path: Path, meta: Path | None) -> pd.DataFrame:
    meta = Path(meta) if meta else path.with_name(path.stem + "_meta.csv")
    if not meta.is_file():
        raise HindcastError(f"{path}: WPTO meta file {meta} not found (it holds latitude, "
                            "longitude, water_depth); pass it explicitly")
    m = pd.read_csv(meta, index_col=0)
    missing = {"latitude", "longitude", "water_depth"} - set(m.columns)
    if missing:
        raise HindcastError(f"{meta}: missing meta columns {sorted(missing)}")
    return m


def read_wpto(path, *, chunk_size: int = DEFAULT_CHUNK, meta: str | Path | None = None,
              **_) -> Iterator[pd.DataFrame]:
    """A WPTO US wave hindcast CSV (MHKiT's ``request_wpto_point_data`` layout):
    columns ``<quantity>_<i>`` for location i, positions in ``<stem>_meta.csv``."""
    path = _check_text_file(path)
    m = _wpto_meta(path, meta)
    header = pd.read_csv(path, nrows=0).columns
    if "time_index" not in header:
        raise HindcastError(f"{path}: not a WPTO CSV (no time_index column)")
    locations = sorted({c.rsplit("_", 1)[1] for c in header if c.rsplit("_", 1)[0] in WPTO_NAMES})
    if not locations:
        raise HindcastError(f"{path}: no WPTO wave columns ({', '.join(WPTO_NAMES)} + _<i>)")
    for i in locations:
        if int(i) not in m.index:
            raise HindcastError(f"{path}: location {i} has no row in the meta file")
    for _, chunk in _text_chunks(path, 1, chunksize=max(1, chunk_size // len(locations))):
        time = pd.to_datetime(chunk["time_index"], utc=True).dt.tz_localize(None).to_numpy()
        for i in locations:
            row = m.loc[int(i)]
            cols = {key: chunk[f"{name}_{i}"] for name, key in WPTO_NAMES.items()
                    if f"{name}_{i}" in chunk}
            pid = str(int(row["gid"])) if "gid" in row else f"location {i}"
            yield tidy(len(chunk), "wpto", point_id=pid, time=time, lon=row["longitude"],
                       lat=row["latitude"], depth=row["water_depth"], **cols)


# -------------------------------------------------------------------- generic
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
    path = _check_text_file(path)
    mapping = _csv_mapping(path, _csv_header(path))
    numeric = {mapping[k]: float for k in NUMERIC if k in mapping}
    if "point_id" in mapping:
        numeric[mapping["point_id"]] = str
    for first, chunk in _text_chunks(path, 1, comment="#", usecols=list(mapping.values()),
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

    path = _check_file(path)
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


READERS: dict[str, Callable[..., Iterator[pd.DataFrame]]] = {
    "swan": read_swan, "ndbc": read_ndbc, "wpto": read_wpto, "csv": read_csv, "netcdf": read_netcdf,
}


def guess_format(path) -> str:
    """Format from the file name and first line: netcdf, wpto, ndbc, swan or csv."""
    path = _check_file(path)
    if path.suffix.lower() in (".nc", ".nc4", ".cdf"):
        return "netcdf"
    with open(path, "rb") as f:
        head = f.read(4)
    if head[:3] == b"CDF" or head == b"\x89HDF":
        return "netcdf"
    with open(path, errors="replace") as f:
        first = f.readline()
    if first.startswith("%"):
        return "swan"
    if first.startswith("#YY") or first.startswith("YYYY"):
        return "ndbc"
    if first.startswith("time_index") and "significant_wave_height_" in first:
        return "wpto"
    return "csv"


def iter_hindcast(path, fmt: str | None = None, **kwargs) -> Iterator[pd.DataFrame]:
    """Tidy chunks of a hindcast file; ``fmt`` one of :data:`READERS` or None (guess)."""
    fmt = fmt or guess_format(path)
    if fmt not in READERS:
        raise HindcastError(f"unknown hindcast format {fmt!r}; known: {', '.join(READERS)}")
    return READERS[fmt](path, **kwargs)


def read_hindcast(path, fmt: str | None = None, **kwargs) -> pd.DataFrame:
    """The whole hindcast as one tidy table (small files; big ones: iterate)."""
    chunks = list(iter_hindcast(path, fmt, **kwargs))
    if len(chunks) == 1:
        return chunks[0]
    frame = pd.concat(chunks, ignore_index=True)
    return frame.astype({"source": "category", "point_id": "category"})
