# The scorecard's sea states (oswec score). Units SI. Each: name, kind regular (height, period)
# or irregular (hs, tp, spectrum, gamma, seed); duration [s] of the run after the ramp.
# WECCCOMP-like: WECCCOMP's three tank seas (Hs 0.0208/0.0625/0.1042 m, Tp 0.988/1.412/1.836 s,
# Wavestar 1:20 model) Froude-scaled by a length factor 30 (Hs x 30, Tp x sqrt 30), each with
# JONSWAP gamma 1 and 3.3: six irregular seas. Then two regular seas and the three ports'
# representative seas of the demonstration hindcast (docs/study.md).
ramp_time: 100.0   # [s]
duration: 600.0    # [s] scored window after the ramp
seas:
  - {name: weccc_1_g1,  kind: irregular, hs: 0.62, tp: 5.41,  spectrum: jonswap, gamma: 1.0, seed: 1}
  - {name: weccc_2_g1,  kind: irregular, hs: 1.88, tp: 7.73,  spectrum: jonswap, gamma: 1.0, seed: 2}
  - {name: weccc_3_g1,  kind: irregular, hs: 3.13, tp: 10.06, spectrum: jonswap, gamma: 1.0, seed: 3}
  - {name: weccc_1_g33, kind: irregular, hs: 0.62, tp: 5.41,  spectrum: jonswap, gamma: 3.3, seed: 4}
  - {name: weccc_2_g33, kind: irregular, hs: 1.88, tp: 7.73,  spectrum: jonswap, gamma: 3.3, seed: 5}
  - {name: weccc_3_g33, kind: irregular, hs: 3.13, tp: 10.06, spectrum: jonswap, gamma: 3.3, seed: 6}
  - {name: regular_8s,  kind: regular, height: 1.5, period: 8.0}
  - {name: regular_12s, kind: regular, height: 1.5, period: 12.0}
  - {name: anzali,      kind: irregular, hs: 1.00, tp: 4.66, spectrum: pm, seed: 7}
  - {name: nowshahr,    kind: irregular, hs: 0.98, tp: 4.63, spectrum: pm, seed: 8}
  - {name: amirabad,    kind: irregular, hs: 0.82, tp: 4.47, spectrum: pm, seed: 9}
