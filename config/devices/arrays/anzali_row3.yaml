# A transverse row of three copies of the anzali flap designed by `oswec design` (../anzali.yaml),
# each on its own base, 10 m between neighbouring flap edges, centred on y = 0, head seas.
# The array BEM uses a coarser mesh than the single flap (3 flaps: ~9x the cost per frequency);
# its database is computed on the first run (oswec array hydro) and cached.
name: anzali_row3
device: ../anzali.yaml
row:
  count: 3
  gap: 10.0       # [m] between flap edges (the bases are 18 m wide)
hydro:
  panel_size: 0.8   # [m]
  n_omega: 30
