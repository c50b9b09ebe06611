name: updown-roll
description: up-down-up roll test of the paper's Figures 11-13 (5 deg, -5 deg, 5 deg)
duration_s: 6.0
physics_rate_hz: 1000
actuator: ideal
seed: 0
reference: {kind: steps, axis: roll, times_s: [0.0, 2.0, 4.0], values: [5.0, -5.0, 5.0]}   # degrees
wind: {}   # calm air
