# Tuned by quadsitl tune: bsc ga, loop all, 10 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller bsc --loop all --algo ga --evaluator batch --actuator esc
controller: bsc
source: quadsitl tune ga all
roll:
  c1: 10.0
  c2: 10.0
pitch:
  c1: 10.0
  c2: 10.0
yaw:
  c1: 5.0
  c2: 5.0
altitude:
  c1: 8.07702919799082
  c2: 8.347526490239334
x:
  kp: 9.303051942029382
  kd: 6.549848235496238
  ki: 20.66998120207393
y:
  kp: 9.303051942029382
  kd: 6.549848235496238
  ki: 20.66998120207393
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
