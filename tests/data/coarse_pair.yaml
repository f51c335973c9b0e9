# Two coarse WEC-Sim flaps (coarse_device.yaml) in a row, 4 m between flap edges: for fast tests
# of the array twin (its multi-body BEM takes seconds). Each flap's damping is tuned to the sea
# on its own coefficients (optimal_passive).
name: coarse_pair
device: coarse_device.yaml
row:
  count: 2
  gap: 4.0        # [m]
pto: {kind: optimal_passive}
hydro:
  n_omega: 14
