# The PTO limits of the scorecard (oswec score --limits). Units SI; omit a key for no limit.
device: config/devices/wecsim_oswec.yaml
torque_limit: 2.0e6    # [N m]
stroke_limit: 0.35     # [rad] (20 deg)
