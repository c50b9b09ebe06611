name: step-yaw
description: 5 deg yaw step from hover, as in the paper's Figures 8-10 and Tables 6-8
duration_s: 2.0
physics_rate_hz: 1000
actuator: ideal
seed: 0
reference: {kind: steps, axis: yaw, times_s: [0.0], values: [5.0]}   # degrees
wind: {}   # calm air
