# The sea at the flap at one simulation step.
builtin_interfaces/Time stamp   # simulation time [s] of this step
uint64 step                     # step index k [-], t = k * dt
float64 elevation               # surface elevation at the flap, ramp included [m]
float64 ramp                    # ramp factor [-], 0..1
float64 hs                      # significant wave height [m]
float64 tp                      # peak period [s]
