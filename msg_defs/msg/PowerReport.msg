# The power meter's report at one step. Absorbed power > 0.
std_msgs/Header header          # stamp: simulation time [s]; frame_id: 'hinge'
string run_id                   # the run this message belongs to [-] (nodes ignore other runs')
uint64 step                     # step index k [-]
float64 power                   # instantaneous absorbed power -torque_pto * pitch_rate [W]
float64 power_mean              # running mean of absorbed power since t = 0 [W]
float64 energy                  # absorbed energy since t = 0 [J]
float64 wave_power_per_metre    # incident wave energy flux per metre of crest [W/m]
float64 capture_width           # power_mean / wave_power_per_metre [m]
float64 capture_factor          # capture_width / flap width [-]
