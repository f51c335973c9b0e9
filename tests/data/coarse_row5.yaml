# Five coarse WEC-Sim flaps (coarse_device.yaml) in a row, 4 m between flap edges: the largest
# array (MAX_FLAPS) for a quick check of the array twin (its multi-body BEM takes about a minute).
name: coarse_row5
device: coarse_device.yaml
row:
  count: 5
  gap: 4.0        # [m]
pto: {kind: optimal_passive}
hydro:
  n_omega: 14
