name: step-position
description: 0.5 m north and 0.5 m east from hover at 2 m, the outer position loop's tuning step (small-angle regime of eq. 55)
duration_s: 5.0
physics_rate_hz: 1000
actuator: ideal
seed: 0
reference: {kind: point, start_ned_m: [0.0, 0.0, -2.0], target_ned_m: [0.5, 0.5, -2.0], time_s: 0.0}
wind: {}   # calm air
