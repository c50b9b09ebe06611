name: helix-start-esc
description: the first 20 s of helix-esc (start from hover onto the moving helix), for tuning
duration_s: 20.0
physics_rate_hz: 1000
actuator: esc
seed: 1
reference: {kind: helix, radius_m: 8.0, rate_rad_s: 0.1, climb_m_s: -0.2, z0_m: -2.0}
wind:
  mean_force_n: [0.3, 0.2, 0.0]
  gust_force_std_n: 0.5
  gust_moment_std_nm: 0.005
  correlation_time_s: 2.0
