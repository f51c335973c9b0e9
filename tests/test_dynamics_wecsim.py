"""Real BEM radiation data: WEC-Sim's WAMIT run of its OSWEC (../shared/data/wecsim_oswec/oswec.1),
moved to the hinge. The time-domain response, whose kernel comes from B(w) alone, must match the
frequency-domain response built from the WAMIT A(w) and B(w): a check of the kernel (Ogilvie
consistency, band edge, tail) on real data."""

import math
from pathlib import Path

import numpy as np
import pytest

from oswec_ros.dynamics import OUTPUT_FIELDS, FlapSimulator
from oswec_ros.hydro.coefficients import HingeHydro
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.waves import group_velocity, regular_wave

SHARED = Path(__file__).resolve().parents[2] / "shared"
WAMIT_1 = SHARED / "data" / "wecsim_oswec" / "oswec.1"
LEVER = 5.0       # [m] flap origin (its centre of gravity, z = -3.9 m) above the hinge (z = -8.9 m)
I_HINGE = 1.85e6 + 127000.0 * LEVER**2  # [kg m^2] WEC-Sim's inertia moved to the hinge
C_HINGE = 6.44e6  # [N m/rad] net restoring about the hinge (shared/notes/capytaine.md)

pytestmark = pytest.mark.skipif(not WAMIT_1.is_file(), reason=f"WEC-Sim reference data not found at {WAMIT_1}")


def wamit_hinge_hydro() -> HingeHydro:
    """The flap (body 1) of oswec.1 as a 1-DOF HingeHydro about the hinge."""
    from oswec_ros.hydro.wamit import read_wamit_1, to_hinge

    w = read_wamit_1(WAMIT_1)
    flap = slice(0, 6)  # body 1; the fixed base (body 2) does not move
    a, b = w["A"][:, flap, flap], w["B"][:, flap, flap]
    a_h, b_h, a_inf = to_hinge(a, LEVER), to_hinge(b, LEVER), float(to_hinge(w["A_inf"][flap, flap], LEVER))
    # excitation: the .3 file is not read here; any X consistent with B serves the check
    x = np.sqrt(2 * 1000.0 * 9.81 * group_velocity(w["omega"], 10.9) * 18.0 * np.clip(b_h, 0, None))[:, None] + 0j
    surge = lambda m: m[:, 0, 4] + LEVER * m[:, 0, 0]  # noqa: E731  surge force per hinge pitch
    return HingeHydro(
        omega=w["omega"], added_mass=a_h, radiation_damping=b_h, added_mass_inf=a_inf, excitation=x,
        wave_direction=np.array([0.0]), added_mass_surge=surge(a), radiation_damping_surge=surge(b),
        added_mass_surge_inf=float(w["A_inf"][0, 4] + LEVER * w["A_inf"][0, 0]), excitation_surge=x / LEVER,
        hydrostatic_stiffness=C_HINGE, inertia_hinge=I_HINGE, water_depth=10.9, rho=1000.0, g=9.81,
        flap_width=18.0, hinge_z=-8.9, flap_top_z=2.1, meta={"source": str(WAMIT_1), "dof": "pitch"})


@pytest.fixture(scope="module")
def wamit_hydro():
    return wamit_hinge_hydro()


@pytest.mark.parametrize("period, damping", [(8.0, 4e7), (5.0, 4e7), (12.0, 1.2e4)])
def test_time_domain_matches_the_wamit_frequency_response(wamit_hydro, period, damping):
    h, omega, amp = wamit_hydro, 2 * math.pi / period, 1.25
    z = (np.interp(omega, h.omega, h.radiation_damping) + damping
         + 1j * (omega * (h.inertia_hinge + np.interp(omega, h.omega, h.added_mass)) - h.hydrostatic_stiffness / omega))
    theta = abs(h.excitation_at(omega) * amp / (1j * omega * z))
    sim = FlapSimulator(h, regular_wave(2 * amp, period, ramp_time=60.0, water_depth=10.9), 0.1)
    rows = sim.run(ImpedanceCommand(damping=damping), 4000)
    t, pitch = rows[:, 0], rows[:, OUTPUT_FIELDS.index("pitch")]
    sel = t >= 400.0 - int(200 / period) * period - 1e-9
    basis = np.c_[np.cos(omega * t[sel]), np.sin(omega * t[sel]), np.ones(sel.sum())]
    coef = np.linalg.lstsq(basis, pitch[sel], rcond=None)[0]
    assert math.hypot(coef[0], coef[1]) == pytest.approx(theta, rel=0.01)
