"""The vehicle's parameters: every controller gain, the loop rates and limits, and the settings
of the commander and its failsafes, served with PX4's parameter-protocol semantics.

The list is fixed (its index is the PARAM_VALUE index): the inner-loop gains of every
registered controller (``controllers.REGISTRY``: ``PD_*``, ``SMC_*``, ``BSC_*``; the running gain
file's values for its controller, each other controller's default preset's for the others), the
running position loop (``POS_*``), the autopilot's options (``AP_*``) and the commander's
settings (PX4 names where PX4 has one), then the estimator's EKF2 parameters (``EKF2_*``, with
EKF2's bounds; a set takes effect on the next tick). A gain parameter is ``<CONTROLLER>_<LOOP>_<TAG>``, the
tag being the loop-class field's upper-cased name or its metadata's ``tag`` (``boundary`` ->
``BND``). ``AP_CONTROLLER`` picks the running controller by its index in the registry (0 PD,
1 SMC, 2 BSC); setting it swaps the controller at once, with that controller's gains as the
parameters hold them. A gain set while its controller runs takes effect on the next control
tick.

Every parameter has finite bounds, an SI unit and a description (``ParamSpec``;
``autopilot.gcs.param_metadata`` exports them). A gain's bounds are the tuner's search range
``GAIN_MIN``..``GAIN_MAX`` ([0, 100], the paper's Table 3) and its unit comes from its
loop-class field (``registration.gain``); no preset holds a gain above 100, and a gain file
that does widens that one parameter's maximum to its value (``ParamSpec.admitting``). A value
outside the bounds, not finite, not whole for an integer, or for a read-only parameter is
refused: ``refusal`` says why in at most 50 characters (the ground station's STATUSTEXT).

Integer parameters (MAV_PARAM_TYPE_INT32) travel encoded bytewise in PARAM_VALUE's float field,
as PX4 (and MAVSDK, QGroundControl talking to PX4) expect.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Iterable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.control.controllers import REGISTRY
from autopilot.control.flight_controller import FlightController
from autopilot.control.gains import (CONTROLLERS, INNER_LOOPS, KIND, POSITION_LOOPS, Gains,
                                     default_preset, load_gains, pack_gains)
from autopilot.control.layout import pack_model
from autopilot.control.outer import PositionLoop
from autopilot.control.registration import (GAIN_MAX, GAIN_MIN, TILT_LOOPS, gain_doc, gain_unit,
                                            param_tag)
from autopilot.estimation.params import EkfParams
from autopilot.model import VehicleModel

INT32 = mavlink.MAV_PARAM_TYPE_INT32
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
LOOP_TAG = MappingProxyType({"altitude": "ALT", "roll": "ROLL", "pitch": "PITCH", "yaw": "YAW",
                             "x": "X", "y": "Y"})
POSITION_PREFIX = "POS"
ATTITUDE_INPUTS = ("torque", "force_times_arm")
SATURATIONS = ("airframe", "thrust")
MIXERS = ("priority", "airmode")
NAME_CHARS = 16  # PARAM_VALUE's param_id
REASON_CHARS = 50  # STATUSTEXT's text (autopilot.commander.events.StatusText)


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (<= 16 characters), default, finite bounds, SI unit (``""`` for
    enums, ids and flags), meaning, INT32 or REAL32, and whether a ground station may set it.

    A read-only parameter's bounds are its value range (an enum's indices) or its value.
    """

    name: str
    default: float
    minimum: float
    maximum: float
    unit: str
    description: str
    integer: bool = False
    read_only: bool = False

    def __post_init__(self) -> None:
        if not 0 < len(self.name) <= NAME_CHARS:
            raise ValueError(f"parameter name must have 1..{NAME_CHARS} characters, "
                             f"got {self.name!r}")
        if not (math.isfinite(self.minimum) and math.isfinite(self.maximum)
                and self.minimum <= self.maximum):
            raise ValueError(f"{self.name}: bounds must be finite with minimum <= maximum, "
                             f"got {self.minimum!r}..{self.maximum!r}")
        if not self.description:
            raise ValueError(f"{self.name}: a parameter needs a description")

    @property
    def param_type(self) -> int:
        return INT32 if self.integer else REAL32

    @property
    def type_name(self) -> str:
        """``INT32`` or ``REAL32``, the MAV_PARAM_TYPE without its prefix."""
        return "INT32" if self.integer else "REAL32"

    def refusal(self, value: float) -> str:
        """Why ``value`` may not be set ('' when it may), within STATUSTEXT's 50 characters."""
        if self.read_only:
            reason = f"{self.name} is read-only"
        elif not math.isfinite(value):
            reason = f"{self.name}: value not finite"
        elif self.integer and value != round(value):
            reason = f"{self.name} {short(value)} not a whole number"
        elif not self.minimum <= value <= self.maximum:
            bounds = f"{short(self.minimum)}..{short(self.maximum)} {self.unit}".rstrip()
            reason = f"{self.name} {short(value)} out of range {bounds}"
            if len(reason) > REASON_CHARS:  # the long units of the PD derivative gains
                reason = f"{self.name} {short(value)} not in {bounds}"
        else:
            reason = ""
        return reason[:REASON_CHARS]

    def accepts(self, value: float) -> bool:
        """True when ``value`` may be set (writable, finite, in bounds, whole for integers)."""
        return not self.refusal(value)

    def admitting(self) -> ParamSpec:
        """This spec, its bounds widened to hold its default when they do not.

        A gain file may hold more than the bounds (loading asks only for a gain >= 0, an option
        within its own limits): the vehicle flies the file's value and it stays settable.
        """
        if self.minimum <= self.default <= self.maximum:
            return self
        return dataclasses.replace(
            self, minimum=min(self.minimum, self.default), maximum=max(self.maximum, self.default),
            description=f"{self.description} (bounds widened to the gain file's "
                        f"{short(self.default)})")


