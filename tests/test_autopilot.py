"""Control laws, outer-loop inversion and mixer against closed forms written out here."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from autopilot.control.controllers import control_batch
from autopilot.control.gains import KIND, load_gains, pack_gains
from autopilot.control.mixer import mix, saturate
from autopilot.control.layout import M_SPEED_MAX, M_SPEED_MIN, R_POS, R_VEL, pack_model
from autopilot.control.outer import position_law
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario
from tuning.analysis.scoring import axis_signals


def forward_eq8(speed, af):
    """U1 and the body torques of eq. (6)-(8) for rotor speeds (torque reading)."""
    s = speed * np.abs(speed)
    ct, cd, l = af.thrust_coeff_n_s2, af.drag_coeff_nm_s2, af.arm_length_m
    return np.array([ct * s.sum(), l * ct * (s[3] - s[1]), l * ct * (s[0] - s[2]),
                     cd * (s[0] - s[1] + s[2] - s[3])])


def options(preset, **changes):
    g = load_gains(preset)
    return dataclasses.replace(g, options=dataclasses.replace(g.options, **changes))


@pytest.mark.parametrize("saturation", ["airframe", "thrust"])
def test_mixer_inverts_eq8_inside_the_limits(airframe, vehicle_model, saturation):
    model = pack_model(vehicle_model, options("pd-ga", saturation=saturation).options)
    rng = np.random.default_rng(3)
    for _ in range(200):
        u = np.array([rng.uniform(12, 30), *rng.uniform(-0.2, 0.2, 2), rng.uniform(-0.01, 0.01)])
        command = np.empty(4)
        mix(u, model, command)
        assert np.allclose(forward_eq8(command * model[M_SPEED_MAX], airframe), u, rtol=1e-9, atol=1e-12)


def test_mixer_keeps_every_rotor_in_range_and_finite(airframe, vehicle_model):
    model = pack_model(vehicle_model, options("pd-ga", saturation="airframe").options)
    lo, hi = model[M_SPEED_MIN] / model[M_SPEED_MAX], 1.0
    rng = np.random.default_rng(4)
    cases = [rng.normal(0, 1, 4) * [50, 10, 10, 2] for _ in range(500)]
    cases += [np.array([np.nan, 1, 1, 1]), np.array([1e300, -1e300, np.inf, -np.inf]), np.zeros(4)]
    for u in cases:
        u = u.copy()
        command = np.empty(4)
        saturate(u, model)
        mix(u, model, command)
        assert np.isfinite(command).all()
        assert (command >= lo - 1e-12).all() and (command <= hi + 1e-12).all()


def test_mixer_sacrifices_yaw_before_thrust_and_roll(airframe, vehicle_model):
    model = pack_model(vehicle_model, options("pd-ga", saturation="airframe").options)
    hover = airframe.hover_thrust_n
    u = np.array([2 * hover, 0.3, 0.0, 5.0])  # yaw demand far beyond what the rotors give
    command = np.empty(4)
    mix(u.copy(), model, command)
    got = forward_eq8(command * model[M_SPEED_MAX], airframe)
    assert np.allclose(got[:3], u[:3], rtol=1e-9)
    assert 0 < got[3] < u[3]


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0, -120.0, 179.0])
def test_outer_loop_inverts_thrust_direction_exactly(airframe, vehicle_model, yaw_deg):
    gains = load_gains("pd-ga")
    model = pack_model(vehicle_model, gains.options)
    g_vec = pack_gains(gains)
    yaw = math.radians(yaw_deg)
    meas = np.zeros(12)
    meas[5] = yaw
    ref = np.zeros(18)
    ref[R_POS:R_POS + 2] = [0.21, -0.13]  # a 2-4 m/s^2 demand, inside the tilt limit
    ref[R_VEL:R_VEL + 2] = [0.1, 0.05]
    roll, pitch = position_law(meas, ref, g_vec, model)
    ax = gains.x.kp * 0.21 + gains.x.kd * 0.1
    ay = gains.y.kp * -0.13 + gains.y.kd * 0.05
    # thrust m g / (cos roll cos pitch) along -z_body of R = Rz(yaw) Ry(pitch) Rx(roll)
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    body_z = np.array([cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr])
    accel = -airframe.gravity_m_s2 / (cr * cp) * body_z
    assert accel[0] == pytest.approx(ax, rel=1e-12) and accel[1] == pytest.approx(ay, rel=1e-12)


def test_outer_loop_respects_the_tilt_limit(airframe, vehicle_model):
    gains = options("pd-ga", tilt_limit_deg=20.0)
    model = pack_model(vehicle_model, gains.options)
    ref = np.zeros(18)
    ref[R_POS:R_POS + 2] = [50.0, 40.0]
    roll, pitch = position_law(np.zeros(12), ref, pack_gains(gains), model)
    tilt = math.acos(math.cos(roll) * math.cos(pitch))
    assert tilt == pytest.approx(math.radians(20.0), rel=1e-9)


def linear_step(a1, a0, step, t):
    """Solution of e'' + a1 e' + a0 e = 0 from e(0) = step, e'(0) = 0 (scipy, independent)."""
    sol = solve_ivp(lambda _t, y: [y[1], -a1 * y[1] - a0 * y[0]], (0, t[-1]), [step, 0.0],
                    t_eval=t, rtol=1e-10, atol=1e-12)
    return sol.y[0]


@pytest.mark.parametrize("preset", ["pd-ga", "bsc-ga", "smc-linear"])
def test_roll_step_follows_the_designed_error_dynamics(airframe, preset):
    """Pure roll at small angle is exactly phi'' = tau / Ix, so each law's error ODE shows."""
    ix = airframe.inertia_kg_m2[0]
    if preset == "smc-linear":  # boundary layer wide enough that sat() stays linear
        gains = load_gains("smc-ga")
        gains = dataclasses.replace(gains, roll=dataclasses.replace(gains.roll, boundary=50.0))
        k1, k2, width = gains.roll.k1, gains.roll.k2, 50.0
        a1, a0 = k1 + k2 / width, k1 * k2 / width
    else:
        gains = load_gains(preset)
    if preset == "pd-ga":
        a1, a0 = gains.roll.kd / ix, gains.roll.kp / ix
    elif preset == "bsc-ga":
        c1, c2 = gains.roll.c1, gains.roll.c2
        a1, a0 = c1 + c2, 1 + c1 * c2
    gains = dataclasses.replace(gains, options=dataclasses.replace(gains.options, inner_rate_hz=1000.0))
    scenario = dataclasses.replace(load_scenario("step-roll"), duration_s=1.0)
    log = simulate(FlightSetup.of(scenario, gains, airframe))
    ref, roll = axis_signals(log)["roll"]
    expected = linear_step(a1, a0, math.radians(5.0), log.t_s)
    # one control period of ZOH delay is the only difference from the continuous closed loop
    assert np.abs((ref - roll) - expected).max() < 0.03 * math.radians(5.0)


