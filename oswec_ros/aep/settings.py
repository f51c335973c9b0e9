"""The settings of a design sweep: its runs and bins (:class:`AepSettings`), its widths and PTO dampings."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from ..waves import energy_period_factor
from .matrices import AepError

OPTIMAL = "optimal"


@dataclass(frozen=True)
class AepSettings:
    """Settings of the runs and bins (SI units)."""

    seeds: int = 3                 # runs per bin and design
    duration: float = 600.0        # simulated time per run [s]
    dt: float = 0.1                # time step [s]
    ramp_time: float = 100.0       # wave ramp [s]; the power window starts there
    spectrum: str = "pm"           # 'pm' or 'jonswap'
    gamma: float = 3.3             # JONSWAP peak enhancement [-]
    n_components: int = 500        # wave components per run
    base_seed: int = 0             # root of the per-bin wave seeds
    hm0_bin: float = 0.5           # [m]
    te_bin: float = 1.0            # [s]
    chunk_runs: int | None = None  # runs per Dask task (None: engine.chunk_size)

    def __post_init__(self):
        if self.seeds < 1:
            raise AepError(f"seeds must be >= 1, got {self.seeds}")
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise AepError(f"dt must be > 0 [s], got {self.dt!r}")
        n = round(self.duration / self.dt)
        if abs(n * self.dt - self.duration) > 1e-6 * self.dt:
            raise AepError(f"duration ({self.duration} s) must be a multiple of dt ({self.dt} s)")
        if not (0 <= self.ramp_time < self.duration - 10 * self.dt):
            raise AepError(f"the run ({self.duration} s) must outlast the ramp ({self.ramp_time} s) by at "
                           f"least 10 steps: the mean power is taken after the ramp")
        if self.spectrum not in ("pm", "jonswap"):
            raise AepError(f"spectrum must be 'pm' or 'jonswap', got {self.spectrum!r}")
        if self.n_components < 1 or self.base_seed < 0:
            raise AepError("n_components must be >= 1 and base_seed >= 0")
        if self.chunk_runs is not None and self.chunk_runs < 1:
            raise AepError(f"chunk_runs must be >= 1, got {self.chunk_runs}")

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.dt)

    @property
    def te_over_tp(self) -> float:
        return energy_period_factor(self.spectrum, self.gamma)

    def run_key(self) -> dict:
        """The settings that change a run's numbers (for the chunk keys)."""
        return {k: getattr(self, k) for k in ("duration", "dt", "ramp_time", "spectrum", "gamma", "n_components")}


def parse_dampings(values: str | Sequence) -> list:
    """PTO dampings: numbers [N m s/rad] > 0 or 'opt'/'optimal' (each bin's optimum), e.g. "opt,1e7"."""
    items = [v.strip() for v in values.split(",") if v.strip()] if isinstance(values, str) else list(values)
    out = []
    for v in items:
        if isinstance(v, str) and v.lower() in ("opt", OPTIMAL):
            out.append(OPTIMAL)
            continue
        try:
            c = float(v)
        except (TypeError, ValueError):
            raise AepError(f"damping {v!r} is neither a number [N m s/rad] nor 'opt'") from None
        if not (c > 0 and math.isfinite(c)):
            raise AepError(f"damping must be > 0 [N m s/rad], got {v!r}")
        out.append(c)
    if not out or len(set(out)) != len(out):
        raise AepError(f"dampings must be a non-empty list without repeats, got {items}")
    return out


def parse_widths(values: str | Sequence) -> list[float]:
    """Flap widths [m] > 0, e.g. "14,18,22"."""
    items = [v for v in values.split(",") if v.strip()] if isinstance(values, str) else list(values)
    try:
        widths = [float(v) for v in items]
    except ValueError:
        raise AepError(f"widths must be numbers [m], got {values!r}") from None
    if not widths or any(not (w > 0) for w in widths) or len(set(widths)) != len(widths):
        raise AepError(f"widths must be positive, without repeats, got {values!r}")
    return sorted(widths)


def damping_label(value) -> str:
    return OPTIMAL if value == OPTIMAL else f"{value:.4g}"
