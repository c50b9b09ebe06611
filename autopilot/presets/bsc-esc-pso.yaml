# Tuned by quadsitl tune: bsc mpso, loop all, 10 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller bsc --loop all --algo mpso --budget 90 --evaluator batch --gains bench/vehicle-base/bsc.yaml --population 20 --delays 0ms,10ms --jitter 1ms --loss 5% --combine worst --search-span 4 --objective total --validate helix-esc,triangle-esc --validate-links 3 --validate-objective nrmse --scenario roll=helix-start-esc,triangle-start-esc --scenario pitch=helix-start-esc,triangle-start-esc --scenario yaw=helix-start-esc,triangle-start-esc --scenario altitude=helix-start-esc,triangle-start-esc --scenario position=helix-start-esc,triangle-start-esc --start-from-base
controller: bsc
source: quadsitl tune mpso all
roll:
  c1: 11.68619823620124
  c2: 11.444559475757336
pitch:
  c1: 13.68171332468689
  c2: 7.877783703209509
yaw:
  c1: 8.729273472060495
  c2: 2.903264400320367
altitude:
  c1: 6.961259477015824
  c2: 6.718627027020986
x:
  kp: 7.128910682614633
  kd: 4.1065393622989985
  ki: 10.0
y:
  kp: 16.005622483775557
  kd: 5.364969000081747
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
