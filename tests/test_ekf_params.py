"""The estimator's parameters and tuning files, and its two lookups.

* ``EkfParams``' defaults are EKF2's (PX4-Autopilot src/modules/ekf2/*.yaml, listed here as
  read), ``tunings/default.yaml`` holds exactly them, every number of every tuning file says
  where it comes from (a comment on its line), and every field but gravity names its EKF2
  parameter.
* ``pack_ekf_params`` converts EKF2's units (ms, us, deg) to SI and puts the horizon at the
  largest delay.
* Bad tuning files are refused with one line naming the file, the key and the range.
* ``pressure_altitude_m`` inverts the ISA formula the plant's barometer uses;
  ``mag_declination_rad`` gives the WMM's declination (Zurich 2025.5: +3.48 deg).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest
import yaml

from autopilot.estimation import layout as L
from autopilot.estimation.geo import mag_declination_rad, pressure_altitude_m
from autopilot.estimation.params import (
    EKF2_NAMES,
    TUNING_DIR,
    EkfParams,
    load_ekf_params,
    pack_ekf_params,
    tuning_names,
)
from link.config import ConfigError

# EKF2's (name: default, min, max), as PX4-Autopilot's ekf2 parameter files give them
EKF2 = {
    "EKF2_GYR_NOISE": (0.015, 0.0001, 0.1), "EKF2_ACC_NOISE": (0.35, 0.01, 1.0),
    "EKF2_GYR_B_NOISE": (0.001, 0.0, 0.01), "EKF2_ACC_B_NOISE": (0.003, 0.0, 0.01),
    "EKF2_GPS_P_NOISE": (0.5, 0.01, 10.0), "EKF2_GPS_V_NOISE": (0.3, 0.01, 5.0),
    "EKF2_BARO_NOISE": (3.5, 0.01, 15.0), "EKF2_HEAD_NOISE": (0.3, 0.01, 1.0),
    "EKF2_GPS_P_GATE": (5.0, 1.0, None), "EKF2_GPS_V_GATE": (5.0, 1.0, None),
    "EKF2_BARO_GATE": (5.0, 1.0, None), "EKF2_HDG_GATE": (2.6, 1.0, None),
    "EKF2_GPS_DELAY": (110.0, 0.0, 300.0), "EKF2_BARO_DELAY": (0.0, 0.0, 300.0),
    "EKF2_MAG_DELAY": (0.0, 0.0, 300.0), "EKF2_NOAID_TOUT": (5_000_000, 500_000, 10_000_000),
    "EKF2_TAU_VEL": (0.25, None, 1.0), "EKF2_TAU_POS": (0.25, 0.1, 1.0),
    "EKF2_ANGERR_INIT": (0.1, 0.0, 0.5), "EKF2_GBIAS_INIT": (0.1, 0.0, 0.2),
    "EKF2_ABIAS_INIT": (0.2, 0.0, 0.5), "EKF2_MAG_DECL": (0.0, None, None),
    "EKF2_PREDICT_US": (10_000, 1000, 20_000),
}
FIELDS = {f.name: f for f in dataclasses.fields(EkfParams)}


def test_defaults_are_ekf2s():
    defaults = EkfParams()
    assert set(EKF2_NAMES.values()) == set(EKF2)
    assert set(FIELDS) - set(EKF2_NAMES) == {"gravity_m_s2"}
    for name, px4 in EKF2_NAMES.items():
        default, minimum, maximum = EKF2[px4]
        assert getattr(defaults, name) == default, px4
        meta = FIELDS[name].metadata
        assert meta["unit"] and meta["doc"]
        if minimum is not None:
            assert meta["minimum"] == minimum, px4
        if maximum is not None:
            assert meta["maximum"] == maximum, px4
    assert load_ekf_params("default") == defaults
    assert load_ekf_params() == defaults


def test_every_number_in_a_tuning_file_says_where_it_comes_from():
    assert tuning_names() == ["default", "realistic", "sitl"]
    for path in sorted(TUNING_DIR.glob("*.yaml")):
        for line in path.read_text().splitlines():
            if line and not line.startswith("#"):
                assert "#" in line, f"{path.name}: {line!r}"
        load_ekf_params(path)


@pytest.mark.parametrize("name", tuning_names())
def test_every_built_in_tuning_is_within_ekf2s_bounds(name):
    params = load_ekf_params(name)
    for f in dataclasses.fields(EkfParams):
        value, meta = getattr(params, f.name), f.metadata
        assert math.isfinite(value), (name, f.name)
        if meta["minimum"] is not None:
            assert value >= meta["minimum"], (name, f.name, value)
        if meta["maximum"] is not None:
            assert value <= meta["maximum"], (name, f.name, value)
    assert pack_ekf_params(params)[L.K_HORIZON_S] == pytest.approx(params.gps_delay_ms * 1e-3)


def test_the_sitl_tuning_matches_the_sitl_sensors():
    sitl = load_ekf_params("sitl")
    assert sitl.gyro_noise_rad_s == 0.01 and sitl.accel_noise_m_s2 == 0.1
    assert sitl.gps_delay_ms == 110.0 and sitl.baro_delay_ms == sitl.mag_delay_ms == 0.0
    assert sitl.gravity_m_s2 == 9.81
    # heading noise: 0.02 gauss per axis over the 0.216 gauss horizontal field
    assert abs(sitl.heading_noise_rad - 0.02 / 0.216) < 0.01


def test_the_realistic_tuning_matches_the_realistic_datasheets():
    real = load_ekf_params("realistic")
    root_hz, dt = math.sqrt(500.0), 1.0 / 500.0  # one IMU reading per 500 Hz prediction
    # ICM-42688-P noise densities: gyro 0.0028 dps/sqrt(Hz), accel 70 ug/sqrt(Hz)
    assert real.gyro_noise_rad_s == pytest.approx(math.radians(0.0028) * root_hz, rel=0.02)
    assert real.accel_noise_m_s2 == pytest.approx(70e-6 * 9.80665 * root_hz, rel=0.02)
    # bias random walks (rad/s/sqrt(s), m/s^2/sqrt(s)) as EKF2's per-prediction process noise
    assert real.gyro_bias_noise_rad_s2 * math.sqrt(dt) == pytest.approx(1.78e-5, rel=0.02)
    assert real.accel_bias_noise_m_s3 * math.sqrt(dt) == pytest.approx(3.0e-4, rel=0.02)
    assert real.gps_vel_noise_m_s == 0.05 and real.gps_delay_ms == 110.0  # NEO-M8N, EKF2's u-blox delay
    assert real.baro_delay_ms == real.mag_delay_ms == 0.0
    # EKF2's defaults where a white-noise belief cannot hold a slow error (baro wander, hard iron)
    assert real.baro_noise_m == EkfParams().baro_noise_m
    assert real.heading_noise_rad == EkfParams().heading_noise_rad
    assert real.gravity_m_s2 == 9.81


def test_packing_converts_to_si():
    p = dataclasses.replace(EkfParams(), gps_delay_ms=120.0, baro_delay_ms=30.0,
                            mag_delay_ms=200.0, no_aid_timeout_us=3_000_000,
                            mag_declination_deg=3.5)
    k = pack_ekf_params(p)
    assert k.shape == (L.K_COUNT,)
    assert k[L.K_GPS_DELAY_S] == pytest.approx(0.12) and k[L.K_MAG_DELAY_S] == pytest.approx(0.2)
    assert k[L.K_HORIZON_S] == pytest.approx(0.2)
    assert k[L.K_NOAID_TOUT_S] == pytest.approx(3.0)
    assert k[L.K_MAG_DECL_RAD] == pytest.approx(math.radians(3.5))
    assert k[L.K_GYR_NOISE] == p.gyro_noise_rad_s and k[L.K_HDG_GATE] == p.heading_gate_sd


def bad_file(tmp_path: Path, key: str, value) -> Path:
    """The default tuning with ``key`` set to ``value`` (or removed, for ``...``)."""
    data = yaml.safe_load((TUNING_DIR / "default.yaml").read_text())
    if value is ...:
        del data[key]
    else:
        data[key] = value
    path = tmp_path / "bad-tuning.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize(("key", "value", "fragments"), [
    ("gyro_noise_rad_s", 0.5, ["'gyro_noise_rad_s'", ">= 0.0001 and <= 0.1", "0.5"]),
    ("gps_delay_ms", -10.0, ["'gps_delay_ms'", ">= 0 and <= 300", "-10.0"]),
    ("gps_pos_gate_sd", 0.5, ["'gps_pos_gate_sd'", ">= 1", "0.5"]),
    ("no_aid_timeout_us", 5.5, ["'no_aid_timeout_us'", "must be an integer"]),
    ("no_aid_timeout_us", 100, ["'no_aid_timeout_us'", ">= 500000 and <= 1e+07"]),
    ("baro_noise_m", "loud", ["'baro_noise_m'", "must be a number", "'loud'"]),
    ("heading_gate_sd", float("nan"), ["'heading_gate_sd'", "must be finite"]),
    ("mag_gate_sd", 3.0, ["unknown key 'mag_gate_sd'", "accepted keys", "heading_gate_sd"]),
])
def test_bad_tuning_files_get_one_line_naming_file_key_and_range(tmp_path, key, value,
                                                                 fragments):
    path = bad_file(tmp_path, key, value)
    with pytest.raises(ConfigError, match="^" + re.escape(f"{path}: ")) as info:
        load_ekf_params(path)
    message = str(info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


def test_a_missing_key_takes_ekf2s_default_and_unknown_names_are_refused(tmp_path):
    assert load_ekf_params(bad_file(tmp_path, "tau_pos_s", ...)).tau_pos_s == 0.25
    with pytest.raises(ConfigError, match="unknown estimator tuning 'fast'.*default, realistic, sitl"):
        load_ekf_params("fast")
    with pytest.raises(ConfigError, match="cannot read file"):
        load_ekf_params(tmp_path / "none.yaml")


@pytest.mark.parametrize("altitude", [-300.0, 0.0, 488.0, 2500.0, 9000.0])
def test_pressure_altitude_inverts_the_isa_formula(altitude):
    pressure = 101325.0 * (1.0 - 2.25577e-5 * altitude) ** 5.25588
    assert pressure_altitude_m(pressure) == pytest.approx(altitude, abs=1e-6)


def test_the_declination_is_the_world_magnetic_models():
    zurich = math.degrees(mag_declination_rad(47.397742, 8.545594, 488.0, 2025.5))
    assert zurich == pytest.approx(3.48, abs=0.02)  # WMM2025 (NOAA's calculator: 3.48 E)
    east = math.degrees(mag_declination_rad(37.6, -122.4, 0.0, 2026.0))  # San Francisco
    assert 12.0 < east < 14.0  # east positive
    west = math.degrees(mag_declination_rad(40.7, -74.0, 0.0, 2026.0))  # New York
    assert -14.0 < west < -12.0
    with pytest.raises(ValueError, match="year 2040"):
        mag_declination_rad(47.4, 8.5, 0.0, 2040.0)
