# Tuned by quadsitl tune: pd ga, loop all, 10 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller pd --loop all --algo ga --budget 90 --evaluator batch --gains bench/vehicle-base/pd.yaml --population 20 --delays 0ms,10ms --jitter 1ms --loss 5% --combine worst --search-span 4 --objective total --validate helix-esc,triangle-esc --validate-links 3 --validate-objective nrmse --scenario roll=helix-start-esc,triangle-start-esc --scenario pitch=helix-start-esc,triangle-start-esc --scenario yaw=helix-start-esc,triangle-start-esc --scenario altitude=helix-start-esc,triangle-start-esc --scenario position=helix-start-esc,triangle-start-esc --start-from-base
controller: pd
source: quadsitl tune ga all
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
  kp: 36.17937822025178
  kd: 11.067962488611105
x:
  kp: 10.0
  kd: 4.653413053920188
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
