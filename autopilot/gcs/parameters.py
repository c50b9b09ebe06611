"""The vehicle's parameters: every controller gain, the loop rates and limits, and the settings
of the commander and its failsafes, served with PX4's parameter-protocol semantics.

The list is fixed (its index is the PARAM_VALUE index): the inner-loop gains of every
registered controller (``controllers.REGISTRY``: ``PD_*``, ``SMC_*``, ``BSC_*``; the running gain
file's values for its controller, each other controller's default preset's for the others), the
running position loop (``POS_*``), the autopilot's options (``AP_*``) and the commander's
settings (PX4 names where PX4 has one). A gain parameter is ``<CONTROLLER>_<LOOP>_<TAG>``, the
tag being the loop-class field's upper-cased name or its metadata's ``tag`` (``boundary`` ->
``BND``). ``AP_CONTROLLER`` picks the running controller by its index in the registry (0 PD,
1 SMC, 2 BSC); setting it swaps the controller at once, with that controller's gains as the
parameters hold them. A gain set while its controller runs takes effect on the next control
tick.

Integer parameters (MAV_PARAM_TYPE_INT32) travel encoded bytewise in PARAM_VALUE's float field,
as PX4 (and MAVSDK, QGroundControl talking to PX4) expect.
"""

from __future__ import annotations

import dataclasses
import math
import struct
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Iterable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.control.controllers import REGISTRY
from autopilot.control.flight_controller import FlightController
from autopilot.control.gains import (CONTROLLERS, INNER_LOOPS, KIND, POSITION_LOOPS, Gains,
                                     load_gains, pack_gains)
from autopilot.control.layout import pack_model
from autopilot.control.outer import PositionLoop
from autopilot.control.registration import param_tag
from autopilot.model import VehicleModel

INT32 = mavlink.MAV_PARAM_TYPE_INT32
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
LOOP_TAG = MappingProxyType({"altitude": "ALT", "roll": "ROLL", "pitch": "PITCH", "yaw": "YAW",
                             "x": "X", "y": "Y"})
