# The sea at the flap at one simulation step.
std_msgs/Header header          # stamp: simulation time [s] of this step; frame_id: 'world'
string run_id                   # the run this message belongs to [-] (nodes ignore other runs')
uint64 step                     # step index k [-], t = k * dt
float64 elevation               # surface elevation at the flap, ramp included [m]
float64 ramp                    # ramp factor [-], 0..1
float64 hs                      # significant wave height [m]
float64 tp                      # peak period [s]
