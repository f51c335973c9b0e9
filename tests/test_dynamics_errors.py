"""Bad input: divergence with the step and the cause, dt too coarse, wrong hydro database."""

import dataclasses
import math

import numpy as np
import pytest

from oswec_ros.dynamics import DivergenceError, ExcitationSeries, FlapSimulator, HydroError, radiation_kernel
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.waves import regular_wave

HYDRO = analytic_hydro()
WAVE = regular_wave(2.0, 8.0, ramp_time=20.0, water_depth=10.9)


def test_unstable_pto_diverges_with_step_and_cause():
    # a negative PTO spring larger than the restoring stiffness makes the flap fall over
    sim = FlapSimulator(HYDRO, WAVE, 0.1)
    with pytest.raises(DivergenceError, match=r"step \d+ \(t = .* s\): \|pitch\| exceeded max_pitch") as e:
        sim.run(ImpedanceCommand(damping=0.0, stiffness=-3.0 * HYDRO.hydrostatic_stiffness), 4000)
    assert 0 < e.value.step < 4000 and e.value.t == pytest.approx(0.1 * e.value.step)
    assert "stiffness" in str(e.value)  # the command is named in the cause


def test_step_api_reports_the_same_divergence():
    sim = FlapSimulator(HYDRO, WAVE, 0.1)
    cmd = ImpedanceCommand(stiffness=-3.0 * HYDRO.hydrostatic_stiffness)
    with pytest.raises(DivergenceError) as e:
        for _ in range(4000):
            sim.step(cmd)
    batch = FlapSimulator(HYDRO, WAVE, 0.1)
    with pytest.raises(DivergenceError) as e_batch:
        batch.run(ImpedanceCommand(damping=0.0, stiffness=cmd.stiffness), 4000)
    assert e.value.step == e_batch.value.step
    assert sim.step_index == e.value.step - 1  # the state is left at the last good step


def test_singular_command():
    # a stiffness so negative that it cancels the inertia of the step equation
    sim = FlapSimulator(HYDRO, WAVE, 0.1)
    with pytest.raises(DivergenceError, match="singular"):
        sim.step(ImpedanceCommand(stiffness=-1e12))


def test_nan_excitation_series_stops_at_its_step():
    pitch = np.zeros(100)
    pitch[37] = np.nan
    series = ExcitationSeries(0.1, pitch, np.zeros(100), np.zeros(100))
    with pytest.raises(DivergenceError, match=r"step 37 .*excitation is not finite"):
        FlapSimulator(HYDRO, series, 0.1).run(ImpedanceCommand(damping=12000.0), 99)


def test_running_past_an_excitation_series():
    series = ExcitationSeries(0.1, np.zeros(50), np.zeros(50), np.zeros(50))
    with pytest.raises(DivergenceError, match="step 50 .*past the end"):
        FlapSimulator(HYDRO, series, 0.1).run(ImpedanceCommand(damping=12000.0), 60)


def test_dt_too_coarse_for_the_kernel():
    with pytest.raises(ValueError, match=r"dt = 0.5 s is too coarse for the radiation kernel.*dt = 0.125 s passes"):
        FlapSimulator(HYDRO, regular_wave(1.0, 20.0, water_depth=10.9), 0.5)


def test_dt_too_coarse_for_the_waves():
    narrow = analytic_hydro(omega=np.linspace(0.05, 5.0, 200))  # a kernel a 0.2 s step resolves
    FlapSimulator(narrow, regular_wave(1.0, 8.0, water_depth=10.9), 0.2)
    with pytest.raises(ValueError, match="too coarse for the waves"):
        FlapSimulator(narrow, regular_wave(1.0, 1.5, water_depth=10.9), 0.2)


def test_hydro_for_another_depth():
    with pytest.raises(HydroError, match=r"water depth 10.9 m, but the simulation is at 30.0 m"):
        FlapSimulator(HYDRO, regular_wave(1.0, 8.0, water_depth=30.0), 0.1)


def test_hydro_without_pitch_dof():
    surge_only = dataclasses.replace(HYDRO, meta={"dof": "surge"})
    with pytest.raises(HydroError, match="DOF 'surge'"):
        FlapSimulator(surge_only, WAVE, 0.1)
    empty = dataclasses.replace(HYDRO, radiation_damping=np.zeros_like(HYDRO.omega),
                                excitation=np.zeros_like(HYDRO.excitation), meta={})
    with pytest.raises(HydroError, match="no pitch coefficients"):
        FlapSimulator(empty, WAVE, 0.1)


def test_hydro_with_nan_or_wrong_shapes():
    bad = HYDRO.added_mass.copy()
    bad[3] = np.nan
    with pytest.raises(HydroError, match="hydro.added_mass"):
        FlapSimulator(dataclasses.replace(HYDRO, added_mass=bad), WAVE, 0.1)
    with pytest.raises(HydroError, match="hydro.radiation_damping_surge"):
        FlapSimulator(dataclasses.replace(HYDRO, radiation_damping_surge=np.ones(3)), WAVE, 0.1)
    with pytest.raises(HydroError, match="expected a HingeHydro"):
        FlapSimulator({"omega": [1, 2]}, WAVE, 0.1)


def test_wave_outside_the_hydro_band():
    narrow = analytic_hydro(omega=np.linspace(0.5, 5.0, 100))
    with pytest.raises(HydroError, match="outside the hydro band"):
        FlapSimulator(narrow, regular_wave(1.0, 20.0, water_depth=10.9), 0.1)


def test_bad_arguments():
    with pytest.raises(ValueError, match="dt must be > 0"):
        FlapSimulator(HYDRO, WAVE, 0.0)
    with pytest.raises(ValueError, match="drag"):
        FlapSimulator(HYDRO, WAVE, 0.1, drag=-1.0)
    with pytest.raises(ValueError, match="initial state"):
        FlapSimulator(HYDRO, WAVE, 0.1, pitch0=math.nan)
    with pytest.raises(ValueError, match="sampled at dt = 0.05 s"):
        FlapSimulator(HYDRO, WAVE, 0.1, kernel=radiation_kernel(HYDRO, 0.05))
    with pytest.raises(TypeError, match="ImpedanceCommand"):
        FlapSimulator(HYDRO, WAVE, 0.1).step(12000.0)
    with pytest.raises(ValueError, match="unknown radiation model"):
        FlapSimulator(HYDRO, WAVE, 0.1, radiation="prony")
    with pytest.raises(TypeError, match="WaveField"):
        FlapSimulator(HYDRO, [1.0, 2.0], 0.1)
