# BSC gains of the paper's Table 12, BSC-GA row (position loop: c_x1, c_x2 -> kp, kd).
controller: bsc
source: "Table 12, BSC-GA"
roll:     {c1: 13.98, c2: 99.29}
pitch:    {c1: 13.98, c2: 99.29}
yaw:      {c1: 3.77, c2: 18.22}
altitude: {c1: 3.18, c2: 68.02}
x:        {kp: 7.43, kd: 4.57}
y:        {kp: 8.91, kd: 5.08}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
