# PD gains of the paper's Table 10, PD-GA row. Position gains are k_px, k_dx, k_py, k_dy.
controller: pd
source: "Table 10, PD-GA"
roll:     {kp: 100.0, kd: 3.21}
pitch:    {kp: 100.0, kd: 3.21}
yaw:      {kp: 7.76, kd: 0.86}
altitude: {kp: 100.0, kd: 20.84}
x:        {kp: 10.12, kd: 5.97}
y:        {kp: 10.61, kd: 6.07}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
