"""Tests of plant.replay: CSV round trip, hover, ESC spin-up from rest, and bad input files.

Expected trajectories are closed forms (hover: no motion; spin-up from rest: the free-fall
parabola corrected by the thrust of rotors following the saturated motor lag), not the plant.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from link.config import ConfigError
from plant.airframe import DEFAULT_AIRFRAME, load_airframe
from plant.replay import OUTPUT_HEADER, replay, replay_arrays

AF = load_airframe()
G = AF.gravity_m_s2
HOVER = AF.hover_speed_rad_s
K = AF.motor.gain_rpm_per_pwm_s * math.pi / 30.0  # rad/s per PWM per s
A = AF.motor.pole_rad_s
SPEED_MAX = K * AF.motor.pwm_max / A

EXPECTED_HEADER = "t,x,y,z,vx,vy,vz,roll,pitch,yaw,p,q,r"


def write_log(path, header: str, t, values) -> None:
    lines = [header] + [",".join(repr(float(v)) for v in (ti, *row)) for ti, row in zip(t, values)]
    path.write_text("\n".join(lines) + "\n")


def read_output(path):
    lines = path.read_text().splitlines()
    return lines[0], np.array([[float(c) for c in line.split(",")] for line in lines[1:]])


def test_output_columns_constant() -> None:
    assert ",".join(OUTPUT_HEADER) == EXPECTED_HEADER


def test_hover_round_trip(tmp_path) -> None:
    # Rotors at the trim speed from the first step (ideal actuator), so the vehicle starting at
    # rest at the origin never moves.
    t = np.arange(201) * 0.01
    src, dst = tmp_path / "hover.csv", tmp_path / "out.csv"
    write_log(src, "t,w1,w2,w3,w4", t, np.full((len(t), 4), HOVER))
    rows = replay(src, dst)
    header, out = read_output(dst)
    assert rows == len(t) == out.shape[0]
    assert header == EXPECTED_HEADER
    assert out.shape[1] == 13
    np.testing.assert_array_equal(out[:, 0], t)
    assert np.abs(out[:, 1:]).max() < 1e-9
    # Full precision: the file reproduces the in-memory replay bit for bit.
    np.testing.assert_array_equal(out, replay_arrays(t, np.full((len(t), 4), HOVER), "w", AF))


def test_replay_accepts_airframe_path_and_rate(tmp_path) -> None:
    t = np.arange(11) * 0.004
    src, dst = tmp_path / "hover.csv", tmp_path / "out.csv"
    write_log(src, "t,w1,w2,w3,w4", t, np.full((len(t), 4), HOVER))
    assert replay(src, dst, airframe=DEFAULT_AIRFRAME, physics_rate_hz=500.0) == len(t)
    _, out = read_output(dst)
    assert np.abs(out[:, 1:]).max() < 1e-9


def spin_up_fall(t: np.ndarray) -> np.ndarray:
    """z(t) from rest with rotors at 0 and the PWM saturated at pwm_max.

    Omega(t) = W (1 - e^{-a t}), W = K pwm_max / a, all four equal, vehicle level, so
    z'' = g - (4 CT / m) Omega^2 and z(t) = int_0^t (t - s) z''(s) ds in closed form.
    """
    c = 4.0 * AF.thrust_coeff_n_s2 * SPEED_MAX ** 2 / AF.mass_kg

    def ramp(rate):  # int_0^t (t - s) e^{-rate s} ds
        return t / rate - (1.0 - np.exp(-rate * t)) / rate ** 2

    return 0.5 * G * t ** 2 - c * (0.5 * t ** 2 - 2.0 * ramp(A) + ramp(2.0 * A))


def test_esc_log_from_rest_falls(tmp_path) -> None:
    # u = 0.3 sets a rotor-speed target below hover; starting from 0 rad/s the ESC saturates
    # at pwm_max (for about 60 ms), the rotors spin up along the motor lag, and the vehicle
    # first drops almost in free fall.
    t = np.arange(41) * 0.005
    src, dst = tmp_path / "esc.csv", tmp_path / "out.csv"
    write_log(src, "t,u1,u2,u3,u4", t, np.full((len(t), 4), 0.3))
    assert replay(src, dst) == len(t)
    _, out = read_output(dst)
    early = (out[:, 0] > 0.0) & (out[:, 0] <= 0.05 + 1e-12)
    assert early.sum() == 10
    te, z = out[early, 0], out[early, 3]
    np.testing.assert_allclose(z, 0.5 * G * te ** 2, rtol=0.05)
    # observed ~1e-9 (the closed form cancels digits at small t); the thrust term is 5 %
    np.testing.assert_allclose(z, spin_up_fall(te), rtol=1e-7)
    assert np.abs(out[:, [1, 2, 4, 5, 7, 8, 9, 10, 11, 12]]).max() < 1e-12  # straight down, level
    assert np.all(np.diff(out[:, 3]) > 0.0)


def test_replay_arrays_names_samples() -> None:
    with pytest.raises(ConfigError, match=r"<arrays>: sample 2: t = 0\.001 does not exceed"):
        replay_arrays([0.0, 0.001, 0.001], np.zeros((3, 4)), "w", AF)
    with pytest.raises(ValueError, match="kind must be one of w, u"):
        replay_arrays([0.0, 0.001], np.zeros((2, 4)), "x", AF)


HEADER_W = "t,w1,w2,w3,w4"
ACCEPTED = "accepted headers: t,w1,w2,w3,w4 or t,u1,u2,u3,u4"

BAD_FILES = {
    "unknown header": ("t,m1,m2,m3,m4\n0,1,1,1,1\n0.001,1,1,1,1\n",
                       ["line 1: unknown header 't,m1,m2,m3,m4'", ACCEPTED]),
    "mixed header": ("t,w1,w2,u3,u4\n0,1,1,1,1\n0.001,1,1,1,1\n",
                     ["unknown header", ACCEPTED]),
    "empty file": ("", ["empty file", "t,w1,w2,w3,w4 or t,u1,u2,u3,u4"]),
    "non-numeric cell": (f"{HEADER_W}\n0,1,1,1,1\n0.001,1,abc,1,1\n",
                         ["line 3: column 'w2' is not a number: 'abc'"]),
    "wrong column count": (f"{HEADER_W}\n0,1,1,1,1\n0.001,1,1,1\n",
                           ["line 3: 4 columns, expected 5"]),
    "nan": (f"{HEADER_W}\n0,1,1,1,1\n0.001,nan,1,1,1\n",
            ["line 3: column 'w1' is nan", "finite"]),
    "infinite time": (f"{HEADER_W}\n0,1,1,1,1\ninf,1,1,1,1\n",
                      ["line 3: column 't' is inf", "finite"]),
    "negative rotor speed": (f"{HEADER_W}\n0,1,1,1,1\n0.001,1,1,-3.5,1\n",
                             ["line 3: column 'w3' is -3.5", "rotor speeds must be >= 0 rad/s"]),
    "non-increasing t": (f"{HEADER_W}\n0,1,1,1,1\n0.002,1,1,1,1\n0.002,1,1,1,1\n",
                         ["line 4: t = 0.002 does not exceed the previous t = 0.002",
                          "strictly increasing"]),
    "decreasing t": (f"{HEADER_W}\n0,1,1,1,1\n0.002,1,1,1,1\n0.001,1,1,1,1\n",
                     ["line 4: t = 0.001 does not exceed", "strictly increasing"]),
    "interval not a multiple": ("t,u1,u2,u3,u4\n0,0.5,0.5,0.5,0.5\n0.001,0.5,0.5,0.5,0.5\n"
                                "0.0025,0.5,0.5,0.5,0.5\n",
                                ["line 4: t = 0.0025 is 0.0015 s after the previous sample",
                                 "not a whole number of physics steps of 0.001 s (1000 Hz"]),
    "interval shorter than a step": (f"{HEADER_W}\n0,1,1,1,1\n0.0004,1,1,1,1\n",
                                     ["line 3: t = 0.0004", "not a whole number of physics steps"]),
    "one row": (f"{HEADER_W}\n0,1,1,1,1\n", ["needs at least 2 samples", "got 1"]),
    "header only": (f"{HEADER_W}\n", ["needs at least 2 samples", "got 0"]),
}


@pytest.mark.parametrize("content, fragments", BAD_FILES.values(), ids=BAD_FILES.keys())
def test_bad_files(tmp_path, content: str, fragments: list[str]) -> None:
    src = tmp_path / "log.csv"
    src.write_text(content)
    with pytest.raises(ConfigError) as info:
        replay(src, tmp_path / "out.csv")
    message = str(info.value)
    assert message.startswith(f"{src}: ")
    for fragment in fragments:
        assert fragment in message, message
    assert not (tmp_path / "out.csv").exists()


def test_missing_file(tmp_path) -> None:
    src = tmp_path / "nope.csv"
    with pytest.raises(ConfigError) as info:
        replay(src, tmp_path / "out.csv")
    message = str(info.value)
    assert message.startswith(f"{src}: cannot read motor log")
    assert "t,w1,w2,w3,w4 or t,u1,u2,u3,u4" in message
    assert isinstance(info.value, ValueError)


def test_blank_lines_and_spaces_are_tolerated(tmp_path) -> None:
    src, dst = tmp_path / "log.csv", tmp_path / "out.csv"
    src.write_text(f"t, w1, w2, w3, w4\n0, {HOVER!r}, {HOVER!r}, {HOVER!r}, {HOVER!r}\n\n"
                   f"0.01,{HOVER!r},{HOVER!r},{HOVER!r},{HOVER!r}\n")
    assert replay(src, dst) == 2
