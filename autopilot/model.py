"""The vehicle model the autopilot designs against: its own file, never the plant's.

``models/st450.yaml`` holds the keys of the airframe file that a controller needs, equal in
value to the plant's ST-450 (a test checks), plus the thrust, torque and rotor-speed limits
the saturation (eq. 17-18) and the mixer design against. Because the autopilot reads only this
file, its belief can differ from the truth the plant simulates: a model with 30 % more mass,
or other inertias, gives a model-mismatch flight (``--model FILE``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from link.config import limits, load, resolve

MODEL_DIR = Path(__file__).with_name("models")
DEFAULT_MODEL = MODEL_DIR / "st450.yaml"


@dataclass(frozen=True)
class VehicleModel:
    """Rigid-body and rotor parameters and the actuator limits of the model, SI units.

    Rotor order and frames as the plant's (eq. 6-8, FRD). ``torque_max_nm`` is the largest
    roll, pitch and yaw torque the rotors can give about hover, in N m.
    """

    name: str
    mass_kg: float = field(metadata=limits(gt=0))
    gravity_m_s2: float = field(metadata=limits(gt=0))
    arm_length_m: float = field(metadata=limits(gt=0))
    inertia_kg_m2: tuple[float, float, float] = field(metadata=limits(gt=0))
    thrust_coeff_n_s2: float = field(metadata=limits(gt=0))
    drag_coeff_nm_s2: float = field(metadata=limits(gt=0))
    rotor_speed_min_rad_s: float = field(metadata=limits(ge=0))
    rotor_speed_max_rad_s: float = field(metadata=limits(gt=0))
    thrust_min_n: float = field(metadata=limits(ge=0))
    thrust_max_n: float = field(metadata=limits(gt=0))
    torque_max_nm: tuple[float, float, float] = field(metadata=limits(gt=0))

    def __post_init__(self) -> None:
        if self.rotor_speed_max_rad_s <= self.rotor_speed_min_rad_s:
            raise ValueError(f"rotor_speed_max_rad_s ({self.rotor_speed_max_rad_s:g}) must exceed "
                             f"rotor_speed_min_rad_s ({self.rotor_speed_min_rad_s:g})")
        if self.thrust_max_n <= self.thrust_min_n:
            raise ValueError(f"thrust_max_n ({self.thrust_max_n:g}) must exceed "
                             f"thrust_min_n ({self.thrust_min_n:g})")

    @property
    def hover_thrust_n(self) -> float:
        """The weight m g the collective thrust must carry in hover, N."""
        return self.mass_kg * self.gravity_m_s2

    @property
    def hover_speed_rad_s(self) -> float:
        """Rotor speed at which the four rotors carry the weight, rad/s."""
        return math.sqrt(self.hover_thrust_n / (4.0 * self.thrust_coeff_n_s2))


def load_model(name_or_path: str | Path = DEFAULT_MODEL) -> VehicleModel:
    """Load a built-in model by name (``st450``) or a model file; errors name file and key."""
    return load(VehicleModel, resolve(name_or_path, MODEL_DIR, "vehicle model", "models"))


def scaled_model(model: VehicleModel, mass_scale: float, inertia_scale: float) -> VehicleModel:
    """``model`` believing ``mass_scale`` times its mass and ``inertia_scale`` times each of its
    inertias (a model-mismatch flight: 0.7 is a belief 30 % below the truth); ``model`` itself
    (same name too) when both are 1."""
    if mass_scale == 1.0 and inertia_scale == 1.0:
        return model
    return dataclasses.replace(
        model, name=f"{model.name}, mass x{mass_scale:g}, inertia x{inertia_scale:g}",
        mass_kg=model.mass_kg * mass_scale,
        inertia_kg_m2=tuple(j * inertia_scale for j in model.inertia_kg_m2))
