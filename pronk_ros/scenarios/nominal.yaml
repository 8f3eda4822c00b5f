# Seed Fig "0": the map's parameters match the plant's; adaptation absorbs the map's own error.
description: "No miscalibration (Fig 0)"
strides: 60
