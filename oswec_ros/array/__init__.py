"""Arrays of flaps: layout files, interaction factor q, array runs and array energy (no ROS).

``layout`` (array device files -> :class:`FlapArray`), ``run`` (headless runs with per-flap PTOs
and the per-flap breakdown), ``interaction`` (frequency domain, interaction factor q, spacing
sweep), ``aep`` (the array's power matrices and MAEP). What serves one flap and N alike lives with
the single flap's: the multi-body BEM, its database and files in :mod:`oswec_ros.hydro`
(:class:`~oswec_ros.hydro.coefficients.ArrayHydro`, :func:`~oswec_ros.hydro.get_array_hydro`), the
N-flap Cummins core in :mod:`oswec_ros.dynamics` (:class:`~oswec_ros.dynamics.plant.Plant`,
:class:`~oswec_ros.dynamics.array_simulator.ArraySimulator`).
"""
