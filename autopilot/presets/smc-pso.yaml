# SMC gains of the paper's Table 11, SMC-PSO row.
controller: smc
source: "Table 11, SMC-PSO"
roll:     {k1: 90.26, k2: 96.37, boundary: 0.0}
pitch:    {k1: 70.26, k2: 96.37, boundary: 0.0}
yaw:      {k1: 18.11, k2: 17.04, boundary: 0.0}
altitude: {k1: 5.15, k2: 100.0, boundary: 0.0}
x:        {kp: 10.56, kd: 6.25}
y:        {kp: 11.88, kd: 6.87}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