POSITION_PREFIX = "POS"
ATTITUDE_INPUTS = ("torque", "force_times_arm")
SATURATIONS = ("airframe", "thrust")
MIXERS = ("priority", "airmode")


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (<= 16 characters), default, INT32 or REAL32, bounds, meaning."""

    name: str
    default: float
    integer: bool = False
    read_only: bool = False
    minimum: float = -math.inf
    maximum: float = math.inf
    description: str = ""

    @property
    def param_type(self) -> int:
        return INT32 if self.integer else REAL32

    def accepts(self, value: float) -> bool:
        """True when ``value`` may be set (writable, finite, in bounds, whole for integers)."""
        return (not self.read_only and math.isfinite(value) and self.minimum <= value <= self.maximum
                and (not self.integer or value == round(value)))


# Commander and failsafe settings (units in the descriptions).
SETTINGS = (
    ParamSpec("MIS_TAKEOFF_ALT", 2.5, minimum=0.5, maximum=100.0,
              description="takeoff height above home, m"),
    ParamSpec("MPC_XY_VEL_MAX", 2.0, minimum=0.1, maximum=10.0,
              description="horizontal speed of the commanded point, m/s"),
    ParamSpec("MPC_Z_VEL_MAX_UP", 1.0, minimum=0.1, maximum=5.0,
              description="climb speed of the commanded point, m/s"),
    ParamSpec("MPC_Z_VEL_MAX_DN", 1.0, minimum=0.1, maximum=5.0,
              description="descent speed of the commanded point, m/s"),
    ParamSpec("MPC_ACC_MAX", 2.0, minimum=0.2, maximum=10.0,
              description="acceleration of the commanded point, m/s^2"),
    ParamSpec("MPC_LAND_SPEED", 0.7, minimum=0.1, maximum=3.0, description="landing descent speed, m/s"),
    ParamSpec("NAV_ACC_RAD", 0.5, minimum=0.05, maximum=50.0,
              description="waypoint acceptance radius, m"),
    ParamSpec("COM_OF_LOSS_T", 0.5, minimum=0.05, maximum=60.0,
              description="offboard setpoint loss timeout, s (then hold)"),
    ParamSpec("COM_DL_LOSS_T", 5.0, minimum=0.5, maximum=300.0,
              description="ground-station heartbeat loss timeout, s"),
    ParamSpec("NAV_GCS_ACT", 0, integer=True, minimum=0, maximum=3,
              description="ground-station loss action: 0 none, 1 hold, 2 land, 3 return"),
    ParamSpec("COM_SNS_LOSS_ACT", 2, integer=True, minimum=0, maximum=2,
              description="sensor-stream loss action: 0 none, 1 hold, 2 land"),
    ParamSpec("COM_ARM_MAX_TILT", 15.0, minimum=1.0, maximum=90.0,
              description="arming check: largest tilt, deg"),
)


def gain_param_name(prefix: str, loop: str, f: dataclasses.Field) -> str:
    """``<PREFIX>_<LOOP>_<TAG>`` of gain field ``f`` of ``loop`` (``SMC_ROLL_BND``, ``POS_X_KP``)."""
    return f"{prefix}_{LOOP_TAG[loop]}_{param_tag(f)}"


def gain_field(name: str) -> tuple[str, str, str] | None:
    """(controller or 'pos', loop, field) of a gain parameter name, or None."""
    prefix, _, rest = name.partition("_")
    loop_tag, _, field_tag = rest.partition("_")
    loops = {v: k for k, v in LOOP_TAG.items()}
    if prefix == POSITION_PREFIX:
        kind, loop_class, allowed = POSITION_PREFIX.lower(), PositionLoop, POSITION_LOOPS
    else:
        spec = next((c for c in REGISTRY if c.prefix == prefix), None)
        if spec is None:
            return None
        kind, loop_class, allowed = spec.name, spec.loop, INNER_LOOPS
    fields = {param_tag(f): f.name for f in dataclasses.fields(loop_class)}
    if loops.get(loop_tag) not in allowed or field_tag not in fields:
        return None
    return kind, loops[loop_tag], fields[field_tag]


def gain_specs(banks: dict[str, Gains], running: Gains) -> list[ParamSpec]:
    """Parameters of every inner-loop gain of each controller, then the running position loop."""
    specs = []
    for spec in REGISTRY:
        for loop in INNER_LOOPS:
            gains = getattr(banks[spec.name], loop)
            for f in dataclasses.fields(gains):
                specs.append(ParamSpec(gain_param_name(spec.prefix, loop, f), getattr(gains, f.name),
                                       minimum=0.0, description=f"{spec.name} {loop} {f.name}"))
    for loop in POSITION_LOOPS:
        gains = getattr(running, loop)
        for f in dataclasses.fields(gains):
            specs.append(ParamSpec(gain_param_name(POSITION_PREFIX, loop, f), getattr(gains, f.name),
                                   minimum=0.0,
                                   description=f"position loop {loop} {f.name} (running controller)"))
    return specs


# the settable options, by parameter name
OPTION_OF_PARAM = MappingProxyType({"AP_TILT_MAX_DEG": "tilt_limit_deg",
                                    "AP_TILT_RATE": "tilt_rate_limit_deg_s",
                                    "AP_Z_VEL_UP": "climb_rate_max_m_s",
                                    "AP_Z_VEL_DN": "descent_rate_max_m_s",
                                    "AP_Z_ACC_MAX": "vertical_accel_max_m_s2",
                                    "AP_XY_VEL_MAX": "horizontal_speed_max_m_s",
                                    "AP_XY_ACC_MAX": "horizontal_accel_max_m_s2"})


def option_specs(gains: Gains) -> list[ParamSpec]:
    """The controller choice, loop rates and limits of the running autopilot."""
    o = gains.options
    return [
        ParamSpec("AP_CONTROLLER", CONTROLLERS.index(gains.controller), integer=True, minimum=0,
                  maximum=len(CONTROLLERS) - 1, description="inner-loop controller: " + ", ".join(
                      f"{i} {c.prefix}" for i, c in enumerate(REGISTRY))),
        ParamSpec("AP_INNER_HZ", o.inner_rate_hz, read_only=True, description="inner loop rate, Hz"),
        ParamSpec("AP_OUTER_HZ", o.outer_rate_hz, read_only=True, description="outer loop rate, Hz"),
        ParamSpec("AP_TILT_MAX_DEG", o.tilt_limit_deg, minimum=1.0, maximum=89.0,
                  description="tilt limit of the position loop, deg"),
        ParamSpec("AP_TILT_RATE", o.tilt_rate_limit_deg_s, minimum=0.0, maximum=3600.0,
                  description="fastest roll/pitch setpoint change of the position loop, deg/s "
                              "(0: no limit)"),
        ParamSpec("AP_Z_VEL_UP", o.climb_rate_max_m_s, minimum=0.0, maximum=20.0,
                  description="fastest climb of the altitude setpoint, m/s (0: no limit)"),
        ParamSpec("AP_Z_VEL_DN", o.descent_rate_max_m_s, minimum=0.0, maximum=20.0,
                  description="fastest descent of the altitude setpoint, m/s (0: no limit)"),
        ParamSpec("AP_Z_ACC_MAX", o.vertical_accel_max_m_s2, minimum=0.0, maximum=50.0,
                  description="vertical acceleration of the rate-limited altitude setpoint, "
                              "m/s^2 (0: no limit)"),
        ParamSpec("AP_XY_VEL_MAX", o.horizontal_speed_max_m_s, minimum=0.0, maximum=20.0,
                  description="fastest horizontal move of the position setpoint, m/s "
                              "(0: no limit)"),
        ParamSpec("AP_XY_ACC_MAX", o.horizontal_accel_max_m_s2, minimum=0.0, maximum=50.0,
                  description="horizontal acceleration of the speed-limited position setpoint, "
                              "m/s^2 (0: no limit)"),
        ParamSpec("AP_ATT_INPUT", ATTITUDE_INPUTS.index(o.attitude_input), integer=True,
                  read_only=True, description="attitude input reading: 0 torque, 1 force times arm"),
        ParamSpec("AP_SATURATION", SATURATIONS.index(o.saturation), integer=True, read_only=True,
                  description="saturation: 0 airframe limits, 1 thrust only"),
        ParamSpec("AP_MAX_TWR", o.max_thrust_to_weight, read_only=True,
                  description="thrust-to-weight limit of the thrust saturation"),
        ParamSpec("AP_MIXER", MIXERS.index(o.mixer), integer=True, read_only=True,
                  description="mixer at the rotor limits: 0 priority, 1 air mode"),
    ]


def encode_value(value: float, integer: bool) -> float:
    """The float that carries ``value`` in PARAM_VALUE / PARAM_SET (INT32 bytewise)."""
    if integer:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode_value(raw: float, param_type: int) -> float:
    """The value a PARAM_SET carries in its float field for its ``param_type``."""
    if param_type in (mavlink.MAV_PARAM_TYPE_INT32, mavlink.MAV_PARAM_TYPE_UINT32,
                      mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_UINT16,
                      mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_UINT8):
        return float(struct.unpack("<i", struct.pack("<f", raw))[0])
    return float(raw)


class Parameters:
    """Parameter values in a fixed order; gains reach the running controller through ``apply``.

    ``apply(gains)`` is called with the running controller's full gain set whenever a gain, the
    controller choice or a limit changes (``RunningController`` writes it into the flight
    controller). Settings are read with ``value(name)``.
    """

    def __init__(self, gains: Gains, apply: Callable[[Gains], None] | None = None,
                 settings: Iterable[ParamSpec] = SETTINGS) -> None:
        self.banks = {c.name: gains if c.name == gains.controller else
                      dataclasses.replace(load_gains(c.default_preset), options=gains.options)
                      for c in REGISTRY}
        self.running = gains.controller
        self.apply = apply
        self.specs = gain_specs(self.banks, gains) + option_specs(gains) + list(settings)
        self.index = {spec.name: i for i, spec in enumerate(self.specs)}
        self.values = [float(spec.default) for spec in self.specs]

    def __len__(self) -> int:
        return len(self.specs)

    def spec(self, name: str) -> ParamSpec | None:
        i = self.index.get(name)
        return None if i is None else self.specs[i]

    def value(self, name: str) -> float:
        """The current value of parameter ``name`` (KeyError if there is none)."""
        return self.values[self.index[name]]

    @property
    def gains(self) -> Gains:
        """The running controller's gains."""
        return self.banks[self.running]

    def set(self, name: str, value: float) -> list[str]:
        """Set ``name``; returns the names whose values changed (empty if refused or unchanged)."""
        spec = self.spec(name)
        if spec is None or not spec.accepts(value) or self.value(name) == value:
            return []
        self.values[self.index[name]] = float(value)
        changed = [name]
        field = gain_field(name)
        if field is not None:
            kind, loop, attr = field
            kind = self.running if kind == POSITION_PREFIX.lower() else kind
            bank = self.banks[kind]
            self.banks[kind] = dataclasses.replace(
                bank, **{loop: dataclasses.replace(getattr(bank, loop), **{attr: float(value)})})
            if kind == self.running:
                self._apply()
        elif name == "AP_CONTROLLER":
            self.running = CONTROLLERS[int(value)]
            changed += self._show_position_gains()
            self._apply()
        elif name in OPTION_OF_PARAM:
            change = {OPTION_OF_PARAM[name]: float(value)}
            for kind, bank in self.banks.items():
                self.banks[kind] = dataclasses.replace(
                    bank, options=dataclasses.replace(bank.options, **change))
            self._apply()
        return changed

    def _show_position_gains(self) -> list[str]:
        changed = []
        for loop in POSITION_LOOPS:
            gains = getattr(self.gains, loop)
            for f in dataclasses.fields(gains):
                name, value = gain_param_name(POSITION_PREFIX, loop, f), getattr(gains, f.name)
                if self.value(name) != value:
                    self.values[self.index[name]] = float(value)
                    changed.append(name)
        return changed

    def _apply(self) -> None:
        if self.apply is not None:
            self.apply(self.gains)


class RunningController:
    """Puts gains into the autopilot process's flight controller (``host.controller``) at once.

    Same controller kind: the packed gains and the model vector (tilt limits of the options)
    are rewritten in place. Another kind: a new FlightController replaces the old one (its
    outer-loop attitude setpoint restarts from level and its position integrals from zero).
    """

    def __init__(self, host, model: VehicleModel, physics_rate_hz: float) -> None:
        self.host = host
        self.vehicle_model = model
        self.physics_rate_hz = physics_rate_hz

    def __call__(self, gains: Gains) -> None:
        controller = self.host.controller
        if controller.kind == KIND[gains.controller]:
            controller.gain_matrix[:] = pack_gains(gains)
            controller.model[:] = pack_model(self.vehicle_model, gains.options)
            controller.gains = gains
        else:
            self.host.controller = FlightController(gains, self.vehicle_model, self.physics_rate_hz)
