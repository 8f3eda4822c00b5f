# Fig "0" with the SLIP-T input set pinned (touchdown angle and a constant stance hip torque,
# r_td = r_lo = l0), which the Slimpod's hip torques embed without a rest-length switch.
description: "No miscalibration, SLIP-T inputs (theta_td, hip torque)"
strides: 60
input_set: torque
