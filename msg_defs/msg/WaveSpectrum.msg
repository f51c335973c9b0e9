# The discretised wave field the sea-state node uses; published once (transient-local).
# Surface elevation at the flap: eta(t) = ramp(t) * sum_j amplitudes[j] * cos(frequencies[j] * t + phases[j]).
std_msgs/Header header          # stamp: simulation time of publication [s]; frame_id: 'world'
string run_id                   # the run this message belongs to [-] (nodes ignore other runs')
string kind                     # 'regular', 'pm', 'jonswap', 'user', 'measured'
float64[] frequencies           # component angular frequencies [rad/s]
float64[] amplitudes            # component amplitudes [m] (not heights)
float64[] phases                # component phases [rad]
float64 direction               # propagation direction [rad], 0 = towards +x (head seas on the flap)
int64 seed                      # seed of the random phases [-]; -1 when not random
float64 hs                      # significant wave height [m] (wave height H for a regular wave)
float64 tp                      # peak period [s] (period T for a regular wave)
float64 water_depth             # still-water depth [m]
float64 ramp_time               # ramp duration [s]; 0 = no ramp
float64 energy_flux             # incident wave energy flux per metre of crest [W/m]
