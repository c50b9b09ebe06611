# The ST-450 as an autopilot that believes it 30 % heavier than it is (mass 1.3078 kg against
# the airframe's 1.006 kg); everything else as autopilot/models/st450.yaml. A model-mismatch
# flight: quadsitl fly helix --model examples/st450-heavy.yaml
name: ST-450, believed 30 % heavier
mass_kg: 1.3078                            # 30 % more than the ST-450 has (1.006 kg)
gravity_m_s2: 9.81
arm_length_m: 0.225
inertia_kg_m2: [0.0143, 0.0148, 0.0246]   # Ix, Iy, Iz about the FRD body axes
thrust_coeff_n_s2: 2.2901e-5               # C_T: rotor thrust = C_T * Omega^2
drag_coeff_nm_s2: 1.9318e-7                # C_D: rotor reaction torque = C_D * Omega^2

# The limits the mixer and the saturation of eq. (17)-(18) design against, from the rotor
# speeds of the running ESC (PWM 25..65 through the motor's DC gain):
rotor_speed_min_rad_s: 296.2435554421081
rotor_speed_max_rad_s: 770.2332441494812
thrust_min_n: 8.03918940429046              # 4 C_T Omega_min^2
thrust_max_n: 54.344920373003504            # 4 C_T Omega_max^2
# roll, pitch: l C_T (Omega_max^2 - Omega_min^2); yaw: 2 C_D (Omega_max^2 - Omega_min^2)
torque_max_nm: [2.604697366990109, 2.604697366990109, 0.1953045960555431]
