"""The record of one twin run: the step outputs, the fault counters, the summary (no ROS).

The flap-dynamics node appends each :class:`oswec_ros.dynamics.StepOutput` and
counts what went wrong (fallback, late, stale or rejected commands); the
summary uses the same power figures as a headless run
(:func:`oswec_ros.chain.result_from_rows`), so a lockstep twin run and
:func:`oswec_ros.chain.simulate` report the same numbers.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from operator import attrgetter

import numpy as np

from .chain import RunSummary, result_from_rows, validity_note
from .dynamics import OUTPUT_FIELDS, StepOutput
from .hydro.coefficients import HingeHydro
from .pto import Limits
from .waves import WaveField

FAULTS = ("fallback", "late", "stale", "rejected", "refused")  # refused: the run was ended (why: examples)
_KEEP_DETAILS = 5  # first few details of each fault kind, for the summary


@dataclass(frozen=True)
class TwinSummary:
    """A twin run: the physics summary plus how the run went."""

    run: RunSummary
    mode: str                        # 'lockstep' | 'realtime'
    complete: bool                   # all steps done (False after Ctrl-C or a failure)
    steps: int                       # steps done [-]
    wall_time: float                 # [s]
    steps_per_second: float          # [1/s]
    faults: dict                     # kind -> count
    fault_examples: dict             # kind -> first few details
    jitter_p50: float = math.nan     # realtime step jitter, median |actual - dt| [s]
    jitter_p99: float = math.nan     # [s]
    jitter_max: float = math.nan     # [s]
    run_id: str = ""                 # the run's id (its messages carry it)
    foreign: dict = field(default_factory=dict)  # topic -> messages of another run, ignored
    # an array run: ``run`` is flap 1's; here every flap's {"position": [x, y] [m], "run": its
    # RunSummary dict, "faults": its counts}, and the array's total mean absorbed power [W]
    flaps: list = field(default_factory=list)
    total_mean_power: float = math.nan

    def as_dict(self) -> dict:
        d = asdict(self)
        d["run"] = self.run.to_dict()
        return d

    def text(self) -> str:
        return summary_text(self.as_dict())


def array_twin_summary(flaps: list[TwinSummary], positions) -> TwinSummary:
    """An array run's summary from each flap's (same run, mode, steps, wall time): faults summed,
    examples pooled, every flap's figures under ``flaps``."""
    first = flaps[0]
    kinds = list(first.faults)  # a live run's FAULTS, a bag's no_command
    faults = {k: sum(f.faults[k] for f in flaps) for k in kinds}
    examples = {k: [e for f in flaps for e in f.fault_examples.get(k, [])][:_KEEP_DETAILS] for k in kinds}
    per_flap = [{"position": [float(v) for v in xy], "run": f.run.to_dict(), "faults": dict(f.faults)}
                for f, xy in zip(flaps, positions)]
    total = float(sum(f.run.power.mean_power for f in flaps))
    return replace(first, faults=faults, fault_examples=examples, flaps=per_flap, total_mean_power=total)


def _power_lines(r: dict) -> list[str]:
    note = validity_note(r)
    return [
        f"  mean absorbed power {r['mean_power'] / 1e3:.4g} kW over {r['window_start']:.0f}-"
        f"{r['window_end']:.0f} s, incident {r['incident_power'] / 1e3:.4g} kW "
        f"(J {r['energy_flux'] / 1e3:.4g} kW/m x {r['flap_width']} m)",
        f"  capture width {r['capture_width']:.4g} m, capture factor {100 * r['capture_factor']:.4g} % "
        f"(with its optimal passive damping: {100 * r['optimal_passive_capture_factor']:.3g} %)",
        f"  max |pitch| {r['max_abs_pitch']:.4g} rad, max |PTO torque| "
        f"{r['max_abs_torque_pto'] / 1e3:.4g} kN m",
    ] + ([f"  VALIDITY: {note}"] if note else [])


def _array_lines(s: dict) -> list[str]:
    lines = [f"  array of {len(s['flaps'])} flaps: total mean absorbed power {s['total_mean_power'] / 1e3:.4g} kW"]
    for i, f in enumerate(s["flaps"], 1):
        r, (x, y) = f["run"], f["position"]
        lines.append(f"  flap {i} at x {x:g} m, y {y:g} m: PTO {r['pto']}, mean power {r['mean_power'] / 1e3:.4g} kW, "
                     f"capture factor {100 * r['capture_factor']:.4g} %, max |pitch| {r['max_abs_pitch']:.4g} rad"
                     + "".join(f", {k} {v}" for k, v in f["faults"].items() if v))
    return lines


