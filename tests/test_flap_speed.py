"""The single flap's faster step (issue 19, item 1) computes the scheme's own numbers.

The convolution step sums the coming step's radiation memory of all but the newest velocity
during the previous step (``older``, carried across steps, chunks, runs and the step API), and
the excitation is ramped only before the ramp's end. These tests check the memory against its
definition, the carried sums across every boundary (bitwise: same operations, same order), and
the ramp against the full product.
"""

from __future__ import annotations

import numpy as np
import pytest

from oswec_ros.config import CONFIG_DIR, load_device
from oswec_ros.dynamics import OUTPUT_FIELDS, ExcitationSeries, FlapSimulator, radiation_kernel
from oswec_ros.dynamics.excitation import component_sum, excitation_source
from oswec_ros.dynamics.radiation import HISTORY_ROOM
from oswec_ros.hydro import get_hydro
from oswec_ros.pto import ImpedanceCommand, LinearDamper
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
    rows = simulator(case, pitch_rate0=rate0).run(LinearDamper(CMD.damping), 3000)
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
    batch = simulator(case, pitch_rate0=0.02).run(LinearDamper(CMD.damping), n)
    stepped = simulator(case, pitch_rate0=0.02)
    outputs = [stepped.step(CMD) for _ in range(n)]
    rows = np.array([[getattr(o, f) for f in OUTPUT_FIELDS] for o in outputs])
    np.testing.assert_array_equal(rows, batch)


def test_a_run_in_pieces_is_one_run_to_the_bit(case):
    """The carried memory crosses run() calls and their chunks: 1000 + 3500 steps == 4500 steps."""
    law = LinearDamper(CMD.damping)
    whole = simulator(case).run(law, 4500)
    pieces = simulator(case)
    np.testing.assert_array_equal(np.vstack([pieces.run(law, 1000), pieces.run(law, 3500)]), whole)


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
