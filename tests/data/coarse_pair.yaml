# Two coarse WEC-Sim flaps (coarse_device.yaml) in a row, 4 m between flap edges: for fast tests
# of the array twin (its multi-body BEM takes seconds).
name: coarse_pair
device: coarse_device.yaml
row:
  count: 2
  gap: 4.0        # [m]
hydro:
  n_omega: 14
