"""Time per step of the built-in controllers (the MPC's target: <= 20 ms), printed.

    .venv/bin/python benchmarks/bench_control.py

Analytic flap and the WEC-Sim flap (cached hydro), irregular JONSWAP Hs 1.88 m, Tp 7.73 s, 200 s at
0.1 s, torque limit 2 MN m, stroke 0.45 rad.
"""

from __future__ import annotations

import numpy as np

from oswec_ros.chain import simulate
from oswec_ros.control import ControllerPto, Limits, load_controller, plant_description
from oswec_ros.waves import irregular_wave


def bench(label, hydro, names=("optimal_passive", "reactive", "latching", "pi_velocity", "mpc")):
    wave = irregular_wave(1.88, 7.73, spectrum="jonswap", seed=5, n_components=200,
                          water_depth=hydro.water_depth, ramp_time=40.0)
    limits = Limits(torque_limit=2.0e6, stroke_limit=0.45)
    for name in names:
        pto = ControllerPto(load_controller(name), plant_description(hydro, 0.1, limits=limits, sea_state=wave))
        simulate(hydro, wave, pto, 200.0, 0.1, water_depth=hydro.water_depth)
        t = np.asarray(pto.step_times) * 1e3
        print(f"{label:10s} {name:16s} mean {t.mean():7.3f} ms  p95 {np.percentile(t, 95):7.3f} ms  "
              f"max {t.max():7.3f} ms  (radiation order {pto.plant.radiation.order})")


if __name__ == "__main__":
    from oswec_ros import hydro as hydro_pkg
    from oswec_ros.config import load_device
    from oswec_ros.hydro.analytic import analytic_hydro
    bench("analytic", analytic_hydro())
    bench("wecsim", hydro_pkg.get_hydro(load_device("config/devices/wecsim_oswec.yaml")))
