name: updown-altitude
description: up-down-up altitude test of the paper's Figure 14 (2 m up, back down, up again)
duration_s: 12.0
physics_rate_hz: 1000
actuator: ideal
seed: 0
reference: {kind: steps, axis: altitude, times_s: [0.0, 4.0, 8.0], values: [2.0, 0.0, 2.0]}   # metres of height
wind: {}   # calm air
