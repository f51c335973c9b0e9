"""Read WAMIT ``.1`` files (added mass and radiation damping), for validation.

Format (WAMIT v7 numeric output): one line per (period, I, J):
``PER I J A(I,J)/rho B(I,J)/(rho*omega)`` with ``PER = 0`` for infinite
frequency and ``PER = -1`` for zero frequency (those lines have no B).
Length scale 1 m assumed (as in WEC-Sim's ``oswec.1``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def read_wamit_1(path, *, rho: float = 1000.0) -> dict:
    """Dimensional coefficients: ``omega`` (n,) ascending [rad/s], ``A`` and ``B``
    (n, m, m) [SI], ``A_inf`` and ``A_zero`` (m, m); modes numbered from 0."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such WAMIT file")
    rows = []
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) not in (4, 5):
            continue
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            continue
        rows.append(vals + [np.nan] * (5 - len(vals)))
    if not rows:
        raise ValueError(f"{path}: no coefficient lines")
    arr = np.asarray(rows)
    nmode = int(max(arr[:, 1].max(), arr[:, 2].max()))
    per = arr[:, 0]
    finite = per > 0
    periods = np.unique(per[finite])
    w = 2 * np.pi / periods
    order = np.argsort(w)
    w, periods = w[order], periods[order]
    index = {p: k for k, p in enumerate(periods)}
    a = np.zeros((len(w), nmode, nmode))
    b = np.zeros_like(a)
    a_inf = np.zeros((nmode, nmode))
    a_zero = np.zeros((nmode, nmode))
    for p, i, j, abar, bbar in arr:
        i, j = int(i) - 1, int(j) - 1
        if p > 0:
            k = index[p]
            a[k, i, j] = rho * abar
            b[k, i, j] = rho * w[k] * bbar
        elif p == 0:
            a_inf[i, j] = rho * abar
        else:
            a_zero[i, j] = rho * abar
    return {"omega": w, "A": a, "B": b, "A_inf": a_inf, "A_zero": a_zero}


def to_hinge(m: np.ndarray, lever: float, *, surge: int = 0, pitch: int = 4) -> np.ndarray:
    """Pitch about a hinge ``lever`` below the body origin: ``M55 + 2 d M15 + d^2 M11``
    (``m`` (..., n, n); symmetric part of the surge-pitch coupling)."""
    return (m[..., pitch, pitch] + lever * (m[..., surge, pitch] + m[..., pitch, surge])
            + lever ** 2 * m[..., surge, surge])
