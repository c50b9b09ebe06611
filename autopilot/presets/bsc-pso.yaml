# BSC gains of the paper's Table 12, BSC-PSO row.
controller: bsc
source: "Table 12, BSC-PSO"
roll:     {c1: 13.99, c2: 100.0}
pitch:    {c1: 13.99, c2: 100.0}
yaw:      {c1: 4.09, c2: 20.79}
altitude: {c1: 3.17, c2: 49.06}
x:        {kp: 6.80, kd: 4.35}
y:        {kp: 8.0, kd: 4.71}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
