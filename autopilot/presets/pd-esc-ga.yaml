# Tuned by quadsitl tune: pd ga, loop all, 2 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller pd --loop all --algo ga --trials 2 --budget 300 --evaluator batch --gains bench/vehicle-base/pd.yaml --delays 0ms,10ms --jitter 1ms --loss 5% --combine worst --search-span 4 --objective total --scenario roll=helix-start-esc,triangle-start-esc --scenario pitch=helix-start-esc,triangle-start-esc --scenario yaw=helix-start-esc,triangle-start-esc --scenario altitude=helix-start-esc,triangle-start-esc --scenario position=helix-start-esc,triangle-start-esc --start-from-base
controller: pd
source: quadsitl tune ga all
roll:
  kp: 1.5
  kd: 0.25
pitch:
  kp: 1.5
  kd: 0.24977124310563914
yaw:
  kp: 1.350811430344637
  kd: 0.3646871869164323
altitude:
  kp: 51.50389906872458
  kd: 8.577888246144992
x:
  kp: 9.009264831094617
  kd: 5.0
  ki: 10.0
y:
  kp: 10.388747260114933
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
