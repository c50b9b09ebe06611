# Tuned by quadsitl tune: bsc ga, loop all, 10 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller bsc --loop all --algo ga --budget 90 --evaluator batch --gains bench/vehicle-base/bsc.yaml --population 20 --delays 0ms,10ms --jitter 1ms --loss 5% --combine worst --search-span 4 --objective total --validate helix-esc,triangle-esc --validate-links 3 --validate-objective nrmse --scenario roll=helix-start-esc,triangle-start-esc --scenario pitch=helix-start-esc,triangle-start-esc --scenario yaw=helix-start-esc,triangle-start-esc --scenario altitude=helix-start-esc,triangle-start-esc --scenario position=helix-start-esc,triangle-start-esc --start-from-base
controller: bsc
source: quadsitl tune ga all
roll:
  c1: 13.390468635154168
  c2: 10.193
pitch:
  c1: 11.863133524377016
  c2: 8.777407956746497
yaw:
  c1: 2.3010606602239116
  c2: 17.584
altitude:
  c1: 4.345
  c2: 9.604005781456516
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
