# Seed Fig "d-1": the map's damping is 10 % below the plant's.
description: "Map damping 10 % below the plant (Fig d-1)"
strides: 60
map_damping_error: -0.1
