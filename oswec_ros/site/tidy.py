"""The tidy table every hindcast reader yields, chunk by chunk.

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
"""

from __future__ import annotations

import numpy as np
import pandas as pd

NUMERIC = ["lon", "lat", "x", "y", "depth", "hs", "h", "tp", "te", "tm", "direction"]
COLUMNS = ["time", *NUMERIC, "source", "point_id"]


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
