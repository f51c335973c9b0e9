# The study reduced for CI (tests/test_study.py): every step, table and figure, on coarse meshes
# and short runs. The numbers mean little; use config/study/caspian.yaml for the study itself.
name: caspian-ci
description: reduced configuration for the tests (coarse BEM, 40 s runs)
hindcast: data/demo/caspian_demo_hindcast.nc
sites: config/sites.yaml
ports: [Nowshahr, Anzali, Amirabad]
sea_state: {choice: point_mean, spectrum: pm, seed: 1, n_components: 80}
design:
  criterion: capture_factor   # picks a swept width: no extra BEM
  widths: [18, 23]            # the width sweep's: their databases are shared
  panel_size: 1.8
  n_omega: 10
bem: {panel_size: 1.8, n_omega: 12, omega_min: 0.2, omega_max: 5.5}
runs: {duration: 40.0, ramp_time: 10.0, dt: 0.1, twin_config: config/twin/default.yaml, mode: lockstep}
pto_cases:
  - {name: study, law: damper, damping: 12000.0}
  - {name: study-kilo, law: damper, damping: 1.2e7}
  - {name: optimal, law: optimal_passive}
width_sweep:
  widths: [18, 23]
  bem: {panel_size: 1.8, n_omega: 12, omega_min: 0.2, omega_max: 5.5}
bags_dir: bags
