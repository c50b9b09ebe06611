"""Airframe description: the frozen parameters of the vehicle, loaded from a YAML file.

The default file ``airframes/st450.yaml`` holds Table 5 of the paper and the motor of eq. (10).
The autopilot reads the same file format for the model it designs against, so this module is
pure data and imports nothing from the physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from link.config import limits, load
from plant.power.pack import BatteryPack

RPM_TO_RAD_S = math.pi / 30.0
DEFAULT_AIRFRAME = Path(__file__).with_name("airframes") / "st450.yaml"


@dataclass(frozen=True)
class Motor:
    """Identified BLDC lag ``Omega_rpm(s) = gain / (s + pole) * PWM(s)`` (paper eq. 10)."""

    gain_rpm_per_pwm_s: float = field(metadata=limits(gt=0))
    pole_rad_s: float = field(metadata=limits(gt=0))
    pwm_min: float = field(metadata=limits(ge=0))
    pwm_max: float = field(metadata=limits(gt=0))

    def __post_init__(self) -> None:
        if self.pwm_max <= self.pwm_min:
            raise ValueError(f"motor.pwm_max ({self.pwm_max}) must exceed motor.pwm_min ({self.pwm_min})")

    @property
    def gain_rad_s_per_pwm_s(self) -> float:
        """The lag's input gain in rad/s per PWM unit per second."""
        return self.gain_rpm_per_pwm_s * RPM_TO_RAD_S

    @property
    def dc_gain_rad_s_per_pwm(self) -> float:
        """Steady-state rotor speed per PWM unit, rad/s."""
        return self.gain_rad_s_per_pwm_s / self.pole_rad_s

    @property
    def speed_min_rad_s(self) -> float:
        """Slowest steady rotor speed while the ESC is running (PWM at its minimum), rad/s."""
        return self.dc_gain_rad_s_per_pwm * self.pwm_min

    @property
    def speed_max_rad_s(self) -> float:
        """Fastest steady rotor speed (PWM at its maximum), rad/s."""
        return self.dc_gain_rad_s_per_pwm * self.pwm_max


@dataclass(frozen=True)
class Esc:
    """Rotor-speed PI loop of each ESC; output PWM saturates at the motor's PWM range."""

    kp_pwm_s_per_rad: float = field(metadata=limits(ge=0))
    ki_pwm_per_rad: float = field(metadata=limits(ge=0))


@dataclass(frozen=True)
class Airframe:
    """Rigid-body, rotor and actuator parameters of one quadrotor, SI units.

    Rotor order as in the paper's eq. (6)-(8), read in FRD: 1 front (+x), 2 right (+y),
    3 back (-x), 4 left (-y); rotors 1 and 3 react with +z (yaw) torque. ``battery``: the
    pack it flies (``plant.power``), None when the file names none.
    """

    name: str
    mass_kg: float = field(metadata=limits(gt=0))
    gravity_m_s2: float = field(metadata=limits(gt=0))
    arm_length_m: float = field(metadata=limits(gt=0))
    inertia_kg_m2: tuple[float, float, float] = field(metadata=limits(gt=0))
    thrust_coeff_n_s2: float = field(metadata=limits(gt=0))
    drag_coeff_nm_s2: float = field(metadata=limits(gt=0))
    rotor_inertia_kg_m2: float = field(metadata=limits(ge=0))
    motor: Motor
    esc: Esc
    linear_drag_n_s_m: float = field(default=0.0, metadata=limits(ge=0))
    battery: BatteryPack | None = None

    @property
    def hover_speed_rad_s(self) -> float:
        """Rotor speed at which the four rotors carry the weight, rad/s."""
        return math.sqrt(self.mass_kg * self.gravity_m_s2 / (4.0 * self.thrust_coeff_n_s2))

    @property
    def hover_thrust_n(self) -> float:
        return self.mass_kg * self.gravity_m_s2


def load_airframe(path: str | Path = DEFAULT_AIRFRAME) -> Airframe:
    """Load and validate an airframe file; errors name the file, the key and the accepted range."""
    return load(Airframe, path)


# Index layout of the packed parameter vector the compiled kernels read.
(P_MASS, P_G, P_ARM, P_IX, P_IY, P_IZ, P_CT, P_CD, P_JR, P_DRAG,
 P_MOTOR_GAIN, P_MOTOR_POLE, P_PWM_MIN, P_PWM_MAX, P_ESC_KP, P_ESC_KI,
 P_SPEED_MIN, P_SPEED_MAX, P_COUNT) = range(19)


def pack(airframe: Airframe) -> np.ndarray:
    """Flatten the airframe into the float64 vector the compiled kernels take (index ``P_*``)."""
    out = np.empty(P_COUNT)
    out[P_MASS] = airframe.mass_kg
    out[P_G] = airframe.gravity_m_s2
    out[P_ARM] = airframe.arm_length_m
    out[P_IX], out[P_IY], out[P_IZ] = airframe.inertia_kg_m2
    out[P_CT] = airframe.thrust_coeff_n_s2
    out[P_CD] = airframe.drag_coeff_nm_s2
    out[P_JR] = airframe.rotor_inertia_kg_m2
    out[P_DRAG] = airframe.linear_drag_n_s_m
    out[P_MOTOR_GAIN] = airframe.motor.gain_rad_s_per_pwm_s
    out[P_MOTOR_POLE] = airframe.motor.pole_rad_s
    out[P_PWM_MIN] = airframe.motor.pwm_min
    out[P_PWM_MAX] = airframe.motor.pwm_max
    out[P_ESC_KP] = airframe.esc.kp_pwm_s_per_rad
    out[P_ESC_KI] = airframe.esc.ki_pwm_per_rad
    out[P_SPEED_MIN] = airframe.motor.speed_min_rad_s
    out[P_SPEED_MAX] = airframe.motor.speed_max_rad_s
    return out
