# Hand-made base gains the physical-vehicle study started from until it tuned from the bounds
# (docs/tuning.md); kept as a comparison and for tests. For SMC: the closed loop
# of the PD base made critically damped at the PD base's natural frequency w = sqrt(kp / I)
# (inertia or mass of the loop): k1 = w, boundary 2, k2 = 2 w, so that inside the layer the
# error obeys e'' + (k1 + k2 / boundary) e' + k1 k2 / boundary e = 0 = e'' + 2 w e' + w^2 e.
# (A narrower layer, 0.5, caps the correction at k2 = w / 2 rad/s^2 and diverges.) Position
# loop and options are the PD base's.
controller: smc
source: vehicle-study base (smc)
roll:
  k1: 10.242
  k2: 20.484
  boundary: 2.0
pitch:
  k1: 10.067
  k2: 20.134
  boundary: 2.0
yaw:
  k1: 4.508
  k2: 9.016
  boundary: 2.0
altitude:
  k1: 4.459
  k2: 8.918
  boundary: 2.0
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
