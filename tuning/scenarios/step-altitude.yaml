name: step-altitude
description: 2 m climb from hover, as in the paper's Figure 7 and Table 9
duration_s: 5.0
physics_rate_hz: 1000
actuator: ideal
seed: 0
reference: {kind: steps, axis: altitude, times_s: [0.0], values: [2.0]}   # metres of height
wind: {}   # calm air