def summary_text(s: dict) -> str:
    """A person-readable summary of a twin run (:meth:`TwinSummary.as_dict` form)."""
    r = s["run"]
    lines = [
        f"twin run ({s['mode']}, {'complete' if s['complete'] else 'INCOMPLETE'}): {s['steps']} steps "
        f"of {r['dt']} s in {s['wall_time']:.2f} s wall ({s['steps_per_second']:.0f} steps/s)",
        f"  sea: {r['wave_kind']} Hs/H {r['hs']} m, Tp/T {r['tp']} s, seed {r['seed']}",
    ]
    lines += _array_lines(s) if s.get("flaps") else [f"  PTO: {r['pto']} {r['pto_gains']}", *_power_lines(r)]
    lines.append("  faults: " + ", ".join(f"{k} {v}" for k, v in s["faults"].items()))
    lines += [f"  REFUSED: {why}" for why in s.get("fault_examples", {}).get("refused", [])]
    c = s.get("controller")
    if c and c.get("commands"):
        lines.append(f"  controller {c['controller'] or c['law']}: {c['commands']} commands, compute "
                     f"{1e3 * c['compute_time_mean']:.3g} ms mean, {1e3 * c['compute_time_p95']:.3g} ms p95, "
                     f"{1e3 * c['compute_time_max']:.3g} ms max")
    foreign = s.get("foreign") or {}
    if any(foreign.values()):
        lines.append(f"  FOREIGN: ignored {sum(foreign.values())} messages of another run on this ROS domain "
                     f"(this run {s.get('run_id', '')}): " + ", ".join(f"{t} {n}" for t, n in foreign.items()))
    if not math.isnan(s["jitter_p99"]):
        lines.append(f"  step jitter p50 {1e3 * s['jitter_p50']:.2f} ms, p99 "
                     f"{1e3 * s['jitter_p99']:.2f} ms, max {1e3 * s['jitter_max']:.2f} ms")
    return "\n".join(lines)


@dataclass
class RunRecord:
    """Accumulates one run's step outputs and faults."""

    hydro: HingeHydro
    wave: WaveField
    dt: float
    pto_name: str = "unknown"
    pto_gains: dict = field(default_factory=dict)
    mode: str = "lockstep"
    wall_start: float = field(default_factory=time.monotonic)
    outputs: list = field(default_factory=list)
    faults: dict = field(default_factory=lambda: dict.fromkeys(FAULTS, 0))
    fault_examples: dict = field(default_factory=lambda: {k: [] for k in FAULTS})
    jitter: np.ndarray | None = None
    wall_end: float | None = None  # set when the last step is done (post-processing excluded)
    run_id: str = ""
    foreign: dict = field(default_factory=dict)  # topic -> foreign messages ignored (a node's RunGate)
    limits: Limits = field(default_factory=Limits)  # the plant's, in the summary's gains as a headless run's

    def append(self, out: StepOutput) -> None:
        self.outputs.append(out)
        self.wall_end = time.monotonic()

    def count(self, kind: str, detail: str) -> None:
        self.faults[kind] += 1
        if len(self.fault_examples[kind]) < _KEEP_DETAILS:
            self.fault_examples[kind].append(detail)

    def rows(self) -> np.ndarray:
        """(n_steps + 1, len(OUTPUT_FIELDS)) rows, as in a headless run."""
        return np.array([_row_values(o) for o in self.outputs]).reshape(-1, len(OUTPUT_FIELDS))

    def result(self):
        return result_from_rows(self.rows(), self.hydro, self.wave, self.dt,
                                pto_name=self.pto_name, pto_gains={**self.pto_gains, **self.limits.gains},
                                stroke_limit=self.limits.stroke_limit)

    def summary(self, complete: bool, result=None) -> TwinSummary:
        """The run's summary; ``result`` (from :meth:`result`) is reused when given."""
        wall = (self.wall_end or time.monotonic()) - self.wall_start
        steps = len(self.outputs) - 1
        jitter = np.abs(self.jitter) if self.jitter is not None and self.jitter.size else None
        pct = (lambda q: float(np.percentile(jitter, q))) if jitter is not None else (lambda q: math.nan)
        return TwinSummary(
            run=(result or self.result()).summary, mode=self.mode, complete=complete, steps=steps,
            wall_time=wall, steps_per_second=steps / wall if wall > 0 else math.nan,
            faults=dict(self.faults), fault_examples={k: list(v) for k, v in self.fault_examples.items()},
            jitter_p50=pct(50), jitter_p99=pct(99),
            jitter_max=float(jitter.max()) if jitter is not None else math.nan,
            run_id=self.run_id, foreign=dict(self.foreign))


_row_values = attrgetter(*OUTPUT_FIELDS)  # a StepOutput's values in row order
