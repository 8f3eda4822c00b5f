# Seed Fig "s-2": the map's stiffness is 20 % below the plant's.
description: "Map stiffness 20 % below the plant (Fig s-2)"
strides: 60
map_stiffness_error: -0.2
