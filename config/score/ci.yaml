# A reduced, fast sea set for CI (same format as seas.yaml).
ramp_time: 40.0
duration: 160.0
seas:
  - {name: regular_8s,  kind: regular, height: 1.5, period: 8.0}
  - {name: weccc_2_g33, kind: irregular, hs: 1.88, tp: 7.73, spectrum: jonswap, gamma: 3.3, seed: 5, n_components: 120}
