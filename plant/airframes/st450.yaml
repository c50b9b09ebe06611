# ST-450 quadrotor: body parameters from Table 5 of the paper, motor from eq. (10).
# SI units throughout; rotor speeds in rad/s unless a key says rpm.
name: ST-450
mass_kg: 1.006
gravity_m_s2: 9.81
arm_length_m: 0.225
inertia_kg_m2: [0.0143, 0.0148, 0.0246]   # Ix, Iy, Iz about the FRD body axes
thrust_coeff_n_s2: 2.2901e-5               # C_T: rotor thrust = C_T * Omega^2
drag_coeff_nm_s2: 1.9318e-7                # C_D: rotor reaction torque = C_D * Omega^2
rotor_inertia_kg_m2: 6.6231e-5             # J_r
linear_drag_n_s_m: 0.0                     # optional translational drag F = -c v (earth frame)

motor:
  # Identified BLDC: Omega_rpm(s) = gain / (s + pole) * PWM(s)   (paper eq. 10)
  gain_rpm_per_pwm_s: 499.7
  pole_rad_s: 4.416
  pwm_min: 25.0
  pwm_max: 65.0

esc:
  # Rotor-speed PI in front of each motor, PWM = kp e + ki int(e), e in rad/s.
  # ki = pole * kp cancels the motor pole: the unsaturated loop is then first order with
  # time constant 1 / (gain_rad_s * kp) = 20 ms for these values (gain_rad_s = 52.33).
  kp_pwm_s_per_rad: 0.9555
  ki_pwm_per_rad: 4.2195
