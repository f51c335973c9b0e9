"""The PTO machine and the registry's linear laws: the impedance command, the passive controllers,
the optimal passive damping, the limits (applied by the plant, one place), the device file's PTO block."""

import math

import numpy as np
import pytest

from oswec_ros.chain import simulate
from oswec_ros.config import PtoConfig
from oswec_ros.control import ControllerPto, load_controller, plant_description, pto_controller
from oswec_ros.control.passive import Damper, OptimalPassive, SpringDamper
from oswec_ros.dynamics import FlapMotion
from oswec_ros.dynamics.plant import Plant
from oswec_ros.frequency import optimal_passive_damping
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.pto import EndStop, ImpedanceCommand, Limits, PtoModel, fixed_command
from oswec_ros.waves import irregular_wave, regular_wave

HYDRO = analytic_hydro()
STATE = FlapMotion(t=1.0, step=10, pitch=0.1, pitch_rate=-0.2, pitch_acc=0.0)


def _law(controller, wave=None, limits=None):
    return ControllerPto(controller, plant_description(HYDRO, 0.1, sea_state=wave, limits=limits))


def test_command_torque_is_the_clipped_impedance_law():
    cmd = ImpedanceCommand(damping=1e6, stiffness=2e6, torque_offset=5e4, torque_limit=1e5)
    assert cmd.torque(0.01, 0.02) == pytest.approx(-(1e6 * 0.02 + 2e6 * 0.01) + 5e4)
    assert cmd.torque(0.1, 0.2) == -1e5
    assert cmd.torque(-0.1, -0.2) == 1e5
    assert ImpedanceCommand().torque(1.0, 1.0) == 0.0


@pytest.mark.parametrize("kwargs", [dict(damping=math.nan), dict(stiffness=math.inf),
                                    dict(torque_offset=math.nan), dict(torque_limit=0.0),
                                    dict(torque_limit=math.nan)])
def test_command_rejects_garbage(kwargs):
    with pytest.raises(ValueError, match="ImpedanceCommand"):
        ImpedanceCommand(**kwargs)


def test_linear_laws_are_controllers_with_a_fixed_command():
    assert _law(Damper()).command(STATE) == ImpedanceCommand(damping=12000.0)  # the study's damper
    assert _law(SpringDamper(3e6, -1e6)).command(STATE) == ImpedanceCommand(damping=3e6, stiffness=-1e6)
    wave = regular_wave(2.0, 8.0, water_depth=10.9)
    for law in (_law(Damper()), _law(SpringDamper(1.0, 2.0)), _law(OptimalPassive(), wave)):
        assert isinstance(law, PtoModel) and fixed_command(law, wave) == law.command(STATE, wave)
    with pytest.raises(ValueError, match="damping must be >= 0"):
        Damper(-1.0)
    # a damper absorbs c theta'^2: power -M theta' > 0
    cmd = _law(Damper(5e5)).command(STATE)
    assert -cmd.torque(STATE.pitch, STATE.pitch_rate) * STATE.pitch_rate == pytest.approx(5e5 * 0.04)


def test_old_names_load_with_a_warning_naming_the_new():
    with pytest.warns(FutureWarning, match="old name of 'damper'"):
        assert isinstance(load_controller("passive_damper", {"damping": 5.0}), Damper)


def test_optimal_damping_of_a_regular_wave_is_the_impedance_modulus():
    """Closed form: for one frequency the best passive damping is |Z_i(w)|."""
    wave = regular_wave(2.0, 8.0, water_depth=10.9)
    w = 2 * math.pi / 8.0
    p = dict(inertia=5.0e6, added_mass_inf=17.0e6, stiffness=6.44e6)
    s = 1j * w
    z = s * (p["inertia"] + p["added_mass_inf"]) + 40e6 * s / (s**2 + 1.6 * s + 1.0) + p["stiffness"] / s
    assert optimal_passive_damping(HYDRO, wave) == pytest.approx(abs(z), rel=2e-3)
    assert _law(OptimalPassive(), wave).command(STATE, wave).damping == pytest.approx(abs(z), rel=2e-3)


