"""The single flap's faster step (issue 19, item 1) computes the scheme's own numbers.

The convolution step sums the radiation memory in blocks of MEMORY_BLOCK steps counted from
t = 0 (one pass over the history at a block's first step, carried across steps, chunks, runs
and the step API; each step adds its block's own velocities), and the excitation is ramped
only before the ramp's end. These tests check the memory against its definition, the carried
sums across every boundary, blocks cut anywhere (bitwise: same operations, same order), and the
ramp against the full product.
"""

from __future__ import annotations

import numpy as np
import pytest

from oswec_ros.config import CONFIG_DIR, load_device
from oswec_ros.dynamics import OUTPUT_FIELDS, ExcitationSeries, FlapSimulator, radiation_kernel
from oswec_ros.dynamics.simulator import DEFERRED_SURGE_FIELDS
from oswec_ros.dynamics.excitation import component_sum, excitation_source
from oswec_ros.dynamics.kernels import MEMORY_BLOCK, block_memory
from oswec_ros.dynamics.radiation import HISTORY_ROOM
from oswec_ros.hydro import get_hydro
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.waves import irregular_wave, ramp

DT = 0.1
COL = {n: i for i, n in enumerate(OUTPUT_FIELDS)}
CMD = ImpedanceCommand(damping=1.2e7, stiffness=0.0, torque_limit=np.inf)


@pytest.fixture(scope="module")
def case():
    """(hydro, wave, its excitation as a given series, kernel): the shipped WEC-Sim flap, 597 taps."""
    dev = load_device(CONFIG_DIR / "devices" / "wecsim_oswec.yaml")
    hydro = get_hydro(dev)
    wave = irregular_wave(2.5, 8.0, seed=1, water_depth=dev.water_depth, ramp_time=50.0)
    n = 2 * HISTORY_ROOM + 500
    pitch, surge = excitation_source(hydro, wave, DT).series(0, n + 1)
    series = ExcitationSeries(DT, pitch, surge, np.zeros_like(pitch))
    return hydro, wave, series, radiation_kernel(hydro, DT)


def simulator(case, **kwargs):
    hydro, wave, series, kernel = case
    return FlapSimulator(hydro, series, DT, kernel=kernel, water_depth=wave.water_depth, **kwargs)


def test_the_radiation_memory_is_its_convolution_sum(case):
    """torque_radiation / force_surge_radiation = -(sum_m dt K(m dt) w_m theta'_{k-m}), trapezoid
    weights w (1/2 at m = 0 and at the t = 0 sample), from the run's own pitch rates (numpy)."""
    kernel = case[3]
    rate0 = 0.05
    rows = simulator(case, pitch_rate0=rate0).run(ImpedanceCommand(damping=CMD.damping), 3000)
    rates = np.concatenate([[0.5 * rate0], rows[:, COL["pitch_rate"]]])  # weight 1/2 at t = 0
    for name, k in (("torque_radiation", kernel.pitch), ("force_surge_radiation", kernel.surge)):
        weights = DT * k
        weights[0] *= 0.5  # the step's own velocity
        full = np.convolve(rates, weights)[1:rows.shape[0] + 1]  # at t_1 .. t_n
        got = -rows[:, COL[name]]
        assert np.max(np.abs(got - full)) <= 1e-12 * np.max(np.abs(full)), name


def test_the_step_api_is_the_batch_loop_to_the_bit(case):
    """Every column of every step, past two moves of the step API's history (HISTORY_ROOM)."""
    n = 2 * HISTORY_ROOM + 500
    batch = simulator(case, pitch_rate0=0.02).run(ImpedanceCommand(damping=CMD.damping), n)
    stepped = simulator(case, pitch_rate0=0.02)
    outputs = [stepped.step(CMD) for _ in range(n)]
    rows = np.array([[getattr(o, f) for f in OUTPUT_FIELDS] for o in outputs])
    np.testing.assert_array_equal(rows, batch)


def test_a_run_in_pieces_is_one_run_to_the_bit(case):
    """The carried memory crosses run() calls, their chunks and the step API, each cut inside a
    block: 3 steps + 1000 + 3497 steps == 4500 steps."""
    law = ImpedanceCommand(damping=CMD.damping)
    whole = simulator(case).run(law, 4500)
    pieces = simulator(case)
    outputs = [pieces.step(CMD) for _ in range(3)]
    stepped = np.array([[getattr(o, f) for f in OUTPUT_FIELDS] for o in outputs])
    np.testing.assert_array_equal(np.vstack([stepped, pieces.run(law, 1000), pieces.run(law, 3497)]), whole)


