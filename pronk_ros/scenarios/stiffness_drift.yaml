# Ours: the legs wear; the plant stiffness drifts down 30 % over 200 strides.
description: "Plant stiffness drifts -30 % over 200 strides (wear)"
strides: 240
plant_changes:
  - {parameter: stiffness, fraction: -0.3, start: 20, end: 220}
