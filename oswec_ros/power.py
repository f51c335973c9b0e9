"""Absorbed power, energy, incident wave power, capture width and capture factor.

Sign convention, the one used everywhere in oswec_ros: the PTO torque
``M_pto`` [N m] acts on the flap, and the absorbed power is

    P = -M_pto * theta'   [W],  > 0 when the PTO absorbs energy

(a damper ``M_pto = -c theta'`` absorbs ``c theta'^2``).

Incident power: the energy flux per metre of crest ``J = sum_j rho g a_j^2 c_g(w_j) / 2``
[W/m] of the wave components in the flap's water depth (``rho g a^2 c_g / 2``
for a regular wave of amplitude a); ``J W`` [W] over the flap width W. The
capture width is ``P_mean / J`` [m], the capture factor ``P_mean / (J W)`` [-].
The study also reports a per-time-step capture factor ``P(t_k) / (J W)``:
that series oscillates at twice the wave frequency (in regular waves between
0 and about twice its mean) and includes the ramp-up, so its plain average
over a whole run is lower than the steady capture factor, which uses the mean
power after the ramp only.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit
from scipy.integrate import cumulative_trapezoid

from .waves import WaveField, group_velocity

DAYS_PER_YEAR = 365.25                 # [d] mean (Julian) year
HOURS_PER_YEAR = 24.0 * DAYS_PER_YEAR  # [h] 8766 h, the year of annual energy (IEC TS 62600-100)
SECONDS_PER_HOUR = 3600.0


def absorbed_power(torque_pto, pitch_rate):
    """P = -M_pto theta' [W] from the PTO torque on the flap [N m] and the pitch rate [rad/s]."""
    return -np.asarray(torque_pto) * np.asarray(pitch_rate)


def incident_energy_flux(wave: WaveField, *, water_depth: float, rho: float, g: float) -> float:
    """Incident energy flux per metre of crest J [W/m] in ``water_depth`` [m].

    ``rho`` [kg/m^3], ``g`` [m/s^2]: give the values the hydro data were computed with.
    """
    if not (water_depth > 0):
        raise ValueError(f"water depth must be > 0 [m], got {water_depth!r}")
    a, w = np.asarray(wave.amplitude, float), np.asarray(wave.omega, float)
    return float(np.sum(0.5 * rho * g * a**2 * group_velocity(w, water_depth, g)))


def capture_width(mean_power: float, flux: float) -> float:
    """Capture width P_mean / J [m]; NaN when there is no incident energy."""
    return mean_power / flux if flux > 0 else math.nan


def capture_factor(mean_power: float, flux: float, width: float) -> float:
    """Capture factor P_mean / (J W) [-] (W [m] the flap width)."""
    return capture_width(mean_power, flux) / width


def cumulative_energy(t, power):
    """Absorbed energy since t[0] [J] at each time (trapezoidal rule)."""
    return cumulative_trapezoid(power, t, initial=0.0)


def running_mean(t, power):
    """Mean absorbed power since t[0] [W] at each time (the first value: the power itself)."""
    t, power = np.asarray(t, float), np.asarray(power, float)
    elapsed = t - t[0]
    e = cumulative_energy(t, power)
    return np.divide(e, elapsed, out=power.astype(float).copy(), where=elapsed > 0)


class PowerMeter:
    """Incremental power statistics (the power node's): trapezoidal energy and running mean.

    Gives the same numbers as :func:`cumulative_energy` / :func:`running_mean`
    on the same samples (to round-off).
    """

    def __init__(self):
        self.t0 = self.t = self.power = None
        self.energy = 0.0

    def update(self, t: float, power: float) -> tuple[float, float]:
        """Add the sample ``power`` [W] at ``t`` [s]; returns (running mean [W], energy [J])."""
        if self.t is None:
            self.t0 = t
        else:
            if not t > self.t:
                raise ValueError(f"power samples must come in increasing time order (got t = {t} after {self.t})")
            self.energy += 0.5 * (t - self.t) * (power + self.power)
        self.t, self.power = t, power
        return self.mean, self.energy

    @property
    def mean(self) -> float:
        """Running mean power [W] since the first sample."""
        if self.t is None:
            return math.nan
        return self.energy / (self.t - self.t0) if self.t > self.t0 else self.power


