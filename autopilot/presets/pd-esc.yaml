# Hand-tuned PD gains (not from the paper) for the ST-450 flown through its ESCs and BLDC lag
# with the physical limits of the airframe. The motor's PWM floor (25) holds every rotor above
# 296 rad/s while hover needs 328 rad/s, so a rotor can slow down only at about 140 rad/s^2:
# the paper's gains (Table 10) diverge on this actuator; these are about 50x softer in attitude.
controller: pd
source: "hand-tuned for actuator: esc"
roll:     {kp: 2.0, kd: 0.3}
pitch:    {kp: 2.0, kd: 0.3}
yaw:      {kp: 0.5, kd: 0.2}
altitude: {kp: 10.0, kd: 6.0}
x:        {kp: 2.0, kd: 2.5}
y:        {kp: 2.0, kd: 2.5}
options:
  saturation: airframe
  # roll/pitch kept whole by moving the collective (autopilot/control/mixer.py): near hover the
  # priority mixer holds only 0.21 N m of roll/pitch, half of it from a rotor at the PWM floor
  mixer: airmode
