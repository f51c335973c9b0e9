# WEC-Sim's example OSWEC (examples/OSWEC), the reference device the Caspian study reused.
# Geometry and mass from ../shared/data/README.md. z is up, 0 at still water.
name: wecsim_oswec
water_depth: 10.9          # [m]
flap:
  width: 18.0              # [m] along the crest
  thickness: 1.8           # [m] in the wave direction
  freeboard: 2.1           # [m] flap top above still water (WEC-Sim geometry)
  hinge_height: 2.0        # [m] above the seabed -> hinge z = -8.9 m
  base_gap: 0.0            # [m] the flap rests on the base: its bottom at z = -9.4 m, 0.5 m under the hinge
base:
  width: 18.04             # [m]
  length: 1.8              # [m]
  height: 1.5              # [m] top at z = -9.4 m
mass:
  mass: 127000.0           # [kg]
  cog_z: -3.9              # [m]
  pitch_inertia_cog: 1.85e6  # [kg m^2] about the centre of gravity (not the hinge)
pto:
  kind: damper
  damping: 12000.0         # [N m s/rad]
hydro:
  rho: 1000.0              # [kg/m^3] as in WEC-Sim's WAMIT run
  g: 9.81                  # [m/s^2]
  omega_min: 0.05          # [rad/s]
  omega_max: 5.0           # [rad/s]
  n_omega: 60
  wave_directions: [0.0]   # [rad] head seas
  panel_size: 0.4          # [m] the coarsest that meets the WAMIT targets (docs/hydro.md)
