"""IEC TS 62600-100 matrices over Hm0 x Te bins, and the mean annual energy production.

A port's sea states (the hindcast records of its most energetic point, after the
site package's QC) fall into bins of at most 0.5 m in Hm0 and 1.0 s in Te, the
widths the standard asks for. Bins are half open, ``[lower, upper)``.

occurrence      fraction of the records in the bin [-] (records are equally spaced in
                time, so this is the fraction of time); ``hours_per_year`` = 8766 h x it
energy_flux     mean wave energy flux J of the bin's records [W/m] (finite depth,
                :func:`oswec_ros.site.energy_flux`)
capture width   L = P / J of each simulated run [m]; the capture width matrix holds
                its mean, standard deviation (sample, ddof = 1), count, min and max
                over the runs of a bin (:func:`seed_statistics`)
mean power      P_ij = L_ij J_ij [W]: the capture width matrix times the site's flux
                matrix, as the standard combines them
MAEP            8766 h x sum_ij occurrence_ij P_ij, over the occupied bins only.

Empty bins (no record) carry NaN and ``record_count`` 0; they are skipped, never
counted as zero power. An occupied bin without a power makes the MAEP NaN, not a
smaller sum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..config import SitesConfig
from ..power import HOURS_PER_YEAR, SECONDS_PER_HOUR
from ..progress import Progress

MAX_HM0_BIN = 0.5             # [m] widest Hm0 bin the standard allows
MAX_TE_BIN = 1.0              # [s] widest Te bin the standard allows
BIN_DIMS = ("hm0", "te")


class AepError(ValueError):
    """The data cannot give power matrices or an annual energy (no records, bad bins, ...)."""


# ------------------------------------------------------------------- bins
@dataclass(frozen=True)
class Bins:
    """Hm0 and Te bin edges [m], [s], increasing and equally spaced."""

    hm0_edges: np.ndarray
    te_edges: np.ndarray

    @classmethod
    def covering(cls, hm0, te, *, hm0_width: float = MAX_HM0_BIN, te_width: float = MAX_TE_BIN) -> "Bins":
        """Bins of ``hm0_width`` [m] from 0 and ``te_width`` [s] from a multiple of it, covering the records."""
        if not (0 < hm0_width <= MAX_HM0_BIN):
            raise AepError(f"Hm0 bin width must be in (0, {MAX_HM0_BIN}] m (IEC TS 62600-100), got {hm0_width!r}")
        if not (0 < te_width <= MAX_TE_BIN):
            raise AepError(f"Te bin width must be in (0, {MAX_TE_BIN}] s (IEC TS 62600-100), got {te_width!r}")
        hm0, te = np.asarray(hm0, float), np.asarray(te, float)
        if hm0.size == 0:
            raise AepError("no sea-state records to bin")
        te0 = math.floor(te.min() / te_width) * te_width
        return cls(_edges(0.0, hm0.max(), hm0_width), _edges(te0, te.max(), te_width))

    @property
    def hm0(self) -> np.ndarray:
        """Bin centres [m]."""
        return 0.5 * (self.hm0_edges[1:] + self.hm0_edges[:-1])

    @property
    def te(self) -> np.ndarray:
        """Bin centres [s]."""
        return 0.5 * (self.te_edges[1:] + self.te_edges[:-1])

    def index(self, hm0, te) -> tuple[np.ndarray, np.ndarray]:
        """Bin indices (i_hm0, i_te) of records; -1 outside the bins."""
        return _bin_index(self.hm0_edges, hm0), _bin_index(self.te_edges, te)


def _edges(start: float, top: float, width: float) -> np.ndarray:
    n = int(math.floor((top - start) / width + 1e-9)) + 1  # the top record lies inside the last bin
    return start + width * np.arange(n + 1)


def _bin_index(edges: np.ndarray, x) -> np.ndarray:
    i = np.searchsorted(edges, np.asarray(x, float), side="right") - 1
    return np.where((i >= 0) & (i < edges.size - 1), i, -1)


# ---------------------------------------------------------------- records
@dataclass(frozen=True)
class SeaStateRecords:
    """QC-passed sea states of one point: Hm0 [m], Te and Tp [s], J [W/m] per record."""

    hm0: np.ndarray
    te: np.ndarray
    tp: np.ndarray
    energy_flux: np.ndarray
    depth: float          # the point's water depth [m]
    rho: float            # [kg/m^3]
    g: float              # [m/s^2]
    site: str = ""
    point_id: str = ""
    source: str = ""
    spectrum: str = "pm"
    gamma: float = 3.3
    synthetic: bool = False
    n_dropped: int = 0    # records of the point dropped by QC

    def __post_init__(self):
        n = np.shape(self.hm0)
        for name in ("te", "tp", "energy_flux"):
            if np.shape(getattr(self, name)) != n:
                raise AepError(f"sea-state records: {name} has {np.shape(getattr(self, name))} values, hm0 has {n}")
        values = np.concatenate([np.ravel(getattr(self, k)) for k in ("hm0", "te", "tp", "energy_flux")])
        if not np.all(np.isfinite(values)):
            raise AepError("sea-state records hold NaN or infinite values: QC them first")
        if np.any(np.asarray(self.hm0) < 0) or np.any(np.asarray(self.te) <= 0):
            raise AepError("sea-state records need Hm0 >= 0 m and Te > 0 s")
        if not (self.depth > 0 and math.isfinite(self.depth)):
            raise AepError(f"{self.site or 'sea-state records'}: the point needs a finite water depth [m], "
                           f"got {self.depth!r} (give the hindcast a depth, e.g. --depth)")


def port_records(hindcast, site: str, *, fmt: str | None = None, sites: SitesConfig | None = None,
                 reader_options: dict | None = None, spectrum: str = "pm", gamma: float = 3.3,
                 outlier_sigma: float | None = 5.0, progress: Progress | None = None) -> SeaStateRecords:
    """The QC-passed records of ``site``'s most energetic point in a hindcast file.

    The point comes from the site assessment (:func:`oswec_ros.site.assess_file`,
    same QC options); its records are read again and pass the same tests
    (:func:`oswec_ros.site.qc.point_qc_codes`: the QC codes and the outlier test on ln H
    against the point's own statistics). Records without Hm0 (individual heights) are not
    sea states and are dropped. Te = alpha Tp where only Tp is given.
    """
    from ..config import load_sites
    from ..site import assess_file, iter_hindcast
    from ..site.energy import energy_flux, periods
    from ..site.qc import point_qc_codes, record_height
    from ..site.synthetic import synthetic_title

    sites = sites or load_sites()
    name = sites.site(site).name
    opts = reader_options or {}
    assessment = assess_file(hindcast, fmt, sites, reader_options=opts, spectrum=spectrum, gamma=gamma,
                             outlier_sigma=outlier_sigma, progress=progress)
    row = assessment.summary.set_index("port").loc[name]
    if row["note"]:
        raise AepError(f"{hindcast}: port {name} has {row['note']}")
    point = str(row["point_id"])
    cols = _point_columns(iter_hindcast(hindcast, fmt, columns=None, **opts), point)
    height = record_height(cols["hs"], cols["h"])
    codes = point_qc_codes(height, cols["tp"], cols["te"], cols["depth"], sites.g, outlier_sigma)
    keep = (codes == 0) & np.isfinite(cols["hs"])
    if not keep.any():
        raise AepError(f"{hindcast}: point {point} of {name} has no record with Hm0 that passes QC")
    tp, te = periods(cols["tp"][keep], cols["te"][keep], spectrum, gamma)
    hm0, depth = cols["hs"][keep], cols["depth"][keep]
    point_depth = float(row["depth"])
    depth = np.where(np.isfinite(depth), depth, point_depth)
    flux = energy_flux(hm0, tp, depth, rho=sites.rho, g=sites.g, spectrum=spectrum, gamma=gamma)
    return SeaStateRecords(hm0=hm0, te=te, tp=tp, energy_flux=flux, depth=point_depth, rho=sites.rho,
                           g=sites.g, site=name, point_id=point, source=str(hindcast), spectrum=spectrum,
                           gamma=gamma, synthetic=bool(synthetic_title(hindcast, fmt)),
                           n_dropped=int(keep.size - np.count_nonzero(keep)))


def _point_columns(chunks, point: str) -> dict[str, np.ndarray]:
    names = ("hs", "h", "tp", "te", "depth")
    parts = {k: [] for k in names}
    for chunk in chunks:
        sel = (chunk["point_id"] == point).to_numpy()
        for k in names:
            parts[k].append(chunk[k].to_numpy()[sel])
    return {k: np.concatenate(v) for k, v in parts.items()}


# ---------------------------------------------------------------- matrices
def _bin_coords(bins: Bins) -> dict:
    return {
        "hm0": ("hm0", bins.hm0, {"units": "m", "long_name": "Hm0 bin centre"}),
        "te": ("te", bins.te, {"units": "s", "long_name": "Te bin centre"}),
        "hm0_lower": ("hm0", bins.hm0_edges[:-1], {"units": "m"}),
        "hm0_upper": ("hm0", bins.hm0_edges[1:], {"units": "m"}),
        "te_lower": ("te", bins.te_edges[:-1], {"units": "s"}),
        "te_upper": ("te", bins.te_edges[1:], {"units": "s"}),
    }


def occurrence_matrix(records: SeaStateRecords, bins: Bins) -> xr.Dataset:
    """Occurrence, hours per year, record count, mean J, mean Hm0 and Te per bin (dims hm0, te).

    Every record must fall in a bin (use :meth:`Bins.covering`).
    """
    i, j = bins.index(records.hm0, records.te)
    if np.any(i < 0) or np.any(j < 0):
        raise AepError(f"{np.count_nonzero((i < 0) | (j < 0))} records lie outside the bins")
    shape = (bins.hm0.size, bins.te.size)
    flat = np.ravel_multi_index((i, j), shape)

    def per_bin(weights=None):
        return np.bincount(flat, weights, minlength=math.prod(shape)).reshape(shape)

    count = per_bin()
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = {k: np.where(count > 0, per_bin(getattr(records, k)) / count, np.nan)
                for k in ("energy_flux", "hm0", "te")}
    occurrence = count / count.sum()
    return xr.Dataset(
        {"record_count": (BIN_DIMS, count.astype(np.int64), {"units": "1", "long_name": "records in the bin"}),
         "occurrence": (BIN_DIMS, occurrence, {"units": "1", "long_name": "fraction of the time in the bin"}),
         "hours_per_year": (BIN_DIMS, occurrence * HOURS_PER_YEAR, {"units": "h"}),
         "energy_flux": (BIN_DIMS, mean["energy_flux"], {"units": "W/m",
                                                         "long_name": "mean wave energy flux J of the bin's records"}),
         "record_hm0_mean": (BIN_DIMS, mean["hm0"], {"units": "m"}),
         "record_te_mean": (BIN_DIMS, mean["te"], {"units": "s"})},
        coords=_bin_coords(bins),
    )


def seed_statistics(values: xr.DataArray, dim: str = "seed") -> xr.Dataset:
    """mean, std (sample, ddof = 1; NaN below 2 values), count, min and max over ``dim``, NaN-aware."""
    count = values.count(dim)
    return xr.Dataset({
        "mean": values.mean(dim),
        "std": values.std(dim, ddof=1).where(count >= 2),
        "count": count,
        "min": values.min(dim),
        "max": values.max(dim),
    })


def _occupied_sum(occurrence: xr.DataArray, values: xr.DataArray) -> xr.DataArray:
    """sum over the occupied bins of occurrence x values; NaN where an occupied bin has no value."""
    occupied = occurrence > 0
    missing = (occupied & values.isnull()).any(BIN_DIMS)
    return (occurrence * values).where(occupied, 0.0).sum(BIN_DIMS).where(~missing)


def mean_power_matrix(capture_width: xr.DataArray, energy_flux: xr.DataArray) -> xr.DataArray:
    """P_ij = L_ij J_ij [W] from the capture width [m] and the site's flux matrix [W/m]."""
    return (capture_width * energy_flux).assign_attrs(units="W", long_name="mean absorbed power")


def annual_energy(occurrence: xr.DataArray, mean_power: xr.DataArray) -> xr.DataArray:
    """MAEP = 8766 h x sum occurrence P over the occupied bins [J].

    Empty bins are skipped; an occupied bin without a power makes the MAEP NaN
    (it is never skipped, which would count it as zero).
    """
    seconds = HOURS_PER_YEAR * SECONDS_PER_HOUR
    return (seconds * _occupied_sum(occurrence, mean_power)).assign_attrs(
        units="J", long_name="mean annual energy production")


def annual_energy_uncertainty(occurrence: xr.DataArray, energy_flux: xr.DataArray,
                              capture_width_std: xr.DataArray, count: xr.DataArray) -> xr.DataArray:
    """Standard uncertainty of the MAEP from the seed spread [J].

    Each bin's mean capture width has the standard error std / sqrt(count); the
    bins are independent, so their contributions occurrence x J x error add in
    quadrature. NaN when a bin has a single run (no spread to estimate).
    """
    sem = capture_width_std / np.sqrt(count)
    seconds = HOURS_PER_YEAR * SECONDS_PER_HOUR
    occupied = occurrence > 0
    term = (occurrence * energy_flux * sem) ** 2
    unknown = (occupied & term.isnull()).any(BIN_DIMS)
    total = seconds * np.sqrt(term.where(occupied, 0.0).sum(BIN_DIMS))
    return total.where(~unknown).assign_attrs(units="J", long_name="standard uncertainty of the MAEP "
                                                                   "from the seed spread")
