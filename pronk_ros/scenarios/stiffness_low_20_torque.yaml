# Ablation: Fig "s-2" (map stiffness 20 % below the plant's) with the constant-torque SLIP-T
# inputs (the earlier sessions' default).
description: "Map stiffness 20 % below the plant, constant-torque SLIP-T inputs (ablation)"
strides: 60
map_stiffness_error: -0.2
input_set: torque
