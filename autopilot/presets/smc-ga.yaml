# SMC gains of the paper's Table 11, SMC-GA row (position loop: k_x1, k_x2 -> kp, kd).
controller: smc
source: "Table 11, SMC-GA"
roll:     {k1: 92.59, k2: 72.72, boundary: 0.0}
pitch:    {k1: 92.59, k2: 72.72, boundary: 0.0}
yaw:      {k1: 17.44, k2: 17.16, boundary: 0.0}
altitude: {k1: 100.0, k2: 5.15, boundary: 0.0}
x:        {kp: 11.0, kd: 6.60}
y:        {kp: 11.39, kd: 6.60}
options:
  attitude_input: torque
  saturation: none
