# Ablation: Fig "0" with the constant-torque SLIP-T inputs (touchdown angle and a constant stance
# hip torque, r_td = r_lo = l0), the earlier sessions' default; it asks for tangential force at
# touchdown, where the leg force is near zero.
description: "No miscalibration, constant-torque SLIP-T inputs (theta_td, hip torque) (ablation)"
strides: 60
input_set: torque
