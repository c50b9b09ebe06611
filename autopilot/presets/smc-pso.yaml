# The paper's SMC-PSO gains, in its paper reading (docs/paper-reproduction.md): the PSO row of
# the table captioned "BSC" (Table 12), flown as smc-ga.yaml says.
controller: smc
source: "Table 12 (captioned BSC), PSO row"
roll:     {k1: 13.99, k2: 100.0, boundary: 1.0}
pitch:    {k1: 13.99, k2: 100.0, boundary: 1.0}
yaw:      {k1: 4.09, k2: 20.79, boundary: 1.0}
altitude: {k1: 3.17, k2: 49.06, boundary: 1.0}
x:        {kp: 6.80, kd: 4.35}
y:        {kp: 8.0, kd: 4.71}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
  input_factors: printed
  smc_rate_term: printed
