# The paper's SMC-GA gains, in its paper reading (docs/paper-reproduction.md): the print's
# Tables 11 and 12 trade places (a whole table moved in typesetting), so these are the GA row
# of the table captioned "BSC" (Table 12), flown with the law as printed (31)-(33)
# (smc_rate_term: printed), the printed b factors of eq. (34) (input_factors: printed) and a
# boundary layer of 1 (rad/s for attitude, m/s for altitude) in place of the pure sign.
# Position loop: c_x1, c_x2 -> kp, kd of the same row.
controller: smc
source: "Table 12 (captioned BSC), GA row"
roll:     {k1: 13.98, k2: 99.29, boundary: 1.0}
pitch:    {k1: 13.98, k2: 99.29, boundary: 1.0}
yaw:      {k1: 3.77, k2: 18.22, boundary: 1.0}
altitude: {k1: 3.18, k2: 68.02, boundary: 1.0}
x:        {kp: 7.43, kd: 4.57}
y:        {kp: 8.91, kd: 5.08}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
  input_factors: printed
  smc_rate_term: printed
