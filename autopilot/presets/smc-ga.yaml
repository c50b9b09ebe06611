# SMC gains of the paper's Table 11, SMC-GA row (position loop: k_x1, k_x2 -> kp, kd).
controller: smc
# boundary: width of the boundary layer replacing sign(S) (rad/s for attitude, m/s for altitude).
# The paper's pure sign (boundary 0) chatters at a 500 Hz loop (U1 switching 0-20 N); 0.5 keeps
# the step metrics within 0.02 s of the pure-sign law (docs/paper-reproduction.md).
source: "Table 11, SMC-GA"
roll:     {k1: 92.59, k2: 72.72, boundary: 0.5}
pitch:    {k1: 92.59, k2: 72.72, boundary: 0.5}
yaw:      {k1: 17.44, k2: 17.16, boundary: 0.5}
# Table 11 prints altitude k_z1 = 100, k_z2 = 5.15. Under eq. (30) that is a surface slope of
# 100 1/s and a switching gain of 5.15 m/s^2: a 2 m climb at k2/k1 = 5 cm/s, which cannot give
# Table 9's 0.754 s rise. The PSO row has (5.15, 100) and Table 9's GA and PSO rows are nearly
# identical, so the GA pair is read as transposed in print and flown as (5.15, 100).
altitude: {k1: 5.15, k2: 100.0, boundary: 0.5}
x:        {kp: 11.0, kd: 6.60}
y:        {kp: 11.39, kd: 6.60}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
