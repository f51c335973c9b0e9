"""The faster time-domain core gives today's numbers (issue 19): pitch and power time series of
headless runs on every shipped device (config/devices/*.yaml, the shipped hydro databases)
against reference series (tests/data/performance_parity.npz) computed with the code before the
speed-up, rewritten once since, by issue 24's one hydro interpolant (the excitation between BEM
frequencies through a cubic spline, not linearly: mean powers +0.47 to +0.58 %; the state-space fit
to R^2 0.99999, -0.5 %; the stroke-limit case, its end stop's contacts shifted, -32 %).

Tolerance: pitch within 1e-12 of the reference, relative to the run's max |pitch|
(round-off of a reordered sum, about 1e-15 per step, grown over the run); power within 1e-12
relative to its max |power|; the run's mean power within 1e-12 relative. Regenerate the
reference only for a change meant to alter the numbers:
``.venv/bin/python tests/test_performance_parity.py --write``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from oswec_ros.chain import simulate
from oswec_ros.config import CONFIG_DIR, PtoConfig, load_device
from oswec_ros.dynamics import FlapSimulator
from oswec_ros.dynamics.excitation import component_sum
from oswec_ros.hydro import get_hydro
from oswec_ros.control import controller_pto, pto_controller
from oswec_ros.pto import Limits
from oswec_ros.waves import irregular_wave, regular_wave

REFERENCE = Path(__file__).parent / "data" / "performance_parity.npz"
# an empty user cache: a BEM re-run of a shipped device differs from the shipped database by
# ~1e-5 (threaded solver round-off), far above the 1e-12 tested here
_NO_USER_CACHE = Path(tempfile.mkdtemp(prefix="oswec-no-cache-"))
RTOL = 1e-12
DT, DURATION = 0.1, 60.0
DEVICES = sorted(p.stem for p in (CONFIG_DIR / "devices").glob("*.yaml"))
# (name, device, wave, pto override or None, radiation, drag [N m s^2/rad^2])
CASES = [*((f"{d}-irregular", d, "irregular", None, "convolution", 0.0) for d in DEVICES),
         ("wecsim_oswec-regular", "wecsim_oswec", "regular", None, "convolution", 0.0),
         ("wecsim_oswec-state_space", "wecsim_oswec", "irregular", None, "state_space", 0.0),
         ("wecsim_oswec-reactive-limited-drag", "wecsim_oswec", "irregular",
          dict(kind="spring_damper", damping=2.0e6, stiffness=-1.0e6, torque_limit=4.0e5), "convolution", 2.0e6),
         ("wecsim_oswec-stroke-limit", "wecsim_oswec", "irregular",
          dict(kind="damper", damping=1.0e6, stroke_limit=0.05), "convolution", 0.0)]


def case_inputs(device_name: str, wave_kind: str, pto: dict | None):
    """(hydro, wave, PTO law) of a case, from the shipped device file and database."""
    dev = load_device(CONFIG_DIR / "devices" / f"{device_name}.yaml")
    hydro = get_hydro(dev, cache_dir=_NO_USER_CACHE)  # the shipped database, never a user's own BEM
    if wave_kind == "regular":
        wave = regular_wave(1.0, 7.0, ramp_time=20.0, water_depth=dev.water_depth)
    else:
        wave = irregular_wave(1.5, 7.0, seed=3, ramp_time=20.0, water_depth=dev.water_depth)
    cfg = dev.pto if pto is None else PtoConfig(**pto)
    return hydro, wave, controller_pto(*pto_controller(cfg), hydro, DT, wave, Limits.of_pto(cfg)), Limits.of_pto(cfg)


def run_case(device_name, wave_kind, pto, radiation, drag):
    """(pitch [rad], power [W], mean power [W]) of one case through chain.simulate."""
    hydro, wave, law, limits = case_inputs(device_name, wave_kind, pto)
    result = simulate(hydro, wave, law, DURATION, DT, limits=limits, drag=drag, radiation=radiation)
    ds = result.dataset
    return ds.pitch.values, ds.power.values, result.summary.power.mean_power


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as f:
        return dict(f)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_pitch_and_power_are_todays_to_round_off(case, reference):
    name, *args = case
    pitch, power, mean_power = run_case(*args)
    ref_pitch, ref_power = reference[f"{name}/pitch"], reference[f"{name}/power"]
    assert pitch.shape == ref_pitch.shape
    assert np.max(np.abs(pitch - ref_pitch)) <= RTOL * np.max(np.abs(ref_pitch))
    assert np.max(np.abs(power - ref_power)) <= RTOL * np.max(np.abs(ref_power))
    assert mean_power == pytest.approx(float(reference[f"{name}/mean_power"]), rel=RTOL, abs=0)


@pytest.mark.parametrize("device_name", DEVICES)
def test_the_step_api_gives_the_batch_run_numbers(device_name):
    """FlapSimulator.step (the twin's path) against FlapSimulator.run, same law and sea: identical rows."""
    hydro, wave, law, _ = case_inputs(device_name, "irregular", None)
    n = int(round(DURATION / DT))
    rows = FlapSimulator(hydro, wave, DT).run(law, n)
    stepped = FlapSimulator(hydro, wave, DT)
    step_rows = np.array([(o.t, *(getattr(o, f) for f in ("pitch", "pitch_rate", "power")))
                          for o in (stepped.step(law.command(stepped.state, wave)) for _ in range(n))])
    np.testing.assert_allclose(step_rows[:, 1], rows[:, 1], rtol=0, atol=RTOL * np.max(np.abs(rows[:, 1])))
    np.testing.assert_allclose(step_rows[:, 3], rows[:, -1], rtol=0, atol=RTOL * np.max(np.abs(rows[:, -1])))


@pytest.mark.parametrize("discretisation", ["fixed", "equal_energy"])
def test_the_synthesised_excitation_is_the_direct_component_sum(discretisation):
    """component_sum (chirp-z for evenly spaced frequencies, rotation otherwise) against
    Re sum_j P_j exp(i w_j t) summed directly, over a long run: 1e-12 of the largest value."""
    wave = irregular_wave(2.0, 8.0, seed=5, discretisation=discretisation, water_depth=10.0)
    phasors = np.array([wave.amplitude * np.exp(1j * wave.phase), 1j * wave.amplitude * wave.omega])
    t0, dt, n = 12.3, 0.1, 9000
    t = t0 + dt * np.arange(n)
    direct = np.array([np.real(np.exp(1j * np.outer(t, wave.omega)) @ p) for p in phasors])
    fast = component_sum(wave.omega, phasors, t0, dt, n)
    assert np.max(np.abs(fast - direct)) <= RTOL * np.max(np.abs(direct))


def write_reference() -> None:
    """Store the reference series of every case (run with the code whose numbers are the reference)."""
    data = {}
    for name, *args in CASES:
        pitch, power, mean_power = run_case(*args)
        data.update({f"{name}/pitch": pitch, f"{name}/power": power, f"{name}/mean_power": np.float64(mean_power)})
    np.savez_compressed(REFERENCE, **data)
    print(f"wrote {REFERENCE} ({REFERENCE.stat().st_size / 1e3:.0f} kB, {len(CASES)} cases)")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_performance_parity.py --write")
    write_reference()
