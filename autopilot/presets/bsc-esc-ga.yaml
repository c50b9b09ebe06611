# Tuned by quadsitl tune: bsc ga, loop all, 2 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller bsc --loop all --algo ga --trials 2 --budget 300 --evaluator batch --gains bench/vehicle-base/bsc.yaml --delays 0ms,10ms --jitter 1ms --loss 5% --combine worst --search-span 4 --objective total --scenario roll=helix-start-esc,triangle-start-esc --scenario pitch=helix-start-esc,triangle-start-esc --scenario yaw=helix-start-esc,triangle-start-esc --scenario altitude=helix-start-esc,triangle-start-esc --scenario position=helix-start-esc,triangle-start-esc --start-from-base
controller: bsc
source: quadsitl tune ga all
roll:
  c1: 12.695780365524731
  c2: 10.193
pitch:
  c1: 8.914932384098154
  c2: 13.795614758563591
yaw:
  c1: 17.584
  c2: 3.290533390882917
altitude:
  c1: 4.630297087324878
  c2: 5.9894773059255035
x:
  kp: 4.20297301630002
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
