# Seed Fig "bc": every prediction of the map is offset by -5 % of the target apex.
description: "Map output offset by -5 % of X* (Fig bc)"
strides: 60
map_output_bias: -0.05
