# The WEC-Sim OSWEC on a coarse mesh and few frequencies: for fast tests of the twin and the CLI.
name: coarse_oswec
water_depth: 10.9
flap: {width: 18.0, thickness: 1.8, freeboard: 2.1, hinge_height: 2.0}
base: {width: 18.04, length: 1.8, height: 1.5}
mass: {mass: 127000.0, cog_z: -3.9, pitch_inertia_cog: 1.85e6}
pto: {kind: damper, damping: 12000.0}
hydro:
  rho: 1000.0
  g: 9.81
  omega_min: 0.1
  omega_max: 4.0
  n_omega: 20
  wave_directions: [0.0]
  panel_size: 1.5
