"""The one flight builder: everything a flight needs, and the two processes it becomes.

A ``FlightSetup`` is a scenario with its gains, the airframe the plant simulates, the vehicle
model the autopilot believes, and the link conditions. The in-process flight
(``tuning.flights.inprocess``) and both kinds of pair (``tuning.flights.pairs``: spawned
interpreters and forked children) are built from it alone: the plant's side is one
``PlantConfig`` (a spawned plant gets it as the command line ``plant.__main__.arguments``
writes), the autopilot's side one ``AutopilotProcess`` or its command line.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.control.gains import Gains
from autopilot.estimation.params import EkfParams, ekf_parameters, load_ekf_params
from autopilot.failures import ScheduledFailure, failure_table
from autopilot.model import VehicleModel, load_model
from autopilot.sitl import ESTIMATORS, AutopilotProcess, ReferenceCommander
from link.config import ConfigError
from link.geo import Home
from link.mavlink import UdpEndpoint
from link.shaping import Impairment
from plant.airframe import Airframe, load_airframe
from plant.sensors.profile import SensorProfile, load_sensors
from plant.sitl import PlantConfig
from tuning.scenarios import Scenario

DEFAULT_EKF = "sitl"  # the filter tuning a flight believes unless told otherwise


def _default_ekf() -> EkfParams:
    return load_ekf_params(DEFAULT_EKF)


@dataclass(frozen=True)
class FlightSetup:
    """A scenario flown with ``gains`` on ``airframe`` by an autopilot that believes ``model``.

    ``sensor_link`` and ``actuator_link`` impair the two directions of a pair's link (seeded by
    ``link_seed``); the in-process flight flies the same impairments (``link_schedule``).
    ``gains_name`` is how reports name the gains (a preset name or a file). ``sensors`` is the
    plant's sensor profile (seeded by ``sensor_seed``), ``estimator`` what the autopilot flies
    (``truth``: ODOMETRY; ``ekf``: its filter over the sensors, believing ``ekf``), and
    ``failures`` the injected failures of the flight beside the scenario's own
    (``all_failures``).
    """

    scenario: Scenario
    gains: Gains
    airframe: Airframe
    model: VehicleModel
    gains_name: str = ""
    sensor_link: Impairment = Impairment()
    actuator_link: Impairment = Impairment()
    link_seed: int = 0
    sensors: SensorProfile = dataclasses.field(default_factory=load_sensors)
    sensor_seed: int = 0
    estimator: str = "truth"
    ekf: EkfParams = dataclasses.field(default_factory=_default_ekf)
    failures: tuple[ScheduledFailure, ...] = ()

    @classmethod
    def of(cls, scenario: Scenario, gains: Gains, airframe: Airframe | None = None,
           model: VehicleModel | None = None, *, gains_name: str | None = None,
           sensor_link: Impairment = Impairment(), actuator_link: Impairment = Impairment(),
           link_seed: int = 0) -> "FlightSetup":
        """A setup with the default ST-450 airframe and model where none are given, and the
        gain file's ``source`` as its name unless ``gains_name`` says otherwise."""
        return cls(scenario, gains, airframe or load_airframe(), model or load_model(),
                   gains.source if gains_name is None else gains_name, sensor_link,
                   actuator_link, link_seed)

    @property
    def tick_s(self) -> float:
        """The inner-loop (control) period, s."""
        return 1.0 / self.gains.options.inner_rate_hz

    @property
    def n_ticks(self) -> int:
        """Control ticks in the scenario's duration."""
        return int(round(self.scenario.duration_s * self.gains.options.inner_rate_hz))

    def plant_config(self, *, realtime: bool = False, spin_s: float = 0.0005,
                     log_path: Path | None = None) -> PlantConfig:
        """The plant of this flight: starts hovering in free air at the reference's start."""
        s = self.scenario
        return PlantConfig(
            airframe=self.airframe, control_rate_hz=self.gains.options.inner_rate_hz,
            physics_rate_hz=s.physics_rate_hz, actuator=s.actuator, wind=s.wind, seed=s.seed,
            start_ned_m=tuple(float(v) for v in s.start_position()), start_hovering=True,
            ground=False, duration_s=s.duration_s, realtime=realtime,
            sensor_link=self.sensor_link, actuator_link=self.actuator_link,
            link_seed=self.link_seed, spin_s=spin_s, log_path=log_path, sensors=self.sensors,
            sensor_seed=self.sensor_seed)

    @property
    def origin(self) -> Home:
        """The autopilot's local-frame origin: the plant's home (a scenario's default)."""
        return Home()

    def ekf_parameters(self) -> np.ndarray:
        """The filter's packed parameters, its declination from the autopilot's own magnetic
        model lookup at its origin (as PX4's EKF2_DECL_TYPE does)."""
        o = self.origin
        return ekf_parameters(self.ekf, o.lat_deg, o.lon_deg, o.alt_m)

    @property
    def all_failures(self) -> tuple[ScheduledFailure, ...]:
        """The scenario's failures, then this flight's."""
        return self.scenario.scheduled_failures() + self.failures

    def failure_table(self) -> np.ndarray:
        """The scheduled failures as the kernels read them."""
        return failure_table(self.all_failures, self.tick_s)

    def autopilot(self, plant: UdpEndpoint, *, spin_s: float = 0.0005,
                  log_path: Path | None = None) -> AutopilotProcess:
        """The autopilot of this flight, flying the scenario's reference from t = 0."""
        return AutopilotProcess(
            self.gains, self.model, plant, ReferenceCommander(self.scenario.reference, self.tick_s),
            physics_rate_hz=self.scenario.physics_rate_hz, log_path=log_path, spin_s=spin_s,
            estimator=self.estimator, ekf_params=self.ekf_parameters(), origin=self.origin,
            failure_table=self.failure_table())

    def autopilot_arguments(self, gains_path: Path, model_path: Path, log_path: Path,
                            ekf_path: Path | None = None) -> list[str]:
        """The command line of ``python -m autopilot`` that ``autopilot`` builds in process;
        ``ekf_path`` is a file holding ``self.ekf`` (needed for the ekf estimator)."""
        args = ["--gains", str(gains_path), "--model", str(model_path),
                "--reference", json.dumps(dataclasses.asdict(self.scenario.reference)),
                "--physics-rate-hz", f"{self.scenario.physics_rate_hz:.17g}",
                "--log", str(log_path), "--estimator", self.estimator]
        if self.estimator == "ekf":
            if ekf_path is None:
                raise ValueError("the ekf estimator's parameters need a file to be passed on")
            args += ["--ekf", str(ekf_path)]
        for f in self.all_failures:
            duration = "" if f.duration_s is None else f"+{f.duration_s!r}"
            args += ["--fail", f"{f.unit}:{f.kind}@{f.at_s!r}{duration}"]
        return args

    def reference_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(tick times (n,), the scenario's 18-value reference at each tick (n, 18))."""
        t_s = np.arange(self.n_ticks) * self.tick_s
        return t_s, np.ascontiguousarray(self.scenario.reference(t_s))


@dataclass(frozen=True)
class Sensing:
    """What the plant senses and what the autopilot flies on, as a ``FlightSetup`` holds it
    (``--sensors``, ``--sensor-seed``, ``--estimator``, ``--ekf``): the sensor profile seeded by
    ``sensor_seed``, the estimator (``truth`` or ``ekf``) and the filter's tuning, named
    ``ekf_name`` in reports. The default is every flight's until now: ideal sensors, the truth.
    """

    sensors: SensorProfile = dataclasses.field(default_factory=load_sensors)
    sensor_seed: int = 0
    estimator: str = "truth"
    ekf: EkfParams = dataclasses.field(default_factory=_default_ekf)
    ekf_name: str = DEFAULT_EKF

    @classmethod
    def load(cls, sensors: str = "ideal", sensor_seed: int = 0, estimator: str = "truth",
             ekf: str = DEFAULT_EKF) -> Sensing:
        """The sensing of a profile and a filter tuning given by name or file;
        ``ConfigError`` naming the bad flag (or file and key) and what it accepts."""
        if sensor_seed < 0:
            raise ConfigError(f"--sensor-seed must be >= 0, got {sensor_seed}")
        if estimator not in ESTIMATORS:
            raise ConfigError(f"--estimator must be one of {', '.join(ESTIMATORS)}, "
                              f"got {estimator!r}")
        return cls(load_sensors(sensors), sensor_seed, estimator, load_ekf_params(ekf), ekf)

    @property
    def default(self) -> bool:
        """True for the sensing every flight had before sensors existed (ideal, the truth)."""
        return self == Sensing()

    def describe(self) -> str:
        """One line for reports: the profile and its seed, what the autopilot flies."""
        flown = (f"its filter (tuning {self.ekf_name})" if self.estimator == "ekf"
                 else "the truth")
        return (f"sensors {self.sensors.name} (seed {self.sensor_seed}), the autopilot flying "
                f"{flown}")

    def apply(self, setup: FlightSetup) -> FlightSetup:
        """``setup`` sensing as this says (its other fields kept)."""
        return dataclasses.replace(setup, sensors=self.sensors, sensor_seed=self.sensor_seed,
                                   estimator=self.estimator, ekf=self.ekf)