@pytest.mark.parametrize("n", [1, 2, 5, 7, 8, 9, 16, 596])
def test_a_block_of_memory_sums_is_each_steps_sum(n):
    """block_memory: out[d] = sum_{i <= n-1-d} kr[i] window[d + i] for every kernel length (short
    kernels have fewer lags than the block has steps)."""
    rng = np.random.default_rng(n)
    kr, window, out = rng.normal(size=n), rng.normal(size=n), np.full(MEMORY_BLOCK, np.nan)
    block_memory(kr, window, out)
    expected = [np.dot(kr[:max(0, n - d)], window[d:]) for d in range(MEMORY_BLOCK)]
    np.testing.assert_allclose(out, expected, rtol=1e-13, atol=1e-13 * np.sqrt(n))


@pytest.mark.parametrize("k0", [0, 300, 499, 500, 501, 2000])
def test_the_excitation_ramp_is_the_full_product(case, k0):
    """Scaling only the steps before the ramp's end gives ramp(t) * sum to the bit (ramp = 1 after)."""
    hydro, wave, _, _ = case
    source = excitation_source(hydro, wave, DT)
    n = 1200
    t = k0 * DT + DT * np.arange(n)
    full = component_sum(wave.omega, source.phasors, k0 * DT, DT, n) * ramp(t, wave.ramp_time)
    pitch, surge = source.series(k0, n)
    np.testing.assert_array_equal(pitch, full[0])
    np.testing.assert_array_equal(surge, full[1])


def _wave_simulator(case, **kwargs):
    hydro, wave, _, kernel = case
    return FlapSimulator(hydro, wave, DT, kernel=kernel, **kwargs)


@pytest.mark.parametrize("source", ["wave", "series"])
def test_a_run_without_the_surge_memory_fills_the_same_surge_forces_later(case, source):
    """run(surge=False): the pitch columns bitwise, the surge columns NaN (but the last row) until
    DeferredSurge.fill, then the step loop's to 1e-12 of their largest value (FFT vs direct sum)."""
    make = _wave_simulator if source == "wave" else simulator
    full = make(case, pitch_rate0=0.02).run(ImpedanceCommand(damping=CMD.damping), 3000)
    sim = make(case, pitch_rate0=0.02)
    rows = sim.run(ImpedanceCommand(damping=CMD.damping), 3000, surge=False)
    deferred = [COL[n] for n in DEFERRED_SURGE_FIELDS]
    others = [i for i in range(len(OUTPUT_FIELDS)) if i not in deferred]
    np.testing.assert_array_equal(rows[:, others], full[:, others])
    assert np.isnan(rows[:-1, deferred]).all() and np.isfinite(rows[-1]).all()
    total = COL["force_surge_total"]  # the simulator's own state (the last row): complete at once
    assert abs(sim.output.force_surge_total - full[-1, total]) <= 1e-12 * np.max(np.abs(full[:, total]))
    sim.deferred_surge.fill()
    for i in deferred:
        assert np.max(np.abs(rows[:, i] - full[:, i])) <= 1e-12 * np.max(np.abs(full[:, i])), OUTPUT_FIELDS[i]


def test_steps_after_a_run_without_the_surge_memory_are_the_same_to_the_bit(case):
    """The carried surge memory is rebuilt at the end of a surge=False run: what follows (a run,
    the step API) is exactly what follows a full run."""
    law = ImpedanceCommand(damping=CMD.damping)
    after_full, after_deferred = _wave_simulator(case), _wave_simulator(case)
    after_full.run(law, 1003)  # (the run ends inside a block: its surge sums are rebuilt)
    after_deferred.run(law, 1003, surge=False)
    np.testing.assert_array_equal(after_deferred.run(law, 700), after_full.run(law, 700))
    assert [after_deferred.step(CMD) for _ in range(50)] == [after_full.step(CMD) for _ in range(50)]


def test_simulate_leaves_the_surge_forces_to_the_rows_and_dataset_that_read_them(case):
    """chain.simulate computes the summary without the surge memory; .rows and .dataset fill it."""
    from oswec_ros.chain import simulate

    hydro, wave, _, kernel = case
    law = ImpedanceCommand(damping=CMD.damping)
    full = FlapSimulator(hydro, wave, DT, kernel=kernel).run(law, 2000)
    result = simulate(hydro, wave, law, 200.0, DT, kernel=kernel)
    rate = COL["force_surge_radiation"]
    assert np.isnan(result._rows[1:-1, rate]).all()  # not summed yet: the summary did not need it
    surge = result.dataset["force_surge_radiation"].values[1:]
    assert np.max(np.abs(surge - full[:, rate])) <= 1e-12 * np.max(np.abs(full[:, rate]))
    assert np.isfinite(result.rows).all()


def test_the_state_space_model_always_gives_complete_rows(case):
    hydro, wave, _, kernel = case
    sim = FlapSimulator(hydro, wave, DT, kernel=kernel, radiation="state_space")
    rows = sim.run(ImpedanceCommand(damping=CMD.damping), 500, surge=False)
    assert sim.deferred_surge is None and np.isfinite(rows).all()
