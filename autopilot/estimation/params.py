"""The estimator's parameters: PX4 EKF2's, in EKF2's units, loaded from a tuning file.

Each field of ``EkfParams`` is one EKF2 parameter (``EKF2_NAMES``: field -> PX4 name) with
EKF2's default and bounds, as PX4-Autopilot's ``src/modules/ekf2/module.yaml`` and
``params_*.yaml`` give them (``EKF2_GPS_DELAY`` from ``params_gnss.yaml`` of the releases
before it became ``SENS_GPS0_DELAY``); the field's metadata holds the PX4 name, unit and
description, and its accepted range (``link.config.limits``), so a bad tuning file gets one
line naming the file, the key and the range. Units are EKF2's (ms for delays, us for the
prediction period and the no-aiding timeout, deg for the declination); ``pack_ekf_params``
converts to SI for the kernel.

One field has no EKF2 parameter: ``gravity_m_s2`` (EKF2 uses the constant CONSTANTS_ONE_G,
9.80665 m/s^2; the autopilot sets its vehicle model's gravity). EKF2's heading fusion gate is
``EKF2_HDG_GATE`` (default 2.6 SD); ``EKF2_MAG_GATE`` (3 SD) gates 3-axis magnetometer fusion,
which this filter does not do.

Built-in tunings (``TUNING_DIR``): ``default`` (EKF2's defaults), ``sitl`` (the PX4 SIH-grade
sensors of the SITL plant) and ``realistic`` (a Pixhawk 6C class vehicle's datasheets: the
plant's realistic profile as an EKF2 user would set it); every number there says where it comes
from.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from autopilot.estimation.geo import mag_declination_rad

from autopilot.estimation.layout import (
    K_ABIAS_INIT,
    K_ACC_B_NOISE,
    K_ACC_NOISE,
    K_ANGERR_INIT,
    K_BARO_DELAY_S,
    K_BARO_GATE,
    K_BARO_NOISE,
    K_COUNT,
    K_GBIAS_INIT,
    K_GPS_DELAY_S,
    K_GPS_P_GATE,
    K_GPS_P_NOISE,
    K_GPS_V_GATE,
    K_GPS_V_NOISE,
    K_GRAVITY,
    K_GYR_B_NOISE,
    K_GYR_NOISE,
    K_HDG_GATE,
    K_HEAD_NOISE,
    K_HORIZON_S,
    K_MAG_DECL_RAD,
    K_MAG_DELAY_S,
    K_NOAID_TOUT_S,
    K_PREDICT_S,
    K_TAU_POS_S,
    K_TAU_VEL_S,
)
from link.config import builtin_names, limits, load, resolve

TUNING_DIR = Path(__file__).with_name("tunings")


def ekf_param(px4: str | None, default: float, minimum: float | None, maximum: float | None,
              unit: str, doc: str) -> Any:
    """A parameter field: its PX4 name (None: not an EKF2 parameter), default, accepted range
    [minimum, maximum] (None: unbounded on that side), unit and description."""
    metadata = {**limits(ge=minimum, le=maximum), "px4": px4, "minimum": minimum,
                "maximum": maximum, "unit": unit, "doc": doc}
    return field(default=default, metadata=metadata)


@dataclass(frozen=True)
class EkfParams:
    """EKF2's parameters the estimator uses (units in the field names, EKF2's)."""

    gyro_noise_rad_s: float = ekf_param(
        "EKF2_GYR_NOISE", 0.015, 0.0001, 0.1, "rad/s",
        "Rate gyro noise for covariance prediction (1-sigma per reading)")
    accel_noise_m_s2: float = ekf_param(
        "EKF2_ACC_NOISE", 0.35, 0.01, 1.0, "m/s^2",
        "Accelerometer noise for covariance prediction (1-sigma per reading)")
    gyro_bias_noise_rad_s2: float = ekf_param(
        "EKF2_GYR_B_NOISE", 0.001, 0.0, 0.01, "rad/s^2",
        "Process noise for IMU rate gyro bias prediction")
    accel_bias_noise_m_s3: float = ekf_param(
        "EKF2_ACC_B_NOISE", 0.003, 0.0, 0.01, "m/s^3",
        "Process noise for IMU accelerometer bias prediction")
    gps_pos_noise_m: float = ekf_param(
        "EKF2_GPS_P_NOISE", 0.5, 0.01, 10.0, "m", "Measurement noise for GNSS position")
    gps_vel_noise_m_s: float = ekf_param(
        "EKF2_GPS_V_NOISE", 0.3, 0.01, 5.0, "m/s", "Measurement noise for GNSS velocity")
    baro_noise_m: float = ekf_param(
        "EKF2_BARO_NOISE", 3.5, 0.01, 15.0, "m", "Measurement noise for barometric altitude")
    heading_noise_rad: float = ekf_param(
        "EKF2_HEAD_NOISE", 0.3, 0.01, 1.0, "rad",
        "Measurement noise for magnetic heading fusion")
    gps_pos_gate_sd: float = ekf_param(
        "EKF2_GPS_P_GATE", 5.0, 1.0, None, "SD", "Gate size for GNSS position fusion")
    gps_vel_gate_sd: float = ekf_param(
        "EKF2_GPS_V_GATE", 5.0, 1.0, None, "SD", "Gate size for GNSS velocity fusion")
    baro_gate_sd: float = ekf_param(
        "EKF2_BARO_GATE", 5.0, 1.0, None, "SD",
        "Gate size for barometric and GPS height fusion")
    heading_gate_sd: float = ekf_param(
        "EKF2_HDG_GATE", 2.6, 1.0, None, "SD", "Gate size for heading fusion")
    gps_delay_ms: float = ekf_param(
        "EKF2_GPS_DELAY", 110.0, 0.0, 300.0, "ms",
        "GPS measurement delay relative to IMU measurements")
    baro_delay_ms: float = ekf_param(
        "EKF2_BARO_DELAY", 0.0, 0.0, 300.0, "ms",
        "Barometer measurement delay relative to IMU measurements")
    mag_delay_ms: float = ekf_param(
        "EKF2_MAG_DELAY", 0.0, 0.0, 300.0, "ms",
        "Magnetometer measurement delay relative to IMU measurements")
    predict_us: int = ekf_param(
        "EKF2_PREDICT_US", 10_000, 1_000, 20_000, "us",
        "EKF prediction period (the IMU readings of a period are accumulated into one "
        "prediction of the delayed state; the output predictor runs on every reading)")
    no_aid_timeout_us: int = ekf_param(
        "EKF2_NOAID_TOUT", 5_000_000, 500_000, 10_000_000, "us",
        "Maximum inertial dead-reckoning time (then the horizontal solution is invalid)")
    tau_vel_s: float = ekf_param(
        "EKF2_TAU_VEL", 0.25, 0.0, 1.0, "s",
        "Time constant of the velocity output prediction and smoothing filter (PX4 gives no "
        "minimum; the filter uses at least one update interval)")
    tau_pos_s: float = ekf_param(
        "EKF2_TAU_POS", 0.25, 0.1, 1.0, "s", "Output predictor position time constant")
    tilt_error_init_rad: float = ekf_param(
        "EKF2_ANGERR_INIT", 0.1, 0.0, 0.5, "rad",
        "1-sigma tilt angle uncertainty after gravity vector alignment")
    gyro_bias_init_rad_s: float = ekf_param(
        "EKF2_GBIAS_INIT", 0.1, 0.0, 0.2, "rad/s", "1-sigma IMU gyro switch-on bias")
    accel_bias_init_m_s2: float = ekf_param(
        "EKF2_ABIAS_INIT", 0.2, 0.0, 0.5, "m/s^2", "1-sigma IMU accelerometer switch-on bias")
    mag_declination_deg: float = ekf_param(
        "EKF2_MAG_DECL", 0.0, -180.0, 180.0, "deg",
        "Magnetic declination (east of true north; set from the autopilot's WMM lookup)")
    gravity_m_s2: float = ekf_param(
        None, 9.80665, 9.0, 10.5, "m/s^2",
        "Gravity the prediction adds along NED down (EKF2: the constant CONSTANTS_ONE_G)")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if not math.isfinite(getattr(self, f.name)):
                raise ValueError(f"{f.name} must be finite, got {getattr(self, f.name)!r}")


EKF2_NAMES: Mapping[str, str] = MappingProxyType(
    {f.name: f.metadata["px4"] for f in dataclasses.fields(EkfParams) if f.metadata["px4"]})


def horizon_delay_s(params: EkfParams) -> float:
    """How far the filter's state lags the current time: the largest sensor delay, s."""
    return max(params.gps_delay_ms, params.baro_delay_ms, params.mag_delay_ms) * 1e-3


