# ROS 2 parameters of the twin's nodes (the format of `--ros-args --params-file`).
# `oswec twin` passes this file to every node; `ros2 run oswec_ros <node> --ros-args
# --params-file config/twin/default.yaml` does the same by hand. Units: SI.
# Relative paths are relative to the repository root.
/**:
  ros__parameters:
    device: config/devices/wecsim_oswec.yaml   # device YAML, shared by every node
    dt: 0.1                                    # simulation time step [s]

# The run's defaults are oswec_ros.spec.RunSpec's, the ones `oswec simulate` runs with no option
# (tests/test_spec.py keeps this file equal to them): the same sea, PTO and duration on both paths.
sea_state:
  ros__parameters:
    wave:
      kind: irregular      # regular | irregular
      hs: 2.5              # significant wave height [m] (WEC-Sim's OSWEC example)
      tp: 8.0              # peak period [s]
      spectrum: pm         # pm | jonswap
      seed: 0              # seed of the random phases
      n_components: 500    # wave components [-]
      ramp_time: 100.0     # [s]

flap_dynamics:
  ros__parameters:
    duration: 400.0        # simulated time [s]
    mode: lockstep         # lockstep | realtime
    command_timeout: 2.0   # wall time to wait for a PTO command before the fallback [s]
    fallback: zero         # zero | hold: torque applied when no command came in time
    startup_timeout: 60.0  # wall time to wait for the other nodes [s]

# pto_controller: the PTO is the device file's own `pto` block (the wecsim device's is the
# study's 12000 N m s/rad damper). Override a field with its `pto.*` parameter, e.g.
# `oswec twin --set pto_controller.pto.kind=optimal_passive`. The PTO machine's limits are the
# plant's, shared by every node: `--set /**.torque_limit=2e6` (0 = none, -1 = the device file's).