def test_spectral_optimum_beats_the_shortcuts_in_the_time_domain():
    """In an irregular sea the spectral optimum absorbs at least as much as |Z_i(w_p)| and
    |Z_i(w_e)|, and more than 0.7x / 1.4x of itself (time-domain runs, same seed)."""
    wave = irregular_wave(2.0, 8.0, seed=4, water_depth=10.9, ramp_time=50.0, n_components=200)
    best = optimal_passive_damping(HYDRO, wave)
    power = {}
    for label, c in {"best": best, "low": 0.7 * best, "high": 1.4 * best,
                     "peak": optimal_passive_damping(HYDRO, wave, "peak"),
                     "energy": optimal_passive_damping(HYDRO, wave, "energy")}.items():
        power[label] = simulate(HYDRO, wave, _law(Damper(c)), 300.0).summary.power.mean_power
    assert power["best"] >= max(power["low"], power["high"])
    assert power["best"] >= 0.999 * max(power["peak"], power["energy"])


def test_optimal_damper_needs_a_sea_state():
    with pytest.raises(ValueError, match="tuned to the sea state"):
        _law(OptimalPassive())
    with pytest.raises(ValueError, match="method must be"):
        OptimalPassive("best")


def test_the_plant_saturates_the_torque_whatever_the_controller():
    plant = Plant(HYDRO, None, 0.1, limits=Limits(torque_limit=5e4))
    law = plant.limited([_law(Damper(1e6))])[0]
    assert law.command(STATE) == ImpedanceCommand(damping=1e6, torque_limit=5e4)
    assert law.fixed_command() == ImpedanceCommand(damping=1e6, torque_limit=5e4)
    out = Plant(HYDRO, None, 0.1, pitch_rate0=1.0, limits=Limits(torque_limit=5e4)).step(
        [ImpedanceCommand(damping=1e9)])
    assert abs(out[0].torque_pto) == pytest.approx(5e4)
    with pytest.raises(ValueError):
        Limits(torque_limit=0.0)


def test_the_plants_end_stop_acts_beyond_the_stroke():
    stop = EndStop(stroke=0.05, stiffness=1e9, damping=1e8)
    inside, beyond = FlapMotion(0.0, 0, 0.04, 0.3, 0.0), FlapMotion(0.0, 0, -0.06, -0.3, 0.0)
    assert stop.apply(ImpedanceCommand(damping=1e6), inside.pitch) == ImpedanceCommand(damping=1e6)
    cmd = stop.apply(ImpedanceCommand(damping=1e6), beyond.pitch)
    # stop torque: -k_s (theta + stroke) - c_s theta', restoring towards the stroke
    assert cmd.torque(-0.06, -0.3) == pytest.approx(-1e9 * (-0.06 + 0.05) - (1e6 + 1e8) * (-0.3))
    law = Plant(HYDRO, None, 0.1, limits=Limits(stroke_limit=0.3)).limited([_law(Damper(1e6))])[0]
    assert law.fixed_command() is None  # depends on the state: the batch asks every step
    inertia = HYDRO.inertia_hinge + HYDRO.added_mass_inf
    assert law.stop.stiffness == pytest.approx((2 * math.pi) ** 2 * inertia)  # 1 s stop period


def test_a_device_files_pto_block_is_a_registry_law_and_the_plants_limits():
    cfg = PtoConfig(kind="spring_damper", damping=1e6, stiffness=-2e5, torque_limit=1e5, stroke_limit=0.3)
    assert pto_controller(cfg) == ("spring_damper", {"damping": 1e6, "stiffness": -2e5})
    assert pto_controller(PtoConfig()) == ("damper", {"damping": 12000.0})
    assert Limits.of_pto(cfg) == Limits(torque_limit=1e5, stroke_limit=0.3)
    assert Limits.of_pto(PtoConfig()) == Limits()


def test_custom_law_without_fixed_command_is_asked_every_step():
    class Bang:
        name, gains = "bang", {}

        def command(self, flap_state, sea_state=None):
            return ImpedanceCommand(torque_offset=-2e5 * np.sign(flap_state.pitch_rate))

    assert fixed_command(Bang()) is None
    result = simulate(HYDRO, regular_wave(2.0, 8.0, ramp_time=20.0, water_depth=10.9), Bang(), 100.0)
    assert result.summary.power.mean_power > 0
    assert np.max(np.abs(result.dataset.torque_pto)) == pytest.approx(2e5)