def short(value: float) -> str:
    """A number in at most 4 significant digits (``1e+30``, ``0.05``, ``3600``)."""
    return f"{value:.4g}"


def fixed(name: str, value: float, unit: str, description: str, integer: bool = False) -> ParamSpec:
    """A read-only parameter whose bounds are its value."""
    return ParamSpec(name, value, value, value, unit, description, integer=integer, read_only=True)


# Commander and failsafe settings: name, default, minimum, maximum, unit, description.
SETTINGS = (
    ParamSpec("MIS_TAKEOFF_ALT", 2.5, 0.5, 100.0, "m", "takeoff height above home"),
    ParamSpec("MPC_XY_VEL_MAX", 2.0, 0.1, 10.0, "m/s", "horizontal speed of the commanded point"),
    ParamSpec("MPC_Z_VEL_MAX_UP", 1.0, 0.1, 5.0, "m/s", "climb speed of the commanded point"),
    ParamSpec("MPC_Z_VEL_MAX_DN", 1.0, 0.1, 5.0, "m/s", "descent speed of the commanded point"),
    ParamSpec("MPC_ACC_HOR", 1.0, 0.2, 10.0, "m/s^2",
              "horizontal acceleration of the commanded point"),
    ParamSpec("MPC_ACC_UP_MAX", 1.0, 0.2, 10.0, "m/s^2",
              "upward acceleration of the commanded point"),
    ParamSpec("MPC_ACC_DOWN_MAX", 1.0, 0.2, 10.0, "m/s^2",
              "downward acceleration of the commanded point"),
    ParamSpec("MPC_JERK_AUTO", 2.0, 0.5, 50.0, "m/s^3",
              "jerk of the commanded point toward a position"),
    ParamSpec("MPC_JERK_MAX", 4.0, 0.5, 50.0, "m/s^3",
              "jerk of the commanded point toward a velocity"),
    ParamSpec("MPC_LAND_SPEED", 0.7, 0.1, 3.0, "m/s", "landing descent speed"),
    ParamSpec("MPC_LAND_CRWL", 0.3, 0.1, 3.0, "m/s", "landing descent speed below MPC_LAND_ALT3"),
    ParamSpec("MPC_LAND_ALT3", 1.0, 0.0, 10.0, "m", "height above home below which a landing "
              "crawls at MPC_LAND_CRWL (0: never)"),
    ParamSpec("NAV_ACC_RAD", 0.5, 0.05, 50.0, "m", "waypoint acceptance radius"),
    ParamSpec("COM_OF_LOSS_T", 0.5, 0.05, 60.0, "s", "offboard setpoint loss timeout (then hold)"),
    ParamSpec("COM_DL_LOSS_T", 5.0, 0.5, 300.0, "s", "ground-station heartbeat loss timeout"),
    ParamSpec("AP_LINK_SIMTIME", 0, 0, 1, "", "link timeouts count 0: the lesser of wall and "
              "simulated time, 1: simulated time alone (a client on the held clock)",
              integer=True),
    ParamSpec("NAV_GCS_ACT", 0, 0, 3, "", "ground-station loss action: 0 none, 1 hold, 2 land, "
              "3 return", integer=True),
    ParamSpec("COM_SNS_LOSS_ACT", 2, 0, 2, "", "sensor-stream loss action: 0 none, 1 hold, 2 land",
              integer=True),
    ParamSpec("COM_ARM_MAX_TILT", 15.0, 1.0, 90.0, "deg", "arming check: largest tilt"),
    ParamSpec("SYS_FAILURE_EN", 0, 0, 1, "", "failure injection (MAV_CMD_INJECT_FAILURE): 0 "
              "refused, 1 allowed", integer=True),
    ParamSpec("BAT_LOW_THR", 0.15, 0.12, 0.5, "norm", "battery low level: charge fraction (warning)"),
    ParamSpec("BAT_CRIT_THR", 0.07, 0.05, 0.5, "norm", "battery critical level: charge fraction "
              "(COM_LOW_BAT_ACT; arming refused)"),
    ParamSpec("BAT_EMERGEN_THR", 0.05, 0.03, 0.5, "norm", "battery emergency level: charge fraction"),
    ParamSpec("COM_LOW_BAT_ACT", 0, 0, 3, "", "battery failsafe: 0 warn, 1 return, 2 land, "
              "3 return at critical, land at emergency", integer=True),
    ParamSpec("COM_RC_LOSS_T", 0.5, 0.0, 35.0, "s", "manual control (MANUAL_CONTROL) loss "
              "timeout"),
    ParamSpec("NAV_RCL_ACT", 2, 0, 3, "", "manual control loss action in POSCTL/ALTCTL: 0 none, "
              "1 hold, 2 return, 3 land", integer=True),
    ParamSpec("MPC_HOLD_DZ", 0.1, 0.0, 1.0, "norm", "stick deadzone"),
    ParamSpec("MPC_XY_MAN_EXPO", 0.6, 0.0, 1.0, "norm", "horizontal stick expo"),
    ParamSpec("MPC_Z_MAN_EXPO", 0.6, 0.0, 1.0, "norm", "throttle stick expo"),
    ParamSpec("MPC_YAW_EXPO", 0.6, 0.0, 1.0, "norm", "yaw stick expo"),
    ParamSpec("MPC_VEL_MANUAL", 2.0, 0.5, 10.0, "m/s", "POSCTL: horizontal speed at full stick"),
    ParamSpec("MPC_MAN_TILT_MAX", 20.0, 1.0, 35.0, "deg", "ALTCTL: tilt at full stick"),
    ParamSpec("MPC_MAN_Y_MAX", 60.0, 1.0, 400.0, "deg/s", "yaw rate at full stick"),
    ParamSpec("GF_ACTION", 2, 0, 5, "", "geofence breach action: 0 none, 1 warning, 2 hold, "
              "3 return, 4 terminate, 5 land", integer=True),
    ParamSpec("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m", "geofence: largest horizontal "
              "distance from home (0: none)"),
    ParamSpec("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m", "geofence: largest height above "
              "home (0: none)"),
    ParamSpec("GF_PREDICT", 1, 0, 1, "", "geofence: 1 also checks where braking would stop, "
              "0 the position only", integer=True),
    ParamSpec("SIM_BAT_DRAIN", 0.0, 0.0, 86400.0, "s", "simulated pack: time to drain it full "
              "to empty while armed (0: the physical drain)"),
    ParamSpec("SIM_BAT_MIN_PCT", 0.0, 0.0, 100.0, "%", "simulated pack: the charge it never "
              "falls below (PX4's 50 goes with its 60 s drain; here the drain is physical)"),
)
#: the plant's parameters (``plant.battery_link``): a set is forwarded to it (``simulator``)
SIMULATOR_PARAMETERS = ("SIM_BAT_DRAIN", "SIM_BAT_MIN_PCT")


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


