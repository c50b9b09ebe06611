# Tuned by quadsitl tune: smc mpso, loop all, 10 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller smc --loop all --algo mpso --evaluator batch --actuator esc
controller: smc
source: quadsitl tune mpso all
roll:
  k1: 10.0
  k2: 20.0
  boundary: 2.0
pitch:
  k1: 10.0
  k2: 20.0
  boundary: 2.0
yaw:
  k1: 5.0
  k2: 10.0
  boundary: 2.0
altitude:
  k1: 5.0
  k2: 10.0
  boundary: 2.0
x:
  kp: 9.821368478506628
  kd: 6.559201043551707
  ki: 24.001354730913278
y:
  kp: 9.821368478506628
  kd: 6.559201043551707
  ki: 24.001354730913278
options:
  inner_rate_hz: 500.0
  outer_rate_hz: 100.0
  tilt_limit_deg: 35.0
  attitude_input: torque
  input_factors: exact
  smc_rate_term: derived
  bsc_second_error: derived
  law_angle_unit: rad
  saturation: airframe
  max_thrust_to_weight: 2.0
  mixer: airmode
  tilt_rate_limit_deg_s: 90.0
  climb_rate_max_m_s: 1.0
  descent_rate_max_m_s: 0.5
  vertical_accel_max_m_s2: 1.0
  horizontal_speed_max_m_s: 3.0
  horizontal_accel_max_m_s2: 1.0
  acceleration_feedforward: 0.0
