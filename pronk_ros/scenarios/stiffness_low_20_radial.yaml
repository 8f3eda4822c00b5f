# Ablation: Fig "s-2" (map stiffness 20 % below the plant's) with the seed's literal radial
# inputs (theta_td, r_td; r_lo = l0), the main job of the earlier sessions.
description: "Map stiffness 20 % below the plant, radial inputs (theta_td, r_td) (ablation)"
strides: 60
map_stiffness_error: -0.2
input_set: radial
