"""Port selection and quality control of hindcast records.

Each record inside a port's box gets one QC code: 0 (kept) or the first
failing reason of :data:`REASONS`, in that order, so every dropped record is
counted once under one reason:

missing        no height, or neither Tp nor Te
non_physical   negative height, height above :data:`HEIGHT_MAX`, period <= 0 or
               above :data:`PERIOD_MAX`, depth <= 0 or above :data:`DEPTH_MAX`, any value
               infinite
too_steep      H / L > 1/7 (Miche's deep-water breaking limit), L the linear
               wavelength at Tp in the record's depth
depth_limited  H > 0.78 d (McCowan's depth-limited breaking index)
outlier        ln H more than ``outlier_sigma`` standard deviations above the
               point's mean of ln H (upper tail only: calm is not an error);
               the point statistics come from a first pass over the file, over
               the point's valid heights (0 <= H <= HEIGHT_MAX)

The site assessment streams these statistics over chunks; :func:`point_qc_codes`
applies the same tests to one point's records held at once (the AEP's sea states).
"""

from __future__ import annotations

import numpy as np

from ..config import SitesConfig
from ..waves import wave_number

REASONS = ("missing", "non_physical", "too_steep", "depth_limited", "outlier")
HEIGHT_MAX = 25.0   # [m] above the largest Hs ever measured (~20 m, North Atlantic)
PERIOD_MAX = 40.0   # [s] longer than any wind-sea or swell peak period
DEPTH_MAX = 11000.0  # [m] deeper than the deepest ocean trench (~10,935 m)
BREAKING_STEEPNESS = 1.0 / 7.0
DEPTH_LIMIT = 0.78
LOG_FLOOR = 0.01    # [m] heights below are taken as 1 cm in ln H (calm records)
MIN_RECORDS_FOR_OUTLIERS = 30  # fewer valid heights at a point: no outlier test there


def port_index(lon, lat, sites: SitesConfig) -> np.ndarray:
    """Index of the first site whose box holds each record, -1 outside every box."""
    lon, lat = np.asarray(lon, float), np.asarray(lat, float)
    port = np.full(lon.shape, -1, dtype=np.int16)
    for i, site in reversed(list(enumerate(sites.sites))):
        port[site.box.contains(lon, lat)] = i
    return port


def record_height(hs, h):
    """The record's height [m]: Hm0 when given, else the individual height."""
    return np.where(np.isnan(hs), h, hs)


def qc_codes(height, tp, te, depth, g: float) -> np.ndarray:
    """QC code per record (0 = kept, i + 1 = REASONS[i]) for all tests but the outlier test.

    height [m], tp and te [s] (NaN where absent; at least one is needed),
    depth [m] (NaN = unknown: deep-water wavelength, no depth-limit test).
    """
    height, tp, te, depth = (np.asarray(v, float) for v in (height, tp, te, depth))
    code = np.zeros(height.shape, dtype=np.uint8)
    with np.errstate(invalid="ignore"):
        missing = np.isnan(height) | (np.isnan(tp) & np.isnan(te))
        bad = ((height < 0) | (height > HEIGHT_MAX) | (tp <= 0) | (te <= 0) | (tp > PERIOD_MAX)
               | (te > PERIOD_MAX) | (depth <= 0) | (depth > DEPTH_MAX))
        ok = ~(missing | bad)
        # Tp where known, else Te (a longer Tp only lowers the steepness: conservative)
        period = np.where(np.isnan(tp), te, tp)
        steep = ok & _too_steep(np.where(ok, height, 0.0), np.where(ok, period, 1.0),
                                np.where(np.isnan(depth) | ~ok, np.inf, depth), g)
        shallow = ok & (height > DEPTH_LIMIT * depth)
    for i, mask in enumerate((missing, bad, steep, shallow)):
        code[(code == 0) & mask] = i + 1
    return code


def _too_steep(height, period, depth, g: float) -> np.ndarray:
    """H > L / 7 with the linear wavelength L at ``period`` in ``depth``.

    L = L0 tanh(k d) >= L0 tanh(k0 d) (k >= k0 = w^2 / g), so only the records
    above that cheap bound need the dispersion relation solved.
    """
    l0 = g * period**2 / (2.0 * np.pi)
    candidate = np.flatnonzero(height > BREAKING_STEEPNESS * l0 * np.tanh(2.0 * np.pi / l0 * depth))
    steep = np.zeros(height.shape, dtype=bool)
    k = wave_number(2.0 * np.pi / period[candidate], depth[candidate], g)
    steep[candidate] = height[candidate] > BREAKING_STEEPNESS * 2.0 * np.pi / k
    return steep


def log_height(height):
    """ln of the height with calm records floored at :data:`LOG_FLOOR` [ln m]."""
    return np.log(np.maximum(height, LOG_FLOOR))


def outlier_mask(height, mean_log, std_log, sigma: float) -> np.ndarray:
    """Records whose ln H exceeds the point's mean + sigma std (per-record mean and std)."""
    return log_height(height) > mean_log + sigma * std_log


def valid_height(height) -> np.ndarray:
    """Heights that enter a point's ln H statistics: 0 <= H <= HEIGHT_MAX [m]."""
    with np.errstate(invalid="ignore"):
        return (height >= 0) & (height <= HEIGHT_MAX)


def outlier_statistics(n, sum_log, sum_log2) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation of ln H [ln m] per point from the count ``n`` of valid heights
    and the sums of ln H and (ln H)^2; the deviation is infinite (no outlier test) at points with
    fewer than :data:`MIN_RECORDS_FOR_OUTLIERS` valid heights."""
    n = np.asarray(n, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = sum_log / n
        std = np.sqrt(np.maximum(sum_log2 / n - mean**2, 0.0))
    std = np.where(n >= MIN_RECORDS_FOR_OUTLIERS, std, np.inf)
    return np.nan_to_num(mean), std


def point_qc_codes(height, tp, te, depth, g: float, outlier_sigma: float | None) -> np.ndarray:
    """QC code per record of one point (every test, the outlier test against the point's own
    ln H statistics unless ``outlier_sigma`` is None); arguments as in :func:`qc_codes`."""
    height = np.asarray(height, float)
    code = qc_codes(height, tp, te, depth, g)
    if outlier_sigma is not None:
        lh = log_height(height[valid_height(height)])
        mean, std = outlier_statistics(lh.size, lh.sum(), (lh * lh).sum())
        code[(code == 0) & outlier_mask(height, mean, std, outlier_sigma)] = len(REASONS)
    return code
