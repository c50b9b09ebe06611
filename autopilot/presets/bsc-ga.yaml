# The paper's BSC-GA gains, in its paper reading (docs/paper-reproduction.md): the print's
# Tables 11 and 12 trade places (a whole table moved in typesetting), so these are the GA row
# of the table captioned "SMC" (Table 11), flown with this project's backstepping law and the
# printed b factors of eq. (34) (input_factors: printed). The law is symmetric in c1 and c2,
# so the altitude pair (100, 5.15) flies as the PSO row's (5.15, 100): the paper's BSC-GA and
# BSC-PSO altitude rows and their J (550.49708) are identical too.
# Position loop: k_x1, k_x2 -> kp, kd of the same row.
controller: bsc
source: "Table 11 (captioned SMC), GA row"
roll:     {c1: 92.59, c2: 72.72}
pitch:    {c1: 92.59, c2: 72.72}
yaw:      {c1: 17.44, c2: 17.16}
altitude: {c1: 100.0, c2: 5.15}
x:        {kp: 11.0, kd: 6.60}
y:        {kp: 11.39, kd: 6.60}
options:
  attitude_input: torque
  saturation: thrust
  max_thrust_to_weight: 2.0
  input_factors: printed
