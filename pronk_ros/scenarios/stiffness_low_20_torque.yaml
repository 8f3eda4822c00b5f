# Ours: Fig "s-2" (map stiffness 20 % below the plant's) with the SLIP-T input set.
description: "Map stiffness 20 % below the plant, SLIP-T inputs (theta_td, hip torque)"
strides: 60
map_stiffness_error: -0.2
input_set: torque
