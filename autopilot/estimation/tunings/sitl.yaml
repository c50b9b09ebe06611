# Matched to the SITL plant's PX4 SIH-grade sensors (plant/sensors/sitl.yaml: PX4-Autopilot's
# sih.cpp, SensorBaroSim, SensorMagSim, SensorGpsSim): IMU read once per 500 Hz control tick,
# five readings per filter prediction (EKF2_PREDICT_US's default 10 ms); the filter's noises are
# per reading (autopilot/estimation/predict.py), so they are the readings' own.
# Everything not listed here is EKF2's default (tunings/default.yaml).
gyro_noise_rad_s: 0.01         # sih.cpp gyro noise 0.01 rad/s per reading (white, no bias)
accel_noise_m_s2: 0.1          # sih.cpp accel noise 0.1 m/s^2 per reading (white, no bias)
gyro_bias_noise_rad_s2: 0.0001 # SIH has no gyro bias: a tenth of EKF2's default keeps the state alive
accel_bias_noise_m_s3: 0.0003  # SIH has no accel bias: a tenth of EKF2's default
gyro_bias_init_rad_s: 0.002     # no switch-on bias in SIH: a fiftieth of EKF2's 0.1 (bench/estimation.py:
                                # a larger prior stays in the hover's unobservable tilt/bias directions)
accel_bias_init_m_s2: 0.004     # no switch-on bias in SIH: a fiftieth of EKF2's 0.2 (as above)
tilt_error_init_rad: 0.02      # tilt from one accel reading: 0.1 / 9.81 = 0.010 rad per axis, x2
# GPS: SensorGpsSim's errors are Gauss-Markov, not white: position sigma 0.0246 m with 0.76
# correlation between 8 Hz fixes, velocity sigma 0.0238 m/s with 0.54. White noise with the same
# low-frequency power has sigma sqrt((1 + a) / (1 - a)) times theirs.
gps_pos_noise_m: 0.055          # 2.71 x 0.0246 m = 0.067 m (a = 0.76), lowered to 0.055 by the hover
                                # NEES of bench/estimation.py (0.067 gave position NEES 0.75 per state)
gps_vel_noise_m_s: 0.045        # 1.83 x 0.0238 m/s = 0.044 m/s (a = 0.54)
baro_noise_m: 0.09             # 1 Pa per reading (SensorBaroSim) / 11.5 Pa/m at Zurich (488 m AMSL)
heading_noise_rad: 0.1         # 0.02 gauss per axis / 0.216 gauss horizontal (WMM, Zurich) = 0.093 rad
gps_delay_ms: 110.0            # the plant's GPS delay (plant/sensors/sitl.yaml: EKF2's default)
baro_delay_ms: 0.0             # SensorBaroSim stamps the sample with the state's time
mag_delay_ms: 0.0              # SensorMagSim uses the attitude's timestamp
mag_declination_deg: 0.0       # overwritten by the autopilot from its WMM lookup at home
gravity_m_s2: 9.81             # the autopilot's vehicle model (autopilot/models/st450.yaml)
# Output predictor: EKF2's 0.25 s lets the output lag the horizon's corrections (triangle-esc,
# pd-esc-pso, sensor seed 0: output position error 0.0177 m RMS on y against the horizon's own
# 0.0147 m, and the position error, not velocity or attitude, is what costs the y goodness).
# The SIH-grade fusion steps are centimetres, so tight tracking passes little noise.
tau_pos_s: 0.1                 # EKF2_TAU_POS minimum (module.yaml: @min 0.1); y error 0.0177 -> 0.0163 m
tau_vel_s: 0.1                 # EKF2_TAU_VEL (no minimum in PX4), as EKF2_TAU_POS
