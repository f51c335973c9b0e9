"""The run summary recomputed from a bag alone (no hydro database, no live data).

The flap states of ``/flap_state`` become the core's step outputs and go
through the very code of a live run (:class:`oswec_ros.run.RunRecord`, i.e.
:func:`oswec_ros.chain.result_from_rows`); the sea comes from
``/wave_spectrum``, the control law from the last ``/pto_command`` and the few
hydro scalars from the provenance record. So the figures equal the live
summary's to round-off (:func:`compare_with_live`).

What a bag cannot know: the live fault counters (fallback, late, stale,
rejected). The bag summary counts instead ``no_command``: steps for which no
``/pto_command`` was recorded.

An array's bag (its provenance holds the array file) is summarised flap by flap from each flap's
``/flap_N/flap_state`` and ``/flap_N/pto_command``, and the flaps' summaries are combined as a
live array run's are (:func:`oswec_ros.run.array_twin_summary`).

The messages decoded from the bag are read by :mod:`oswec_ros.messages`, the very
readers the live nodes use (nothing of ``nodes/`` is imported: no ROS here).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np
import yaml

from ..messages import stamp_of, step_output, wave_from_msg
from ..run import RunRecord, TwinSummary, array_twin_summary
from .provenance import HYDRO_SCALARS
from .reader import Bag, BagError
from .schema import flap_topic

# figures of RunSummary.to_dict() that must match between a bag and its live run
COMPARED = ("mean_power", "energy", "energy_total", "energy_flux", "incident_power", "capture_width",
            "capture_factor", "capture_factor_series_mean", "window_start", "window_end", "duration",
            "n_steps", "max_abs_pitch", "max_abs_torque_pto", "hs", "tp", "seed")


@dataclass(frozen=True)
class HydroScalars:
    """What a run summary needs of the hydro database (duck-types HingeHydro there)."""

    rho: float           # [kg/m^3]
    g: float             # [m/s^2]
    water_depth: float   # [m]
    flap_width: float    # [m]
    meta: dict = field(default_factory=dict)


def hydro_from_provenance(bag: Bag) -> HydroScalars:
    prov = bag.provenance
    missing = [f"hydro.{k}" for k in HYDRO_SCALARS if f"hydro.{k}" not in prov]
    if missing:
        raise BagError(f"{bag.mcap_path}: provenance record lacks {', '.join(missing)} "
                       "(not recorded by oswec_ros' recorder?)")
    return HydroScalars(**{k: float(prov[f"hydro.{k}"]) for k in HYDRO_SCALARS},
                        meta={"hash": prov.get("hydro_hash", ""), "source": prov.get("hydro_source", "")})


def _float(bag: Bag, key: str) -> float | None:
    try:
        return float(bag.provenance[key])
    except (KeyError, ValueError):
        return None


@dataclass
class BagRun:
    """The parts of a recorded run that a summary needs."""

    record: RunRecord
    publish_times: np.ndarray   # [s] wall clock of each flap state
    expected_steps: int | None
    no_command: int


def load_run(bag: Bag, flap: int | None = None) -> BagRun:
    """Read /wave_spectrum, /flap_state and /pto_command (an array's flap ``flap``'s, from 1) into a RunRecord."""
    wave_msg = bag.first("/wave_spectrum")
    if wave_msg is None:
        raise BagError(f"{bag.mcap_path}: no /wave_spectrum message: the sea of the run is unknown")
    state_topic = flap_topic("/flap_state", flap)
    states = [(raw.publish_time, msg) for raw, msg in bag.decoded([state_topic])]
    if len(states) < 2:
        raise BagError(f"{bag.mcap_path}: {len(states)} {state_topic} message(s): nothing to summarise")
    dt = _float(bag, "dt") or stamp_of(states[1][1]) - stamp_of(states[0][1])
    record = RunRecord(hydro_from_provenance(bag), wave_from_msg(wave_msg), dt,
                       mode=bag.provenance.get("mode", "unknown"))
    for _, msg in states:
        t = msg.step * dt  # as the simulator computes it; the stamp is t rounded to the ns
        if abs(stamp_of(msg) - t) > 1e-9 * max(1.0, t):
            raise BagError(f"{bag.mcap_path}: {state_topic} step {msg.step} stamped {stamp_of(msg)} s, "
                           f"not step x dt = {t} s (dt {dt} s)")
        record.append(step_output(msg, t))
    commanded = set()
    for _, cmd in bag.decoded([flap_topic("/pto_command", flap)]):
        commanded.add(cmd.step)
        record.pto_name, record.pto_gains = cmd.control_law, dict(zip(cmd.gain_names, cmd.gain_values))
    duration = _float(bag, "duration")
    expected = int(round(duration / dt)) if duration else None
    steps = [msg.step for _, msg in states]
    return BagRun(record, np.array([p for p, _ in states]) * 1e-9, expected,
                  sum(1 for k in steps[:-1] if k not in commanded))


def bag_summary(bag: Bag) -> TwinSummary:
    """The run summary of ``bag`` in the live summary's form (:class:`oswec_ros.run.TwinSummary`).

    Wall time and steps/s are the recording's (from the publish times of the flap states);
    a realtime run's step jitter likewise.
    """
    positions = array_positions(bag)
    if positions is None:
        return _flap_summary(bag, None)
    flaps = [_flap_summary(bag, i) for i in range(1, len(positions) + 1)]
    return array_twin_summary(flaps, positions)


def array_positions(bag: Bag) -> np.ndarray | None:
    """The flap centres (N, 2) [m] of an array run's bag, from its provenance; None for one flap."""
    text = bag.provenance.get("array")
    if not text:
        return None
    from ..array.layout import ArrayConfig, resolve_array
    from ..config import DeviceConfig
    try:
        cfg = ArrayConfig.model_validate(yaml.safe_load(text))
        device = DeviceConfig.model_validate(yaml.safe_load(bag.provenance.get("device", "")))
        return resolve_array(cfg, device, str(bag.mcap_path)).positions
    except (ValueError, yaml.YAMLError) as e:
        raise BagError(f"{bag.mcap_path}: the provenance's array or device file is unreadable ({e})") from None