@dataclass(frozen=True)
class PowerReading:
    """The power meter at one step (what ``/power`` carries). Absorbed power > 0.

    power [W]: instantaneous absorbed power; power_mean [W]: running mean since t = 0;
    energy [J]: absorbed since t = 0; energy_flux [W/m]: incident wave energy flux;
    capture_width [m] = power_mean / energy_flux; capture_factor [-] = capture_width / flap width.
    """

    power: float
    power_mean: float
    energy: float
    energy_flux: float
    capture_width: float
    capture_factor: float


def meter_reading(meter: PowerMeter, t: float, power: float, *, flux: float, width: float) -> PowerReading:
    """Add ``power`` [W] at ``t`` [s] to ``meter``; the reading, with incident ``flux`` [W/m] and
    flap ``width`` [m]."""
    mean, energy = meter.update(t, power)
    return PowerReading(power=power, power_mean=mean, energy=energy, energy_flux=flux,
                        capture_width=capture_width(mean, flux), capture_factor=capture_factor(mean, flux, width))


@dataclass(frozen=True)
class PowerSummary:
    """Power figures of one run; means over the analysis window [window_start, window_end] [s]."""

    mean_power: float                   # mean absorbed power in the window [W]
    energy: float                       # absorbed energy in the window [J]
    energy_total: float                 # absorbed energy over the whole run [J]
    energy_flux: float                  # incident energy flux J [W/m]
    incident_power: float               # J x flap width [W]
    capture_width: float                # mean_power / J [m]
    capture_factor: float               # mean_power / (J x width) [-]
    capture_factor_series_mean: float   # the study's: mean of P(t_k) / (J W) over all steps [-]
    window_start: float                 # [s]
    window_end: float                   # [s]

    def to_dict(self) -> dict:
        return asdict(self)


def summarize(t, power, *, flux: float, width: float, window_start: float) -> PowerSummary:
    """Power summary of a run: ``t`` [s] ascending, absorbed ``power`` [W], ``flux`` J [W/m], ``width`` [m].

    The window starts at ``window_start`` [s] (normally the end of the ramp).
    """
    t, power = np.asarray(t, float), np.asarray(power, float)
    if t.shape != power.shape or t.ndim != 1 or t.size == 0:
        raise ValueError(f"t and power must be 1-D arrays of one length > 0, got shapes {t.shape} and {power.shape}")
    start = int(np.searchsorted(t, window_start - 1e-9 * max(1.0, abs(window_start))))
    if t.size - start < 2:
        _check_ascending(t)
        raise ValueError(f"the analysis window from {window_start} s holds fewer than 2 samples "
                         f"(the run ends at {t[-1]} s): run longer or start the window earlier")
    energy, energy_total, power_sum, ascending = _power_sums(t, power, start)
    if not ascending:
        _check_ascending(t)
    mean = float(energy / (t[-1] - t[start]))
    incident = float(flux * width)
    return PowerSummary(
        mean_power=mean, energy=energy, energy_total=energy_total, energy_flux=flux,
        incident_power=incident, capture_width=capture_width(mean, flux),
        capture_factor=capture_factor(mean, flux, width),
        capture_factor_series_mean=float(power_sum / power.size / incident) if incident > 0 else math.nan,
        window_start=float(t[start]), window_end=float(t[-1]),
    )


def _check_ascending(t) -> None:
    late = np.flatnonzero(~(np.diff(t) >= 0))  # (NaN too)
    if late.size:
        raise ValueError(f"the times of a power series must be ascending numbers: t[{late[0] + 1}] = "
                         f"{t[late[0] + 1]} s follows t[{late[0]}] = {t[late[0]]} s")


@njit(cache=True)
def max_abs(x) -> float:
    """max |x|, NaN if any x is NaN: one pass over a strided column of a run's rows, no copy."""
    largest = 0.0
    for v in x:
        a = abs(v)
        if a != a:
            return math.nan
        largest = max(largest, a)
    return largest


@njit(cache=True)
def _power_sums(t, power, start):
    """(trapezoid of power over t[start:] [J], over all of t [J], sum of power [W], whether t ascends),
    one pass over the two series (strided columns of a run's rows need no copies)."""
    energy = 0.0
    before = 0.0
    total = power[0]
    ascending = True
    for i in range(1, t.shape[0]):
        area = 0.5 * (t[i] - t[i - 1]) * (power[i] + power[i - 1])
        if i > start:
            energy += area
        else:
            before += area
        total += power[i]
        ascending &= t[i] >= t[i - 1]
    return energy, before + energy, total, ascending
