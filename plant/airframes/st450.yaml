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

battery:
  # The paper gives no pack. Chosen: a 3S1P 2200 mAh 30C LiPo (~190 g), the pack the F450 /
  # ST-450 class most often flies (DJI's F450 takes 3S-4S; 2200 mAh keeps the take-off mass
  # near the paper's 1.006 kg, which is taken to include it).
  name: 3S1P 2200 mAh LiPo
  cells: 3
  capacity_ah: 2.2
  mass_kg: 0.19
  # Whole pack, leads and connector, under load: 10 mOhm per cell (a charger's DC reading of
  # a new 25-30C pack of this size is 3-8 mOhm per cell; the pack's own wiring adds the rest).
  internal_resistance_ohm: 0.03
  # Open-circuit voltage of one cell against its charge: the usual LiPo chart (AMPOW, "LiPo
  # voltage chart", blog.ampow.com/lipo-voltage-chart), 4.20 V full to 3.27 V empty (rested).
  cell_ocv_soc: [0.0, 0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50,
                 0.55, 0.60, 0.65, 0.70, 0.75, 0.80, 0.85, 0.90, 0.95, 1.0]
  cell_ocv_v: [3.27, 3.61, 3.69, 3.71, 3.73, 3.75, 3.77, 3.79, 3.80, 3.82, 3.84,
               3.85, 3.87, 3.91, 3.95, 3.98, 4.02, 4.08, 4.11, 4.15, 4.20]
  # Shaft over electrical power of a motor and its ESC (outrunner ~80 %, ESC ~90 %).
  drive_efficiency: 0.72
  avionics_power_w: 2.5              # flight controller, GPS, radio
  # The paper does not say at what supply eq. (10) was identified: taken at a full pack's
  # 12.6 V, so the identified motor is the best the pack gives and the pack only takes away.
  # (At the nominal 11.1 V a full pack would turn the motors 13 % faster than identified,
  # and their idle speed at PWM 25 would carry more than the vehicle's weight: it could not
  # descend.) Note: the paper's C_D puts the hover shaft power at 27 W (a figure of merit
  # above 1 for 10-inch rotors), so this vehicle hovers about three times longer than a real
  # F450 on the same pack; the drain is the model's, consistent with its yaw torque.
  motor_identified_voltage_v: 12.6
