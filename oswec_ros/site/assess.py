"""The site assessment pass: hindcast chunks -> port selection -> QC -> statistics.

Streaming: the per-point (and per point-year) sums are the only state, so
memory does not grow with the file. With the outlier test on, the file is
read twice (pass 1: each point's mean and spread of ln H; pass 2: everything).

Statistics per point (IEC TS 62600-101 names):
Hm0   mean significant wave height of the kept records [m]; for sources of
      individual heights, Hs = sqrt(2) Hrms, Hrms = sqrt(mean H^2) (Rayleigh)
Te    mean energy period [s]; Te = alpha Tp when only Tp is given, alpha the
      spectral shape's Te/Tp (PM: 0.857, JONSWAP 3.3: 0.903)
Tp    mean peak period [s] (Tp = Te / alpha when only Te is given)
J     mean omnidirectional wave power [W/m], finite depth, per record;
      J_deep the deep-water check rho g^2 Hm0^2 Te / (64 pi)
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np
import pandas as pd

from ..config import SitesConfig
from ..progress import Progress, report
from ..waves import energy_period_factor
from .energy import energy_flux, energy_flux_deep, periods
from .qc import (REASONS, log_height, outlier_mask, outlier_statistics, port_index, qc_codes, record_height,
                 valid_height)

HEIGHT_COLUMNS = ("hs", "h")
POINT_SUMS = ("n_box", "n_used", *(f"drop_{r}" for r in REASONS), "n_hs", "hs", "h2",
              "te", "tp", "j", "j_deep", "depth", "n_depth", "n_log", "log", "log2")
YEAR_SUMS = ("n", "hs", "te", "tp", "j")
UNITS = {"lon": "degrees_east", "lat": "degrees_north", "depth": "m", "Hm0": "m", "Hrms": "m",
         "Te": "s", "Tp": "s", "J": "W/m", "J_deep": "W/m"}


class AssessmentError(ValueError):
    """The hindcast cannot be assessed for these sites (e.g. no record in any box)."""


class _Points:
    """Per-point sums, indexed by point label in order of first appearance."""

    def __init__(self):
        self.index: dict[str, int] = {}
        self.info: list[tuple[str, int, float, float]] = []   # label, port, lon, lat
        self.sums = {k: np.zeros(0) for k in POINT_SUMS}
        self.years: dict[tuple[int, int], np.ndarray] = {}

    def global_index(self, labels, codes, port, lon, lat) -> np.ndarray:
        """Global point index of each record (codes into the chunk's ``labels``)."""
        first = np.full(len(labels), -1, dtype=np.int64)
        first[codes[::-1]] = np.arange(codes.size - 1, -1, -1)  # first record of each code
        lookup = np.full(len(labels), -1, dtype=np.int64)
        for c in np.flatnonzero(first >= 0):
            label, i = str(labels[c]), first[c]
            if label not in self.index:
                self.index[label] = len(self.info)
                self.info.append((label, int(port[i]), float(lon[i]), float(lat[i])))
            lookup[c] = self.index[label]
        n = len(self.info)
        for k, v in self.sums.items():
            if v.size < n:
                self.sums[k] = np.concatenate([v, np.zeros(n - v.size)])
        return lookup[codes]

    def add(self, name: str, idx, weights=None) -> None:
        self.sums[name] += np.bincount(idx, weights, minlength=self.sums[name].size)

    def add_years(self, idx, year, values: dict[str, np.ndarray]) -> None:
        if idx.size == 0:
            return
        y0 = int(year.min())
        n_years = int(year.max()) - y0 + 1
        key = idx * n_years + (year - y0)
        size = len(self.info) * n_years
        cols = [np.bincount(key, minlength=size)] + [np.bincount(key, values[k], minlength=size)
                                                     for k in YEAR_SUMS[1:]]
        for k in np.flatnonzero(cols[0]):
            pk = (int(k // n_years), int(k % n_years) + y0)
            self.years[pk] = self.years.get(pk, 0.0) + np.array([c[k] for c in cols])


@dataclass
class _Records:
    """The in-box records of one chunk, as arrays."""

    idx: np.ndarray
    height: np.ndarray
    is_hs: np.ndarray
    tp: np.ndarray
    te: np.ndarray
    depth: np.ndarray
    time: np.ndarray
    code: np.ndarray


def _select(chunk: pd.DataFrame, sites: SitesConfig, points: _Points, columns):
    """In-box records of ``chunk``: their global point index and ``columns`` as arrays."""
    lon, lat = chunk["lon"].to_numpy(), chunk["lat"].to_numpy()
    port = port_index(lon, lat, sites)
    inside = port >= 0
    pid = chunk["point_id"].array
    codes, port, lon, lat, *cols = _kept(inside, np.asarray(pid.codes), port, lon, lat,
                                         *(chunk[c].to_numpy() for c in columns))
    idx = points.global_index(pid.categories, codes, port, lon, lat)
    return idx, dict(zip(columns, cols)), int(inside.size - np.count_nonzero(inside))


def _heights_in_box(chunk: pd.DataFrame, sites: SitesConfig, points: _Points):
    idx, col, _ = _select(chunk, sites, points, HEIGHT_COLUMNS)
    return idx, record_height(col["hs"], col["h"])


def _in_box(chunk: pd.DataFrame, sites: SitesConfig, points: _Points, g: float) -> tuple[_Records, int]:
    """Records of ``chunk`` inside a port box with their QC codes; and the count outside."""
    idx, col, outside = _select(chunk, sites, points, ("hs", "h", "tp", "te", "depth", "time"))
    height = record_height(col["hs"], col["h"])
    code = qc_codes(height, col["tp"], col["te"], col["depth"], g)
    rec = _Records(idx, height, ~np.isnan(col["hs"]), col["tp"], col["te"], col["depth"],
                   col["time"], code)
    return rec, outside


def _outlier_statistics(points: _Points) -> tuple[np.ndarray, np.ndarray]:
    s = points.sums
    return outlier_statistics(s["n_log"], s["log"], s["log2"])


def _kept(mask: np.ndarray, *arrays):
    """The arrays at ``mask`` (no copies when every record is kept)."""
    return arrays if mask.all() else tuple(a[mask] for a in arrays)


def _accumulate(rec: _Records, points: _Points, *, rho, g, spectrum, gamma, outliers) -> None:
    if outliers is not None:
        mean, std, sigma = outliers
        out = (rec.code == 0) & outlier_mask(rec.height, mean[rec.idx], std[rec.idx], sigma)
        rec.code[out] = len(REASONS)
    # one bincount for the used and dropped counts: key = point * (1 + reasons) + code
    n_codes = 1 + len(REASONS)
    counts = np.bincount(rec.idx * n_codes + rec.code, minlength=len(points.info) * n_codes)
    counts = counts.reshape(-1, n_codes)
    points.sums["n_used"] += counts[:, 0]
    points.sums["n_box"] += counts.sum(axis=1)
    for i, reason in enumerate(REASONS):
        points.sums[f"drop_{reason}"] += counts[:, i + 1]
    idx, height, is_hs, tp, te, depth, time = _kept(rec.code == 0, rec.idx, rec.height, rec.is_hs,
                                                    rec.tp, rec.te, rec.depth, rec.time)
    tp, te = periods(tp, te, spectrum, gamma)
    all_hs = bool(is_hs.all())
    j = energy_flux(height, tp, depth, rho=rho, g=g, spectrum=spectrum, gamma=gamma)
    j_deep = energy_flux_deep(height, te, rho=rho, g=g)
    if not all_hs:  # individual heights: their J comes from the point's Hs at the end
        j, j_deep = np.where(is_hs, j, 0.0), np.where(is_hs, j_deep, 0.0)
        points.add("h2", idx, np.where(is_hs, 0.0, height**2))
    points.add("n_hs", idx, None if all_hs else is_hs)
    points.add("hs", idx, height if all_hs else np.where(is_hs, height, 0.0))
    for name, v in (("te", te), ("tp", tp), ("j", j), ("j_deep", j_deep)):
        points.add(name, idx, v)
    has_depth = np.isfinite(depth)
    points.add("depth", idx, np.where(has_depth, depth, 0.0))
    points.add("n_depth", idx, has_depth)
    timed = ~np.isnat(time) & is_hs
    idx, time, height, te, tp, j = _kept(timed, idx, time, height, te, tp, j)
    year = time.astype("datetime64[Y]").astype(np.int64) + 1970
    points.add_years(idx, year, {"hs": height, "te": te, "tp": tp, "j": j})


def _point_table(points: _Points, sites: SitesConfig, *, rho, g, spectrum, gamma) -> pd.DataFrame:
    s = points.sums
    info = pd.DataFrame(points.info, columns=["point_id", "port", "lon", "lat"])
    info["port"] = [sites.sites[p].name for p in info["port"]]
    with np.errstate(invalid="ignore", divide="ignore"):
        n_h = s["n_used"] - s["n_hs"]
        hrms = np.sqrt(s["h2"] / n_h)
        hm0 = np.where(s["n_hs"] > 0, s["hs"] / s["n_hs"], np.sqrt(2.0) * hrms)
        te, tp = s["te"] / s["n_used"], s["tp"] / s["n_used"]
        depth = np.where(s["n_depth"] > 0, s["depth"] / s["n_depth"], np.nan)
        # individual-height sources: J of the point's Hs and mean periods (no per-record Hm0)
        j = np.where(s["n_hs"] > 0, s["j"] / s["n_hs"],
                     energy_flux(hm0, tp, depth, rho=rho, g=g, spectrum=spectrum, gamma=gamma))
        j_deep = np.where(s["n_hs"] > 0, s["j_deep"] / s["n_hs"], energy_flux_deep(hm0, te, rho=rho, g=g))
    table = info.assign(depth=depth, Hm0=hm0, Hrms=hrms, Te=te, Tp=tp, J=j, J_deep=j_deep,
                        n_box=s["n_box"].astype(int), n_used=s["n_used"].astype(int))
    drops = {f"drop_{r}": s[f"drop_{r}"].astype(int) for r in REASONS}
    table = table.assign(n_dropped=sum(drops.values()), **drops)
    return table


def _year_table(points: _Points) -> pd.DataFrame:
    rows = []
    for (i, year), (n, hs, te, tp, j) in sorted(points.years.items()):
        label, port, lon, lat = points.info[i]
        rows.append((label, year, int(n), hs / n, te / n, tp / n, j / n))
    return pd.DataFrame(rows, columns=["point_id", "year", "n_used", "Hm0", "Te", "Tp", "J"])


def _port_summary(table: pd.DataFrame, sites: SitesConfig) -> pd.DataFrame:
    """One row per port: its most energetic point, with the port's record counts."""
    rows = []
    for site in sites.sites:
        pts = table[table["port"] == site.name]
        counts = {"n_points": len(pts), "n_box": int(pts["n_box"].sum()),
                  "n_used": int(pts["n_used"].sum()), "n_dropped": int(pts["n_dropped"].sum()),
                  **{f"drop_{r}": int(pts[f"drop_{r}"].sum()) for r in REASONS}}
        used = pts[pts["n_used"] > 0]
        if used.empty:
            best = dict.fromkeys(["point_id", "lon", "lat", "depth", "Hm0", "Te", "Tp", "J",
                                  "J_deep", "point_n_used"], np.nan)
            best["note"] = "no points in the box" if pts.empty else "every record dropped by QC"
        else:
            b = used.loc[used["J"].idxmax()]
            best = {k: b[k] for k in ("point_id", "lon", "lat", "depth", "Hm0", "Te", "Tp", "J", "J_deep")}
            best |= {"point_n_used": int(b["n_used"]), "note": ""}
        rows.append({"port": site.name, **best, **counts})
    return pd.DataFrame(rows)


def _progress(chunks: Iterable[pd.DataFrame], label: str, progress: Progress | None) -> Iterator[pd.DataFrame]:
    """The chunks, reporting the records read (total unknown) to ``progress``."""
    done = 0
    report(progress, done, None, label)
    for chunk in chunks:
        yield chunk
        done += len(chunk)
        report(progress, done, None, label)


@dataclass
class Assessment:
    """Result of :func:`assess` (every table with the units of :data:`UNITS`).

    points   per point: port, point_id, lon, lat, depth, Hm0, Hrms, Te, Tp, J, J_deep,
             records in the box / used / dropped, drops per QC reason
    annual   per point and year: n_used, Hm0, Te, Tp, J
    summary  per port: the point with the highest mean J and the port's counts
    meta     spectrum, Te/Tp factor, rho, g, outlier test, records read and outside
    """

    points: pd.DataFrame
    annual: pd.DataFrame
    summary: pd.DataFrame
    meta: dict = field(default_factory=dict)

    def write(self, out_dir) -> list[Path]:
        """points.csv, annual.csv, summary.csv and summary.json into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for name, table in (("points", self.points), ("annual", self.annual), ("summary", self.summary)):
            paths.append(out / f"{name}.csv")
            table.to_csv(paths[-1], index=False, float_format="%.6g")
        doc = {"meta": self.meta, "units": UNITS,
               "ports": json.loads(self.summary.to_json(orient="records", double_precision=6))}
        paths.append(out / "summary.json")
        paths[-1].write_text(json.dumps(doc, indent=2))
        return paths


def assess(open_chunks: Callable[[], Iterable[pd.DataFrame]], sites: SitesConfig, *,
           spectrum: str = "pm", gamma: float = 3.3, outlier_sigma: float | None = 5.0,
           progress: Progress | None = None, source: str = "") -> Assessment:
    """Assess a hindcast for the ports of ``sites`` (rho, g from the sites file).

    ``open_chunks(columns)`` returns a fresh iterator of tidy chunks; ``columns``
    None means all, else the tidy columns needed (others may be left NaN). It is
    called twice when ``outlier_sigma`` is set: pass 1 gathers each point's mean
    and spread of ln H over its valid heights (0 <= H <= HEIGHT_MAX), pass 2
    does the rest. ``spectrum``/``gamma``: the shape used for J
    and Te/Tp. ``progress`` (:mod:`oswec_ros.progress`): the records read in each pass.
    Raises :class:`AssessmentError` when no record lies in any box.
    """
    rho, g = sites.rho, sites.g
    points = _Points()
    outliers = None
    if outlier_sigma is not None:
        # pass 1 needs the heights only (readers that can, load nothing else)
        for chunk in _progress(open_chunks(HEIGHT_COLUMNS), "QC pass 1 (outlier statistics)", progress):
            idx, height = _heights_in_box(chunk, sites, points)
            ok = valid_height(height)
            lh = log_height(height[ok])
            idx = idx[ok]
            points.add("n_log", idx)
            points.add("log", idx, lh)
            points.add("log2", idx, lh * lh)
        outliers = (*_outlier_statistics(points), outlier_sigma)
    n_read = n_out = 0
    geo = False
    for chunk in _progress(open_chunks(None), "assessing records", progress):
        n_read += len(chunk)
        geo = geo or bool(chunk["lon"].notna().any())
        rec, outside = _in_box(chunk, sites, points, g)
        n_out += outside
        _accumulate(rec, points, rho=rho, g=g, spectrum=spectrum, gamma=gamma, outliers=outliers)
    if n_read == n_out:
        why = ("the records have no geographic coordinates (a cartesian SWAN grid, or an NDBC "
               "file without --lon/--lat)" if not geo else "check the coordinates against the boxes")
        raise AssessmentError(f"{source or 'hindcast'}: none of its {n_read} records lies in a port box "
                              f"({', '.join(s.name for s in sites.sites)}): {why}")
    table = _point_table(points, sites, rho=rho, g=g, spectrum=spectrum, gamma=gamma)
    meta = {"source": str(source), "spectrum": spectrum, "gamma": gamma if spectrum == "jonswap" else None,
            "te_over_tp": energy_period_factor(spectrum, gamma), "rho": rho, "g": g,
            "outlier_sigma": outlier_sigma, "qc_reasons": list(REASONS), "records_read": n_read,
            "records_outside_boxes": n_out, "records_in_boxes": n_read - n_out}
    return Assessment(points=table, annual=_year_table(points), summary=_port_summary(table, sites),
                      meta=meta)
