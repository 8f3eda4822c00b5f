# Ours: a payload of +20 % body mass is added mid-run; the map keeps the old mass.
description: "Payload step: +20 % body mass at stride 40"
strides: 100
plant_changes:
  - {parameter: mass, fraction: 0.2, start: 40, end: 40}
