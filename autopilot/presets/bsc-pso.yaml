# The paper's BSC-PSO gains, in its paper reading (docs/paper-reproduction.md): the PSO row of
# the table captioned "SMC" (Table 11), flown as bsc-ga.yaml says.
controller: bsc
source: "Table 11 (captioned SMC), PSO row"
roll:     {c1: 90.26, c2: 96.37}
pitch:    {c1: 70.26, c2: 96.37}
yaw:      {c1: 18.11, c2: 17.04}
altitude: {c1: 5.15, c2: 100.0}
x:        {kp: 10.56, kd: 6.25}
y:        {kp: 11.88, kd: 6.87}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
  input_factors: printed
