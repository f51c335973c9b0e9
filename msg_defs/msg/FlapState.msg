# The flap's state at one step, with the breakdown of the loads on it.
# Pitch theta is positive when the flap top moves towards +x (down-wave). Torques are about the
# hinge axis and forces are along x, both acting ON the flap; total = sum of the other terms.
# Sign convention of power (everywhere in oswec_ros): absorbed power P = -torque_pto * pitch_rate > 0.
std_msgs/Header header          # stamp: simulation time [s]; frame_id: 'hinge'
string run_id                   # the run this message belongs to [-] (nodes ignore other runs')
uint64 step                     # step index k [-]
float64 pitch                   # theta [rad]
float64 pitch_rate              # theta' [rad/s]
float64 pitch_acceleration      # theta'' [rad/s^2]
float64 surge_top               # surge displacement of the flap top [m]
float64 torque_excitation       # wave excitation torque [N m]
float64 torque_radiation        # radiation memory (convolution) torque [N m]
float64 torque_added_mass       # infinite-frequency added-mass torque -A_inf theta'' [N m]
float64 torque_hydrostatic      # hydrostatic + gravity restoring torque -C_h theta [N m]
float64 torque_drag             # quadratic viscous drag torque [N m] (0 unless enabled)
float64 torque_pto              # PTO torque on the flap [N m]
float64 torque_total            # sum of the torques above [N m]
float64 force_excitation        # wave excitation surge force [N]
float64 force_radiation         # radiation memory surge force [N]
float64 force_added_mass        # infinite-frequency added-mass surge force [N]
float64 force_hydrostatic       # hydrostatic surge force [N] (zero in linear theory)
float64 force_drag              # quadratic viscous drag surge force [N] (0 unless enabled)
float64 force_pto               # surge force of the PTO torque at the flap's centre of pressure [N]
float64 force_total             # sum of the forces above [N]
