# Hand-made base gains the physical-vehicle study started from until it tuned from the bounds
# (docs/tuning.md); kept as a comparison and for tests. For PD: where every
# tuning trial started (the old --start-from-base, now --start FILE) and the centre of its
# search box (--search-span).
# Made by hand from pd-esc: attitude softened to (1.5, 0.25), altitude (20, 8), position
# (10, 5) with integral 10, air-mode mixer, tilt rate limited to 90 deg/s (docs/tuning.md has
# the scans). In process it flies helix-esc at 99.17 / 99.35 / 99.23 % and triangle-esc at
# 99.16 / 98.29 / 99.42 %, and under 10 ms + 1 ms jitter + 5 % loss at 99.05 / 99.33 / 99.07 %
# and 99.16 / 98.29 / 99.37 %.
# Altitude setpoint limited to 1 m/s up, 0.5 m/s down, 1 m/s^2 (a 2 m step would climb
# the vehicle by metres; trajectories within the limits fly unchanged).
controller: pd
source: vehicle-study base (pd)
roll:
  kp: 1.5
  kd: 0.25
pitch:
  kp: 1.5
  kd: 0.25
yaw:
  kp: 0.5
  kd: 0.2
altitude:
  kp: 20.0
  kd: 8.0
x:
  kp: 10.0
  kd: 5.0
  ki: 10.0
y:
  kp: 10.0
  kd: 5.0
  ki: 10.0
options:
  inner_rate_hz: 500.0
  outer_rate_hz: 100.0
  tilt_limit_deg: 35.0
  attitude_input: torque
  saturation: airframe
  max_thrust_to_weight: 2.0
  mixer: airmode
  tilt_rate_limit_deg_s: 90.0
  climb_rate_max_m_s: 1.0
  descent_rate_max_m_s: 0.5
  vertical_accel_max_m_s2: 1.0
  horizontal_speed_max_m_s: 3.0
  horizontal_accel_max_m_s2: 1.0
