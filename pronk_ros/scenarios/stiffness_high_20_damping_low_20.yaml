# Seed Fig "s2d-2": stiffness +20 % and damping -20 % on the map (the caption's reading).
description: "Map stiffness +20 %, damping -20 % (Fig s2d-2)"
strides: 60
map_stiffness_error: 0.2
map_damping_error: -0.2
