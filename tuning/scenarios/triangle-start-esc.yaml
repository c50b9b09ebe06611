name: triangle-start-esc
description: the first 20 s of triangle-esc (from hover onto the curved triangle), for tuning
duration_s: 20.0
physics_rate_hz: 1000
actuator: esc
seed: 1
reference: {kind: triangle, amplitude_m: 6.0, rate_rad_s: 0.033, z_offset_m: -8.0}
wind:   # the paper's gusty wind, as on helix-esc
  mean_force_n: [0.3, 0.2, 0.0]
  gust_force_std_n: 0.5
  gust_moment_std_nm: 0.005
  correlation_time_s: 2.0
