# Tuned by quadsitl tune: pd mpso, loop all, 10 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller pd --loop all --algo mpso --evaluator batch --actuator esc
controller: pd
source: quadsitl tune mpso all
roll:
  kp: 1.50665871770825
  kd: 0.2277979428285529
pitch:
  kp: 1.5593390924532937
  kd: 0.2357629058645163
yaw:
  kp: 0.615
  kd: 0.246
altitude:
  kp: 53.60135059009279
  kd: 12.168597323988486
x:
  kp: 10.34096639753324
  kd: 4.2899949823339485
  ki: 9.697285016434815
y:
  kp: 10.34096639753324
  kd: 4.2899949823339485
  ki: 9.697285016434815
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
