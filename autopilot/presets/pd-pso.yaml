# PD gains of the paper's Table 10, PD-PSO row.
controller: pd
source: "Table 10, PD-PSO"
roll:     {kp: 100.0, kd: 3.21}
pitch:    {kp: 100.0, kd: 3.21}
yaw:      {kp: 6.59, kd: 0.75}
altitude: {kp: 100.0, kd: 20.84}
x:        {kp: 10.06, kd: 5.92}
y:        {kp: 11.98, kd: 6.60}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
