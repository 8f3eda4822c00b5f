# Ablation: Fig "s-2" (map stiffness 20 % below the plant's) on the earlier sessions' bilateral
# contact (legs may pull on the ground, no friction cone), traction SLIP-T inputs.
description: "Map stiffness 20 % below the plant, bilateral contact (ablation)"
strides: 60
map_stiffness_error: -0.2
contact: bilateral
