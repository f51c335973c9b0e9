# The PTO command for the step that starts at `header.stamp`: an impedance command.
# Inside the step the torque on the flap is
#   torque_pto(t) = clip(-(damping * pitch_rate(t) + stiffness * pitch(t)) + torque_offset, -torque_limit, torque_limit)
# so linear laws act without a sample delay; a nonlinear law sends damping = stiffness = 0 and its torque as offset.
std_msgs/Header header          # stamp: simulation time [s] of the flap state this answers; frame_id: 'hinge'
string run_id                   # the run this message belongs to [-] (nodes ignore other runs')
uint64 step                     # step index k [-] of the flap state this answers
float64 torque                  # PTO torque on the flap at the state of step k [N m]
string control_law              # 'damper', 'spring_damper', 'optimal_passive', ...
float64 damping                 # damping gain [N m s/rad]
float64 stiffness               # stiffness gain [N m/rad]
float64 torque_offset           # feed-forward torque [N m]
float64 torque_limit            # saturation [N m]; +inf = none
string[] gain_names             # extra gains of the law, by name
float64[] gain_values           # their values, SI units [as named]
