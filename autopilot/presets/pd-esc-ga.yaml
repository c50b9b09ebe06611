# Tuned by quadsitl tune: pd ga, loop all, 10 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller pd --loop all --algo ga --evaluator batch --actuator esc
controller: pd
source: quadsitl tune ga all
roll:
  kp: 1.2299455432008424
  kd: 0.18687816973670157
pitch:
  kp: 1.2729506321239488
  kd: 0.19341237147574708
yaw:
  kp: 0.944848634992548
  kd: 0.38326595936825414
altitude:
  kp: 62.363268792110574
  kd: 10.531450717942564
x:
  kp: 10.681198103607219
  kd: 4.535994778165664
  ki: 9.985047225169776
y:
  kp: 10.681198103607219
  kd: 4.535994778165664
  ki: 9.985047225169776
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
