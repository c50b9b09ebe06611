# Tuned by quadsitl tune: smc mpso, loop all, 2 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller smc --loop all --algo mpso --trials 2 --budget 300 --evaluator batch --gains bench/vehicle-base/smc.yaml --delays 0ms,10ms --jitter 1ms --loss 5% --combine worst --search-span 4 --objective total --scenario roll=helix-start-esc,triangle-start-esc --scenario pitch=helix-start-esc,triangle-start-esc --scenario yaw=helix-start-esc,triangle-start-esc --scenario altitude=helix-start-esc,triangle-start-esc --scenario position=helix-start-esc,triangle-start-esc --start-from-base
controller: smc
source: quadsitl tune mpso all
roll:
  k1: 11.963343096939385
  k2: 21.904634195333156
  boundary: 2.0
pitch:
  k1: 15.622699705456597
  k2: 19.571555705925267
  boundary: 2.0
yaw:
  k1: 4.493275260126002
  k2: 9.757035105784022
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