def gain_spec(name: str, value: float, loop: str, f: dataclasses.Field, owner: str,
              attitude_input: str) -> ParamSpec:
    """The parameter of gain field ``f`` of ``loop``: bounds the tuner's range, the field's unit.

    ``owner`` opens the description (``PD roll``). When the unit follows the ``attitude_input``
    option the description names both readings; the unit is that of the running reading.
    """
    unit = gain_unit(f)
    description = f"{owner}: {gain_doc(f)}"
    if unit.force_times_arm is not None and loop in TILT_LOOPS:
        description += (f" (attitude_input torque: {unit.of(loop)}; force_times_arm: "
                        f"{unit.of(loop, 'force_times_arm')})")
    return ParamSpec(name, value, GAIN_MIN, GAIN_MAX, unit.of(loop, attitude_input), description)


def gain_specs(banks: dict[str, Gains], running: Gains) -> list[ParamSpec]:
    """Parameters of every inner-loop gain of each controller, then the running position loop."""
    reading = running.options.attitude_input
    specs = []
    for spec in REGISTRY:
        for loop in INNER_LOOPS:
            gains = getattr(banks[spec.name], loop)
            specs += [gain_spec(gain_param_name(spec.prefix, loop, f), getattr(gains, f.name), loop,
                                f, f"{spec.title} {loop}", reading)
                      for f in dataclasses.fields(gains)]
    for loop in POSITION_LOOPS:
        gains = getattr(running, loop)
        specs += [gain_spec(gain_param_name(POSITION_PREFIX, loop, f), getattr(gains, f.name), loop,
                            f, f"position {loop} (running controller)", reading)
                  for f in dataclasses.fields(gains)]
    return specs


