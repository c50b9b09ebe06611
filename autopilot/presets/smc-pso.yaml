# SMC gains of the paper's Table 11, SMC-PSO row.
controller: smc
# boundary: width of the boundary layer replacing sign(S) (rad/s for attitude, m/s for altitude).
# The paper's pure sign (boundary 0) chatters at a 500 Hz loop (U1 switching 0-20 N); 0.5 keeps
# the step metrics within 0.02 s of the pure-sign law (docs/paper-reproduction.md).
source: "Table 11, SMC-PSO"
roll:     {k1: 90.26, k2: 96.37, boundary: 0.5}
pitch:    {k1: 70.26, k2: 96.37, boundary: 0.5}
yaw:      {k1: 18.11, k2: 17.04, boundary: 0.5}
altitude: {k1: 5.15, k2: 100.0, boundary: 0.5}
x:        {kp: 10.56, kd: 6.25}
y:        {kp: 11.88, kd: 6.87}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