def pack_ekf_params(params: EkfParams) -> np.ndarray:
    """The parameters as the kernel reads them (layout ``K_*``), in SI units (s, rad)."""
    out = np.empty(K_COUNT)
    out[K_GYR_NOISE] = params.gyro_noise_rad_s
    out[K_ACC_NOISE] = params.accel_noise_m_s2
    out[K_GYR_B_NOISE] = params.gyro_bias_noise_rad_s2
    out[K_ACC_B_NOISE] = params.accel_bias_noise_m_s3
    out[K_GPS_P_NOISE] = params.gps_pos_noise_m
    out[K_GPS_V_NOISE] = params.gps_vel_noise_m_s
    out[K_BARO_NOISE] = params.baro_noise_m
    out[K_HEAD_NOISE] = params.heading_noise_rad
    out[K_GPS_P_GATE] = params.gps_pos_gate_sd
    out[K_GPS_V_GATE] = params.gps_vel_gate_sd
    out[K_BARO_GATE] = params.baro_gate_sd
    out[K_HDG_GATE] = params.heading_gate_sd
    out[K_GPS_DELAY_S] = params.gps_delay_ms * 1e-3
    out[K_BARO_DELAY_S] = params.baro_delay_ms * 1e-3
    out[K_MAG_DELAY_S] = params.mag_delay_ms * 1e-3
    out[K_HORIZON_S] = horizon_delay_s(params)
    out[K_NOAID_TOUT_S] = params.no_aid_timeout_us * 1e-6
    out[K_PREDICT_S] = params.predict_us * 1e-6
    out[K_TAU_VEL_S] = params.tau_vel_s
    out[K_TAU_POS_S] = params.tau_pos_s
    out[K_ANGERR_INIT] = params.tilt_error_init_rad
    out[K_GBIAS_INIT] = params.gyro_bias_init_rad_s
    out[K_ABIAS_INIT] = params.accel_bias_init_m_s2
    out[K_MAG_DECL_RAD] = math.radians(params.mag_declination_deg)
    out[K_GRAVITY] = params.gravity_m_s2
    return out


DECLINATION_YEAR = 2026.0  # the epoch of the autopilot's own magnetic-model lookup


def ekf_parameters(params: EkfParams, lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
    """``params`` packed for the kernel with EKF2_MAG_DECL set from the autopilot's magnetic
    model at its origin (PX4's EKF2_DECL_TYPE: the declination is looked up, not configured)."""
    decl = math.degrees(mag_declination_rad(lat_deg, lon_deg, alt_m, DECLINATION_YEAR))
    return pack_ekf_params(dataclasses.replace(params, mag_declination_deg=decl))


def tuning_names() -> list[str]:
    """The built-in tunings (``tunings/*.yaml`` stems)."""
    return builtin_names(TUNING_DIR)


def load_ekf_params(name_or_path: str | Path = "default") -> EkfParams:
    """A built-in tuning by name (``tuning_names``) or a tuning file: every key checked
    against its range (``link.config.ConfigError`` naming the file, the key and the range)."""
    return load(EkfParams, resolve(name_or_path, TUNING_DIR, "estimator tuning",
                                   "built-in tunings"))
