# Fig "s-2" (map stiffness 20 % below the plant's) on the Slimpod pronking on its front and rear
# legs, the middle leg held clear of the ground (stance_legs); the template stays the three
# legs' sum, which the embedding asks of the two (docs/results.md, session 7).
description: "Map stiffness 20 % below the plant, front and rear legs only (stance_legs)"
strides: 60
map_stiffness_error: -0.2
stance_legs: [true, false, true]
