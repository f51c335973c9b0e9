# Flap designed by `oswec design --site Amirabad` for its most energetic point Amirabad-1
# (depth 8.00 m; Hm0 0.82 m, Tp 4.47 s, J 2.23 kW/m; from data/demo/caspian_demo_hindcast.nc (SYNTHETIC demonstration data)).
# Height: 1 m above still water, hinge 2 m above the bed, thickness 1.8 m (the study's rule).
# Base 18 x 1.8 x 1.8 m (the study's, Table 4-2). The flap starts at its hinge,
# 0.2 m above the base top (an open gap): the study's flap heights are measured from the rotation point
# (paper lines 268-271 and 277-278; docs/hydro.md, 'Port designs: the gap over the base').
# Width 22 m by the natural_period criterion (T_n = 15 s) from the BEM sweep 10, 14, 18, 22, 26, 30 m (coarse mesh):
# natural pitch period 14.96 s, capture factor 0.558 in that sea state.
# Mass and inertia scaled from the WEC-Sim flap (mean density 356.3 kg/m^3, centre of gravity
# 5/11 of the height above the hinge, inertia about it scaled with m (H^2 + t^2)).
# PTO damping: the optimal constant damping in that sea state (frequency domain).
name: amirabad
water_depth: 8.0
flap:
  width: 22.0
  thickness: 1.8
  freeboard: 1.0
  hinge_height: 2.0
  base_gap: 0.2
base:
  width: 18.0
  length: 1.8
  height: 1.8
  present: true
mass:
  mass: 98777.7777777778
  cog_z: -2.8181818181818183
  pitch_inertia_cog: 605018.9597195393
pto:
  kind: optimal_passive
  damping: 19159424.872968264
  stiffness: 0.0
hydro:
  rho: 1025.0
  g: 9.81
  omega_min: 0.05
  omega_max: 5.0
  n_omega: 60
  wave_directions:
  - 0.0
  panel_size: 0.5
  lid: true
  symmetry: true
