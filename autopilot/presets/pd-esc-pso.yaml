# Tuned by quadsitl tune: pd mpso, loop all, 2 trials, seed 0, evaluator batch
# Made by (rerunning it gives this file): quadsitl tune --controller pd --loop all --algo mpso --trials 2 --budget 300 --evaluator batch --gains bench/vehicle-base/pd.yaml --delays 0ms,10ms --jitter 1ms --loss 5% --combine worst --search-span 4 --objective total --scenario roll=helix-start-esc,triangle-start-esc --scenario pitch=helix-start-esc,triangle-start-esc --scenario yaw=helix-start-esc,triangle-start-esc --scenario altitude=helix-start-esc,triangle-start-esc --scenario position=helix-start-esc,triangle-start-esc --start-from-base
controller: pd
source: quadsitl tune mpso all
roll:
  kp: 1.534096963104966
  kd: 0.2505601653019213
pitch:
  kp: 1.6418519926521378
  kd: 0.24883284854508875
yaw:
  kp: 0.6242010449720098
  kd: 0.21303259672525704
altitude:
  kp: 28.363283582830505
  kd: 10.81905379950822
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