# the settable options, by parameter name
OPTION_OF_PARAM = MappingProxyType({"AP_TILT_MAX_DEG": "tilt_limit_deg",
                                    "AP_TILT_RATE": "tilt_rate_limit_deg_s",
                                    "AP_Z_VEL_UP": "climb_rate_max_m_s",
                                    "AP_Z_VEL_DN": "descent_rate_max_m_s",
                                    "AP_Z_ACC_MAX": "vertical_accel_max_m_s2",
                                    "AP_XY_VEL_MAX": "horizontal_speed_max_m_s",
                                    "AP_XY_ACC_MAX": "horizontal_accel_max_m_s2",
                                    "AP_ACC_FF": "acceleration_feedforward"})


def option_specs(gains: Gains) -> list[ParamSpec]:
    """The controller choice, loop rates and limits of the running autopilot."""
    o = gains.options
    return [
        ParamSpec("AP_CONTROLLER", CONTROLLERS.index(gains.controller), 0, len(CONTROLLERS) - 1, "",
                  "inner-loop controller: " + ", ".join(f"{i} {c.prefix}" for i, c in
                                                        enumerate(REGISTRY)), integer=True),
        fixed("AP_INNER_HZ", o.inner_rate_hz, "Hz", "inner loop rate (set by the gain file)"),
        fixed("AP_OUTER_HZ", o.outer_rate_hz, "Hz", "outer loop rate (set by the gain file)"),
        ParamSpec("AP_TILT_MAX_DEG", o.tilt_limit_deg, 1.0, 89.0, "deg",
                  "tilt limit of the position loop"),
        ParamSpec("AP_TILT_RATE", o.tilt_rate_limit_deg_s, 0.0, 3600.0, "deg/s",
                  "fastest roll/pitch setpoint change of the position loop (0: no limit)"),
        ParamSpec("AP_Z_VEL_UP", o.climb_rate_max_m_s, 0.0, 20.0, "m/s",
                  "fastest climb of the altitude setpoint (0: no limit)"),
        ParamSpec("AP_Z_VEL_DN", o.descent_rate_max_m_s, 0.0, 20.0, "m/s",
                  "fastest descent of the altitude setpoint (0: no limit)"),
        ParamSpec("AP_Z_ACC_MAX", o.vertical_accel_max_m_s2, 0.0, 50.0, "m/s^2",
                  "vertical acceleration of the rate-limited altitude setpoint (0: no limit)"),
        ParamSpec("AP_XY_VEL_MAX", o.horizontal_speed_max_m_s, 0.0, 20.0, "m/s",
                  "fastest horizontal move of the position setpoint (0: no limit)"),
        ParamSpec("AP_XY_ACC_MAX", o.horizontal_accel_max_m_s2, 0.0, 50.0, "m/s^2",
                  "horizontal acceleration of the speed-limited position setpoint (0: no limit)"),
        ParamSpec("AP_ACC_FF", o.acceleration_feedforward, 0.0, 1.0, "1",
                  "weight of the reference acceleration fed forward into the position loop "
                  "(and the altitude loop of a law without one); 0 the paper's laws, 1 PX4's"),
        ParamSpec("AP_ATT_INPUT", ATTITUDE_INPUTS.index(o.attitude_input), 0,
                  len(ATTITUDE_INPUTS) - 1, "", "attitude input reading: 0 torque, "
                  "1 force times arm", integer=True, read_only=True),
        ParamSpec("AP_SATURATION", SATURATIONS.index(o.saturation), 0, len(SATURATIONS) - 1, "",
                  "saturation: 0 airframe limits, 1 thrust only", integer=True, read_only=True),
        fixed("AP_MAX_TWR", o.max_thrust_to_weight, "N/N",
              "thrust-to-weight limit of the thrust saturation"),
        ParamSpec("AP_MIXER", MIXERS.index(o.mixer), 0, len(MIXERS) - 1, "",
                  "mixer at the rotor limits: 0 priority, 1 air mode", integer=True,
                  read_only=True),
    ]