def test_backstepping_lyapunov_function_decreases(airframe):
    gains = load_gains("bsc-ga")
    step = dataclasses.replace(load_scenario("step-yaw"), duration_s=1.0)
    log = simulate(FlightSetup.of(step, gains, airframe))
    ref, yaw = axis_signals(log)["yaw"]
    e = ref - yaw
    de = -np.gradient(yaw, log.t_s)
    v2 = 0.5 * (e ** 2 + (de + gains.yaw.c1 * e) ** 2)
    assert v2[-1] < 1e-4 * v2[0]
    assert np.all(np.diff(v2[5:]) <= 1e-9 * v2[0])


def test_batch_control_equals_single_vehicle_calls(airframe, vehicle_model):
    gains = load_gains("smc-pso")
    model = pack_model(vehicle_model, gains.options)
    rng = np.random.default_rng(5)
    n = 6
    odom = np.zeros((n, 13))
    odom[:, 6] = 1.0
    odom[:, 10:13] = rng.normal(0, 0.5, (n, 3))
    odom[:, :6] = rng.normal(0, 1, (n, 6))
    ref = rng.normal(0, 0.2, (n, 18))
    matrix = pack_gains(gains) * rng.uniform(0.5, 1.5, (n, 16))
    u, cmd, sp = np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 2))
    kind = KIND[gains.controller]
    control_batch(kind, odom, ref, matrix, model, True, True, sp, u, cmd)
    for i in range(n):
        u1, c1, s1 = np.zeros((1, 4)), np.zeros((1, 4)), np.zeros((1, 2))
        control_batch(kind, odom[i:i + 1], ref[i:i + 1], matrix[i:i + 1], model, True, True, s1, u1,
                      c1)
        assert np.array_equal(u1[0], u[i]) and np.array_equal(c1[0], cmd[i])
