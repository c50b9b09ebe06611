# Matched to a Pixhawk 6C class vehicle (the plant's realistic profile): TDK ICM-42688-P IMU,
# TE MS5611 baro, iSentek IST8310 compass, u-blox NEO-M8N GPS, set as an EKF2 user sets them
# from the parts' datasheets and PX4's EKF2 documentation (the filter never reads the plant's
# files). IMU read once per 500 Hz control tick (dt 2 ms); the filter's noises are per reading
# whatever EKF2_PREDICT_US is (autopilot/estimation/predict.py): a noise is a density N
# (unit/sqrt(Hz)) times sqrt(500 Hz), and a bias random walk of density q (unit/sqrt(s)) is
# EKF2_*_B_NOISE = q / sqrt(dt) (the bias process noise is (dt EKF2_*_B_NOISE)^2 per reading).
# Everything not listed is EKF2's default.
gyro_noise_rad_s: 0.0011       # ICM-42688-P gyro noise 0.0028 dps/sqrt(Hz) = 4.89e-5 rad/s/sqrt(Hz), x sqrt(500)
accel_noise_m_s2: 0.0154       # ICM-42688-P accel noise 70 ug/sqrt(Hz) = 6.87e-4 m/s^2/sqrt(Hz), x sqrt(500)
gyro_bias_noise_rad_s2: 0.0004 # ZRO tempco 0.005 dps/C x 5 C in a 600 s flight (heated IMU): 1.78e-5 rad/s/sqrt(s) / sqrt(0.002 s)
accel_bias_noise_m_s3: 0.0067  # zero-g tempco 0.15 mg/C x 5 C in 600 s: 3.0e-4 m/s^2/sqrt(s) / sqrt(0.002 s)
gyro_bias_init_rad_s: 0.00175  # residual after PX4's gyro calibration: ZRO tempco 0.005 dps/C x 20 C = 0.1 dps
accel_bias_init_m_s2: 0.03     # residual after PX4's accel calibration: zero-g tempco 0.15 mg/C x 20 C = 3 mg
tilt_error_init_rad: 0.0035    # tilt from one accel reading: sqrt(0.03^2 + 0.0154^2) / 9.81 = 0.0034 rad
# GPS: EKF2 takes max(EKF2_GPS_P_NOISE, the receiver's eph) and the M8N reports eph of about
# 2 m (2.5 m CEP), so the position noise is the receiver's; velocity as the datasheet's.
gps_pos_noise_m: 0.5           # EKF2_GPS_P_NOISE default (below the reported eph, which rules)
gps_vel_noise_m_s: 0.05        # NEO-M8N datasheet velocity accuracy 0.05 m/s (HIL_GPS sends no speed accuracy)
gps_delay_ms: 110.0            # EKF2_GPS_DELAY default, PX4's value for u-blox receivers
# Baro: the MS5611's white noise is 0.027 mbar RMS at OSR 1024 (2.7 Pa / 11.5 Pa/m at 488 m AMSL
# = 0.235 m), but in flight its height wanders (thermal, airflow; the datasheet gives an absolute
# accuracy of +-1.5 mbar, 12 m, and no drift figure): believed white at 75 Hz, 0.235 m makes the
# filter follow the wander into its vertical velocity (bench/estimation.py: velocity-D NEES
# 18-22 on seeds 1 and 2). EKF2's default covers it.
baro_noise_m: 3.5              # EKF2_BARO_NOISE default (params_barometer.yaml)
baro_delay_ms: 0.0             # EKF2_BARO_DELAY default (a 2.3 ms OSR-1024 conversion)
mag_delay_ms: 0.0              # EKF2_MAG_DELAY default
# Heading: the IST8310's noise is 0.003 gauss (one LSB) / 0.216 gauss horizontal = 0.014 rad,
# but the filter has no magnetometer bias states, so the heading carries the hard iron left
# after PX4's compass calibration (a few % of the 0.48 gauss field: 5 % = 0.024 gauss, up to
# 0.11 rad) as a slow error. Believed white at 50 Hz, 0.11 rad lets the filter's yaw variance
# collapse far below that error (bench/estimation.py: yaw NEES 28-109 on seeds 0-2 for 1
# state); EKF2's default, 0.3 rad, brings it to 7-13, the nearest to consistent without bias states.
heading_noise_rad: 0.3         # EKF2_HEAD_NOISE default (module.yaml)
tau_pos_s: 0.25                # EKF2_TAU_POS default
tau_vel_s: 0.25                # EKF2_TAU_VEL default
mag_declination_deg: 0.0       # overwritten by the autopilot from its WMM lookup at home
gravity_m_s2: 9.81             # the autopilot's vehicle model (autopilot/models/st450.yaml)
