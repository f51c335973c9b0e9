"""Frequency domain of the array, the interaction factor q and the spacing sweep (no ROS).

Linear theory, ``e^{+i w t}``: with flap i's PTO damping c_i and stiffness k_i, the pitches
``Theta`` (N) per unit wave amplitude obey ``(i w (Z(w) + diag c) + diag k) Theta = X`` with
the array's impedance ``Z = B + i (w (diag I_h + A) - diag C_h / w)`` (N x N: the couplings
are its off-diagonal terms). One flap gives :func:`oswec_ros.frequency.frequency_response`.

Interaction factor (Babarit 2013): ``q = P_array / sum_i P_isolated(c_i)``, the array's mean
power over that of the same flaps, with the same PTOs, each alone in the same sea; q > 1 is
constructive interaction. :func:`spacing_sweep` gives q of a transverse row per gap, sea state
and heading.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import xarray as xr

from ..frequency import optimal_passive_damping, passive_mean_power
from ..hydro.coefficients import ArrayHydro, HingeHydro
from ..progress import Progress, report
from ..waves import WaveField
from .layout import FlapArray, row_positions


def array_impedance(hydro: ArrayHydro, omega) -> np.ndarray:
    """``Z(w) = B + i (w (diag I_h + A) - diag C_h / w)`` (len(omega), N, N) [N m s/rad]."""
    omega = np.atleast_1d(np.asarray(omega, float))
    a = hydro.added_mass_at(omega) + np.diag(hydro.inertia_hinge)
    b = hydro.damping_at(omega)
    c = np.diag(hydro.hydrostatic_stiffness)
    return b + 1j * (omega[:, None, None] * a - c / omega[:, None, None])


def array_response(hydro: ArrayHydro, omega, *, damping, stiffness=0.0, direction: float = 0.0) -> np.ndarray:
    """Pitch of every flap per unit wave amplitude (len(omega), N) [rad/m] (complex, e^{+i w t});
    ``damping`` c [N m s/rad] and ``stiffness`` k [N m/rad]: a value or one per flap."""
    omega = np.atleast_1d(np.asarray(omega, float))
    n = hydro.n_flaps
    c = np.broadcast_to(np.asarray(damping, float), (n,))
    k = np.broadcast_to(np.asarray(stiffness, float), (n,))
    lhs = 1j * omega[:, None, None] * (array_impedance(hydro, omega) + np.diag(c)) + np.diag(k)
    return np.linalg.solve(lhs, hydro.excitation_at(omega, direction)[..., None])[..., 0]


def array_mean_power(hydro: ArrayHydro, wave: WaveField, damping, stiffness=0.0) -> np.ndarray:
    """Mean absorbed power of each flap (N,) [W]: ``sum_j c_i (w_j |Theta_ij| a_j)^2 / 2``."""
    c = np.broadcast_to(np.asarray(damping, float), (hydro.n_flaps,))
    rao = array_response(hydro, wave.omega, damping=c, stiffness=stiffness, direction=wave.direction)
    return 0.5 * c * np.sum((wave.omega[:, None] * np.abs(rao) * wave.amplitude[:, None]) ** 2, axis=0)


@dataclass(frozen=True)
class Interaction:
    """q [-] of one sea state; ``power`` (N,) [W] per flap in the array, ``isolated`` (N,) [W] each
    flap alone with its damping ``damping`` (N,) [N m s/rad]."""

    q: float
    power: np.ndarray
    isolated: np.ndarray
    damping: np.ndarray


def interaction_factor(hydro: ArrayHydro, isolated: HingeHydro, wave: WaveField, damping=None) -> Interaction:
    """q = sum P_array / sum P_isolated in ``wave``; ``damping`` (value or per flap) defaults to the
    isolated flap's optimal passive damping in that sea (:func:`oswec_ros.frequency.optimal_passive_damping`)."""
    if damping is None:
        damping = optimal_passive_damping(isolated, wave)
    c = np.broadcast_to(np.asarray(damping, float), (hydro.n_flaps,)).copy()
    power = array_mean_power(hydro, wave, c)
    alone = np.array([passive_mean_power(isolated, wave, ci) for ci in c])
    return Interaction(float(np.sum(power) / np.sum(alone)), power, alone, c)


def spacing_sweep(array: FlapArray, gaps: Sequence[float], waves: Sequence[WaveField], *, hydro_fn,
                  isolated: HingeHydro, progress: Progress | None = None) -> xr.Dataset:
    """q, array power and isolated power of ``array``'s N flaps placed in a transverse row at each gap.

    ``hydro_fn(FlapArray) -> ArrayHydro`` gives each layout's database (e.g. the cached
    :func:`oswec_ros.array.get_array_hydro`); ``isolated`` is the single flap's. Dimensions
    (gap, sea_state, flap); each sea state's kind, Hs/H, Tp/T and heading are coordinates.
    """
    gaps = [float(g) for g in gaps]
    n = array.n_flaps
    q = np.empty((len(gaps), len(waves)))
    power = np.empty((len(gaps), len(waves), n))
    alone = np.empty_like(power)
    coupling = np.empty(len(gaps))
    for a, gap in enumerate(gaps):
        report(progress, a, len(gaps), f"[bold]spacing sweep[/] gap {gap:g} m")
        layout = array.with_positions(row_positions(array.device, n, gap), name=f"{array.name}_gap{gap:g}")
        hydro = hydro_fn(layout)
        coupling[a] = float(np.max(hydro.coupling() - np.eye(n))) if n > 1 else 0.0
        for s, wave in enumerate(waves):
            r = interaction_factor(hydro, isolated, wave)
            q[a, s], power[a, s], alone[a, s] = r.q, r.power, r.isolated
    report(progress, len(gaps), len(gaps), "[bold]spacing sweep[/]")
    return xr.Dataset(
        {"q": (("gap", "sea_state"), q, {"units": "1", "long_name": "interaction factor P_array / (N P_isolated)"}),
         "power": (("gap", "sea_state", "flap"), power, {"units": "W", "long_name": "mean power of each flap in the array"}),
         "isolated_power": (("gap", "sea_state", "flap"), alone, {"units": "W", "long_name": "same flap alone"}),
         "max_coupling": ("gap", coupling, {"units": "1", "long_name": "largest |B_ij| / sqrt(B_ii B_jj), i != j"})},
        coords={"gap": ("gap", gaps, {"units": "m", "long_name": "gap between neighbouring flap edges"}),
                "flap": ("flap", np.arange(1, n + 1)),
                "kind": ("sea_state", [w.kind for w in waves]),
                "hs": ("sea_state", [float(w.hs) for w in waves], {"units": "m"}),
                "tp": ("sea_state", [float(w.tp) for w in waves], {"units": "s"}),
                "heading": ("sea_state", [float(w.direction) for w in waves], {"units": "rad"})},
        attrs={"array": array.name, "n_flaps": n, "device": array.device.name,
               "damping": "each sea state's optimal passive damping of the isolated flap, on every flap"})
