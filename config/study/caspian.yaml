# The three-port study (`oswec study`): Anzali, Nowshahr and Amirabad on the southern Caspian coast.
# Units: SI. Paths are relative to the repository root. See docs/study.md.
name: caspian
description: the published three-port comparison, on the synthetic demonstration hindcast by default
hindcast: data/demo/caspian_demo_hindcast.nc   # SYNTHETIC; `--hindcast PATH` for real data
sites: config/sites.yaml
ports: [Nowshahr, Anzali, Amirabad]
assessment:
  spectrum: pm          # shape for J and Te = 0.857 Tp
  outlier_sigma: 5.0
sea_state:
  choice: point_mean    # PM spectrum of the chosen point's record-mean Hm0 and Tp
  spectrum: pm
  seed: 1
  n_components: 300
design:                 # oswec_ros.design: width from the natural pitch period (BEM sweep, coarse)
  criterion: natural_period
  target_period: 15.0   # [s]
  widths: [10, 14, 18, 22, 26, 30]   # [m]
  panel_size: 1.0       # [m]
  n_omega: 30
bem:                    # the designs' databases for the twin runs
  panel_size: 0.5       # [m]
  n_omega: 60
  omega_min: 0.05       # [rad/s]
  omega_max: 5.0        # [rad/s]
runs:
  duration: 400.0       # [s]
  ramp_time: 100.0      # [s] (25 Tp of 4 s, the study's)
  dt: 0.1               # [s]
  twin_config: config/twin/default.yaml
  mode: lockstep
pto_cases:
  - {name: study, law: damper, damping: 12000.0}   # [N m s/rad], Table 4-2 as printed (WEC-Sim's OSWEC example value)
  - {name: study-kilo, law: damper, damping: 1.2e7}  # [N m s/rad], Table 4-2 read as 12000 kN m s/rad
  - {name: optimal, law: optimal_passive}          # tuned to each port's sea state
width_sweep:            # headless chain runs
  widths: [18, 19, 20, 21, 22, 23]   # [m]
  bem: {panel_size: 1.0, n_omega: 30, omega_min: 0.05, omega_max: 5.0}
bags_dir: bags
