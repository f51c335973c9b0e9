"""The WEC control competition's evaluation criterion (WECCCOMP), per sea and over the seas (no ROS).

The competition (Ringwood et al., "The wave energy converter control competition (WECCCOMP):
overview", OMAE 2019, run on a model of the Wavestar float) scores a controller in each sea state
n by

    EC_n = P_n / (2 + X_n / X_max + F_n / F_max - P_n / PA_n)           [W]

- ``P_n``: the mean *electrical* power [W]: the absorbed power ``P(t)`` (> 0 absorbed, the
  convention of :mod:`oswec_ros.power`) through a PTO of efficiency ``eta``, applied
  asymmetrically: ``eta P`` when the PTO absorbs, ``P / eta`` when it supplies power (reactive
  power is bought back with the same losses);
- ``PA_n``: the mean of the absolute electrical power [W], so ``P_n / PA_n`` is 1 for a passive
  PTO and smaller the more power flows back and forth;
- ``X_n``, ``F_n``: the 95th percentiles of |pitch| [rad] and |PTO torque| [N m] over the scored
  window, against the limits ``X_max`` (stroke) and ``F_max`` (torque).

A passive controller that stays well inside its limits scores about P_n; one that uses its
whole stroke and torque, or lots of reactive power, pays for it. The final score is the mean of
EC_n over the seas (:func:`final_score`), as the competition averaged its six.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the competition's PTO efficiency [-]
DEFAULT_EFFICIENCY = 0.7


@dataclass(frozen=True)
class Criterion:
    """One sea's evaluation criterion and its parts. Powers [W], pitch [rad], torque [N m]."""

    electrical_power: float    # P_n: mean electrical power
    mean_abs_power: float      # PA_n: mean |electrical power|
    pitch_p95: float           # X_n
    torque_p95: float          # F_n
    denominator: float         # 2 + X_n/X_max + F_n/F_max - P_n/PA_n [-]
    value: float               # EC_n [W]


def electrical_power(absorbed: np.ndarray, efficiency: float = DEFAULT_EFFICIENCY) -> np.ndarray:
    """Electrical power [W] of absorbed power [W] (> 0 absorbed) through a PTO of ``efficiency``."""
    if not 0 < efficiency <= 1:
        raise ValueError(f"PTO efficiency must be in (0, 1], got {efficiency!r}")
    p = np.asarray(absorbed, float)
    return np.where(p >= 0, efficiency * p, p / efficiency)


def criterion(absorbed, pitch, torque, *, stroke_limit: float, torque_limit: float,
              efficiency: float = DEFAULT_EFFICIENCY) -> Criterion:
    """EC_n of one sea's scored window: absorbed power [W], pitch [rad], PTO torque [N m] per step,
    against ``stroke_limit`` [rad] and ``torque_limit`` [N m] (both finite: the competition's
    normalisation needs them)."""
    if not (math.isfinite(stroke_limit) and stroke_limit > 0 and math.isfinite(torque_limit) and torque_limit > 0):
        raise ValueError(f"the WECCCOMP criterion needs finite limits > 0, got stroke {stroke_limit!r} rad, "
                         f"torque {torque_limit!r} N m")
    pe = electrical_power(absorbed, efficiency)
    p_mean, p_abs = float(np.mean(pe)), float(np.mean(np.abs(pe)))
    x95, f95 = float(np.percentile(np.abs(pitch), 95)), float(np.percentile(np.abs(torque), 95))
    ratio = p_mean / p_abs if p_abs > 0 else 0.0  # no power at all: no reactive flow either
    denominator = 2 + x95 / stroke_limit + f95 / torque_limit - ratio
    return Criterion(p_mean, p_abs, x95, f95, denominator, p_mean / denominator)


def final_score(values) -> float:
    """The competition's final score [W]: the mean of the seas' EC_n [W]."""
    values = list(values)
    if not values:
        raise ValueError("no sea to score")
    return float(np.mean(values))
