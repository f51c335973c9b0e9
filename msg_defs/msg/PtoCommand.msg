# The PTO command for the step that starts at `header.stamp` (the lockstep protocol: docs/control.md).
# Two kinds:
# - a torque command: damping = stiffness = torque_offset = 0; `torque` is applied, held over the step;
# - an impedance command: inside the step the torque on the flap is
#     torque_pto(t) = clip(-(damping * pitch_rate(t) + stiffness * pitch(t)) + torque_offset, -torque_limit, torque_limit)
#   so linear laws act without a sample delay; `torque` must then be that law at the answered state
#   (the plant refuses a command whose torque and gains disagree, rather than drop one of them).
# The plant also clips to its own torque limit (flap_dynamics' `torque_limit`, if set).
std_msgs/Header header          # stamp: simulation time [s] of the flap state this answers; frame_id: 'hinge'
string run_id                   # the run this message belongs to [-] (nodes ignore other runs')
uint64 step                     # step index k [-] of the flap state this answers
float64 torque                  # PTO torque on the flap at the state of step k [N m] (a torque command's torque)
string control_law              # 'damper', 'spring_damper', 'optimal_passive', ...
float64 damping                 # damping gain [N m s/rad]
float64 stiffness               # stiffness gain [N m/rad]
float64 torque_offset           # feed-forward torque [N m]
float64 torque_limit            # saturation [N m]; 0 or +inf = none
string[] gain_names             # extra gains of the law, by name
float64[] gain_values           # their values, SI units [as named]
