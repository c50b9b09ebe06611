# Hand-made base gains the physical-vehicle study started from until it tuned from the bounds
# (docs/tuning.md); kept as a comparison and for tests. For BSC: the closed loop
# of the PD base made critically damped at the PD base's natural frequency w = sqrt(kp / I):
# c1 = c2 = sqrt(w^2 - 1), so that e'' + (c1 + c2) e' + (1 + c1 c2) e = e'' + 2 sqrt(w^2 - 1) e'
# + w^2 e = 0. Position loop and options are the PD base's.
controller: bsc
source: vehicle-study base (bsc)
roll:
  c1: 10.193
  c2: 10.193
pitch:
  c1: 10.018
  c2: 10.018
yaw:
  c1: 4.396
  c2: 4.396
altitude:
  c1: 4.345
  c2: 4.345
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