UNBOUNDED_MAX = 1000.0  # an EKF2 gate without a maximum (PX4 gives none) is served up to this


def ekf_specs(params: EkfParams) -> list[ParamSpec]:
    """The filter's EKF2 parameters (``autopilot.estimation.params``), with EKF2's names, units
    and bounds; EKF2_MAG_DECL is read-only (the autopilot looks it up at its origin)."""
    specs = []
    for f in dataclasses.fields(params):
        m = f.metadata
        if m["px4"] is None:
            continue
        maximum = m["maximum"] if m["maximum"] is not None else UNBOUNDED_MAX
        spec = ParamSpec(m["px4"], float(getattr(params, f.name)), m["minimum"], maximum,
                         m["unit"], m["doc"], integer=f.type in ("int", int),
                         read_only=m["px4"] == "EKF2_MAG_DECL")
        specs.append(spec)
    return specs


class Parameters:
    """Parameter values in a fixed order; gains reach the running controller through ``apply``.

    ``apply(gains)`` is called with the running controller's full gain set whenever a gain, the
    controller choice or a limit changes (``RunningController`` writes it into the flight
    controller). Settings are read with ``value(name)``. ``simulator(name, value)`` is
    called when one of ``SIMULATOR_PARAMETERS`` changes (the autopilot forwards it to the plant).
    """

    def __init__(self, gains: Gains, apply: Callable[[Gains], None] | None = None,
                 settings: Iterable[ParamSpec] = SETTINGS, actuator: str = "ideal",
                 ekf: EkfParams | None = None,
                 apply_ekf: Callable[[EkfParams], None] | None = None) -> None:
        self.banks = {c.name: gains if c.name == gains.controller else
                      dataclasses.replace(load_gains(default_preset(c.name, actuator)),
                                          options=gains.options)
                      for c in REGISTRY}
        self.running = gains.controller
        self.apply = apply
        self.ekf = ekf
        self.apply_ekf = apply_ekf
        self.specs = [spec.admitting() for spec in
                      gain_specs(self.banks, gains) + option_specs(gains) + list(settings)
                      + (ekf_specs(ekf) if ekf is not None else [])]
        self._ekf_field = ({f.metadata["px4"]: f.name for f in dataclasses.fields(ekf)
                            if f.metadata["px4"]} if ekf is not None else {})
        self.index = {spec.name: i for i, spec in enumerate(self.specs)}
        self.values = [float(spec.default) for spec in self.specs]
        self.simulator: Callable[[str, float], None] | None = None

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

    def refusal(self, name: str, value: float) -> str:
        """Why ``set(name, value)`` would refuse ``value`` ('' when it would take it), e.g.
        ``PD_ROLL_KP 1e+30 out of range 0..100 N m/rad``; at most 50 characters."""
        spec = self.spec(name)
        if spec is None:
            return f"{name}: no such parameter"[:REASON_CHARS]
        return spec.refusal(value)

    def set(self, name: str, value: float) -> list[str]:
        """Set ``name``; returns the names whose values changed (empty if refused or unchanged).

        ``refusal(name, value)`` says why a value is refused.
        """
        if self.refusal(name, value) or self.value(name) == value:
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
        elif name in self._ekf_field:
            f = self._ekf_field[name]
            kind = type(getattr(self.ekf, f))
            self.ekf = dataclasses.replace(self.ekf, **{f: kind(value)})
            if self.apply_ekf is not None:
                self.apply_ekf(self.ekf)
        elif name in OPTION_OF_PARAM:
            change = {OPTION_OF_PARAM[name]: float(value)}
            for kind, bank in self.banks.items():
                self.banks[kind] = dataclasses.replace(
                    bank, options=dataclasses.replace(bank.options, **change))
            self._apply()
        elif name in SIMULATOR_PARAMETERS and self.simulator is not None:
            self.simulator(name, float(value))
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