def _flap_summary(bag: Bag, flap: int | None) -> TwinSummary:
    run = load_run(bag, flap)
    rec = run.record
    steps = len(rec.outputs) - 1
    wall = float(run.publish_times[-1] - run.publish_times[0])
    jitter = np.abs(np.diff(run.publish_times) - rec.dt) if rec.mode == "realtime" else None
    pct = (lambda q: float(np.percentile(jitter, q))) if jitter is not None else (lambda q: math.nan)
    return TwinSummary(
        run=rec.result().summary, mode=rec.mode,
        complete=run.expected_steps is not None and steps >= run.expected_steps,
        steps=steps, wall_time=wall, steps_per_second=steps / wall if wall > 0 else math.nan,
        faults={"no_command": run.no_command}, fault_examples={},
        jitter_p50=pct(50), jitter_p99=pct(99),
        jitter_max=float(jitter.max()) if jitter is not None else math.nan,
        run_id=(bag.custom_data.get("oswec_ros.run_id") or wave_run_id(bag)),
        foreign=json.loads(bag.custom_data.get("oswec_ros.foreign_messages") or "{}"))


def wave_run_id(bag: Bag) -> str:
    """The run id of a bag's first /wave_spectrum ("" without one)."""
    msg = bag.first("/wave_spectrum")
    return getattr(msg, "run_id", "") if msg is not None else ""


def compare_with_live(bag_summary: dict, live_summary: dict) -> dict[str, float]:
    """Relative difference [-] of each compared figure of two summaries (:meth:`TwinSummary.as_dict`
    form; an array's figures per flap, ``flap N: figure``)."""
    bag_flaps, live_flaps = bag_summary.get("flaps") or [], live_summary.get("flaps") or []
    if len(bag_flaps) != len(live_flaps):
        return {"n_flaps": math.inf}
    if not bag_flaps:
        return compare_runs(bag_summary["run"], live_summary["run"])
    return {f"flap {i}: {k}": v for i, (a, b) in enumerate(zip(bag_flaps, live_flaps), 1)
            for k, v in compare_runs(a["run"], b["run"]).items()}


def compare_runs(bag_run: dict, live_run: dict) -> dict[str, float]:
    """Relative difference [-] of each compared figure (``RunSummary.to_dict()`` form)."""
    diffs = {}
    for key in COMPARED:
        a, b = float(bag_run[key]), float(live_run[key])
        if math.isnan(a) and math.isnan(b):
            diffs[key] = 0.0
        else:
            diffs[key] = abs(a - b) / max(abs(b), 1e-300) if a != b else 0.0
    return diffs
