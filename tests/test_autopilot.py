"""Control laws, outer-loop inversion and mixer against closed forms written out here."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from autopilot.control.controllers import control_batch
from autopilot.control.gains import KIND, load_gains, pack_gains, with_derived_laws
from autopilot.control.layout import (G_COUNT, G_X, G_X_KI, G_Y, G_Y_KI, M_OUTER_DT, M_SPEED_MAX,
                                      M_SPEED_MIN, O_COUNT, O_INT_X, O_INT_Y, O_PITCH_SP, O_ROLL_SP,
                                      O_X_SP, O_XY_HELD, R_ACC, R_POS, R_VEL, pack_model)
from autopilot.control.mixer import mix, saturate
from autopilot.control.outer import limit_climb_rate, limit_horizontal_speed, position_law
from plant.wind import WindParams
from tuning.analysis.scoring import axis_signals
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario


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


def outer_setpoint(meas, ref, g_vec, model, state=None):
    """(roll, pitch) setpoints of one outer tick from a fresh (or the given) outer state."""
    state = np.zeros(O_COUNT) if state is None else state
    position_law(meas, ref, g_vec, model, state)
    return state[O_ROLL_SP], state[O_PITCH_SP]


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
    roll, pitch = outer_setpoint(meas, ref, g_vec, model)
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
    roll, pitch = outer_setpoint(np.zeros(12), ref, pack_gains(gains), model)
    tilt = math.acos(math.cos(roll) * math.cos(pitch))
    assert tilt == pytest.approx(math.radians(20.0), rel=1e-9)


def linear_step(a1, a0, step, t):
    """Solution of e'' + a1 e' + a0 e = 0 from e(0) = step, e'(0) = 0 (scipy, independent)."""
    sol = solve_ivp(lambda _t, y: [y[1], -a1 * y[1] - a0 * y[0]], (0, t[-1]), [step, 0.0],
                    t_eval=t, rtol=1e-10, atol=1e-12)
    return sol.y[0]


@pytest.mark.parametrize("preset", ["pd-ga", "bsc-ga", "bsc-derived", "smc-linear",
                                    "smc-printed-linear"])
def test_roll_step_follows_the_designed_error_dynamics(airframe, preset):
    """Pure roll at small angle is exactly phi'' = tau / Ix, so each law's error ODE shows.

    The paper presets (``bsc-ga``, ``smc-printed-linear``) divide by the printed b1 = l/Ix, so
    their roll loop is the designed one times 1/l; ``bsc-derived`` and ``smc-linear`` fly the
    same gains with the project's laws and the exact inversion."""
    ix, arm = airframe.inertia_kg_m2[0], airframe.arm_length_m
    if preset.startswith("smc"):  # boundary layer wide enough that sat() stays linear
        gains = load_gains("smc-ga")
        width = 50.0 if preset == "smc-linear" else 2.0
        gains = dataclasses.replace(gains, roll=dataclasses.replace(gains.roll, boundary=width))
        k1, k2 = gains.roll.k1, gains.roll.k2
        if preset == "smc-linear":
            gains = with_derived_laws(gains)
            a1, a0 = k1 + k2 / width, k1 * k2 / width
        else:  # w = k1 phi' + k2 S / width: e'' + (k2 / width - k1) e' / l + k1 k2 e / (width l)
            a1, a0 = (k2 / width - k1) / arm, k1 * k2 / (width * arm)
    elif preset == "pd-ga":
        gains = load_gains(preset)
        a1, a0 = gains.roll.kd / ix, gains.roll.kp / ix
    else:
        gains = load_gains("bsc-ga")
        c1, c2 = gains.roll.c1, gains.roll.c2
        scale = 1.0 if preset == "bsc-derived" else 1.0 / arm
        if preset == "bsc-derived":
            gains = with_derived_laws(gains)
        a1, a0 = scale * (c1 + c2), scale * (1 + c1 * c2)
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
    matrix = pack_gains(gains) * rng.uniform(0.5, 1.5, (n, G_COUNT))
    matrix[:, [G_X_KI, G_Y_KI]] = rng.uniform(0.5, 2.0, (n, 2))
    u, cmd, sp = np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, O_COUNT))
    kind = KIND[gains.controller]
    control_batch(kind, odom, ref, matrix, model, True, True, sp, u, cmd)
    for i in range(n):
        u1, c1, s1 = np.zeros((1, 4)), np.zeros((1, 4)), np.zeros((1, O_COUNT))
        control_batch(kind, odom[i:i + 1], ref[i:i + 1], matrix[i:i + 1], model, True, True, s1, u1,
                      c1)
        assert np.array_equal(u1[0], u[i]) and np.array_equal(c1[0], cmd[i])
        assert np.array_equal(s1[0], sp[i])


def _hold_in_steady_wind(airframe, vehicle_model, ki: float, force_n=(0.3, -0.2, 0.0)):
    """Hover at the step-position target for 30 s in a constant wind force; the log."""
    scenario = dataclasses.replace(load_scenario("step-position"), duration_s=30.0,
                                   wind=WindParams(mean_force_n=force_n))
    gains = load_gains("pd-ga")
    gains = dataclasses.replace(gains, x=dataclasses.replace(gains.x, ki=ki),
                                y=dataclasses.replace(gains.y, ki=ki))
    return simulate(FlightSetup(scenario, gains, airframe, vehicle_model)), gains


def test_a_steady_wind_leaves_the_pd_position_loop_its_closed_form_offset(airframe, vehicle_model):
    """Without integral, at rest kp e = -F / m per axis (eq. 51-52 balancing the wind force F)."""
    log, gains = _hold_in_steady_wind(airframe, vehicle_model, ki=0.0)
    last = log.t_s >= log.t_s[-1] - 2.0
    error = (log.reference[last, None, :2] - log.odometry[last, 0, :2]).mean(axis=0)[0]
    expected = -np.array([0.3, -0.2]) / (airframe.mass_kg * np.array([gains.x.kp, gains.y.kp]))
    assert error == pytest.approx(expected, rel=0.02)


def test_the_position_integral_removes_the_steady_wind_offset(airframe, vehicle_model):
    """PID per axis, s^3 + kd s^2 + kp s + ki stable (kd kp > ki): a constant force leaves no
    offset. With ki = kp / 2 the integral's mode has long decayed in the 30 s hold."""
    log, gains = _hold_in_steady_wind(airframe, vehicle_model, ki=0.5 * load_gains("pd-ga").x.kp)
    last = log.t_s >= log.t_s[-1] - 2.0
    error = np.abs(log.reference[last, None, :2] - log.odometry[last, 0, :2]).max(axis=0)[0]
    pd_offset = 0.2 / (airframe.mass_kg * max(gains.x.kp, gains.y.kp))
    assert error.max() < 0.01 * pd_offset


def test_the_position_integral_is_forward_euler_and_stops_at_the_tilt_limit(vehicle_model):
    gains = load_gains("pd-ga")
    model = pack_model(vehicle_model, gains.options)
    g_vec = pack_gains(gains)
    g_vec[G_X_KI], g_vec[G_Y_KI] = 0.5, 0.25
    state = np.zeros(O_COUNT)
    ref = np.zeros(18)
    ref[R_POS:R_POS + 2] = [0.02, -0.01]  # far inside the tilt limit
    for tick in range(1, 4):
        position_law(np.zeros(12), ref, g_vec, model, state)
        assert state[[O_INT_X, O_INT_Y]] == pytest.approx(
            tick * model[M_OUTER_DT] * np.array([0.02, -0.01]), rel=1e-12)
    before = state[[O_INT_X, O_INT_Y]].copy()
    ref[R_POS:R_POS + 2] = [80.0, -60.0]  # a demand beyond the tilt limit: the integral holds
    position_law(np.zeros(12), ref, g_vec, model, state)
    assert np.array_equal(state[[O_INT_X, O_INT_Y]], before)


def test_the_position_integral_share_never_exceeds_the_tilt_acceleration(vehicle_model):
    gains = load_gains("pd-ga")
    model = pack_model(vehicle_model, gains.options)
    g_vec = pack_gains(gains)
    g_vec[[G_X, G_X + 1, G_Y, G_Y + 1]] = 0.0  # integral only: the demand is ki * integral
    g_vec[G_X_KI] = g_vec[G_Y_KI] = 2.0
    state = np.zeros(O_COUNT)
    ref = np.zeros(18)
    ref[R_POS] = 1.0
    cap = vehicle_model.gravity_m_s2 * math.tan(math.radians(gains.options.tilt_limit_deg))
    for _ in range(20000):
        position_law(np.zeros(12), ref, g_vec, model, state)
    assert 2.0 * state[O_INT_X] == pytest.approx(cap, rel=1e-12)
    assert state[O_INT_Y] == 0.0


def test_leaving_position_control_resets_the_position_integral(vehicle_model):
    gains = load_gains("pd-ga")
    model = pack_model(vehicle_model, gains.options)
    g_vec = pack_gains(gains)[None].copy()
    g_vec[0, G_X_KI] = 1.0
    odom = np.zeros((1, 13))
    odom[0, 6] = 1.0
    ref = np.zeros((1, 18))
    ref[0, R_POS] = 0.05
    state, u, cmd = np.zeros((1, O_COUNT)), np.zeros((1, 4)), np.zeros((1, 4))
    control_batch(KIND["pd"], odom, ref, g_vec, model, True, True, state, u, cmd)
    assert state[0, O_INT_X] > 0.0
    control_batch(KIND["pd"], odom, ref, g_vec, model, True, False, state, u, cmd)
    assert state[0, O_INT_X] == 0.0


@pytest.mark.parametrize("rate_deg_s", [45.0, 90.0])
def test_the_tilt_rate_limit_slews_the_setpoint_to_the_unlimited_one(vehicle_model, rate_deg_s):
    limited = options("pd-ga", tilt_rate_limit_deg_s=rate_deg_s)
    model = pack_model(vehicle_model, limited.options)
    free = pack_model(vehicle_model, options("pd-ga").options)
    g_vec = pack_gains(limited)
    meas, ref = np.zeros(12), np.zeros(18)
    ref[R_POS:R_POS + 2] = [0.3, -0.2]
    target = outer_setpoint(meas, ref, g_vec, free)
    step = math.radians(rate_deg_s) / limited.options.outer_rate_hz
    state = np.zeros(O_COUNT)
    ticks = math.ceil(max(abs(a) for a in target) / step)
    for tick in range(1, ticks + 1):
        previous = state[[O_ROLL_SP, O_PITCH_SP]].copy()
        position_law(meas, ref, g_vec, model, state)
        moved = np.abs(state[[O_ROLL_SP, O_PITCH_SP]] - previous)
        assert moved.max() <= step * (1 + 1e-12)
    assert state[[O_ROLL_SP, O_PITCH_SP]] == pytest.approx(target, rel=1e-12)
    assert ticks > 1  # the limit did act


def _climb_limited(vehicle_model, climb=1.0, descent=0.5, accel=1.0):
    gains = options("pd-esc", climb_rate_max_m_s=climb, descent_rate_max_m_s=descent,
                    vertical_accel_max_m_s2=accel)
    return gains, pack_model(vehicle_model, gains.options)


@pytest.mark.parametrize("height_m, climb, accel", [(2.0, 1.0, 1.0), (0.5, 1.0, 1.0),
                                                    (3.0, 0.7, 2.0)])
def test_a_step_in_altitude_becomes_the_trapezoid_of_the_limits(vehicle_model, height_m, climb,
                                                                 accel):
    """Speed within the limit, acceleration within the limit until the setpoint snaps onto the
    target (a last rate step of at most sqrt(2 a 2 step)), at rest at the target after the
    closed-form time of a trapezoidal (or, when short, triangular) velocity profile."""
    gains, model = _climb_limited(vehicle_model, climb=climb, accel=accel)
    dt = 1.0 / gains.options.inner_rate_hz
    state, z, v = np.zeros(O_COUNT), [], []
    for _ in range(int(8.0 / dt)):
        ref = np.zeros(18)
        ref[R_POS + 2] = -height_m
        limit_climb_rate(ref, 0.0, state, model)
        z.append(ref[R_POS + 2])
        v.append(ref[R_VEL + 2])
    z, v = np.array(z), np.array(v)
    arrived = np.argmax(z == -height_m)
    assert np.all(-v <= climb + 1e-12)
    assert np.all(np.abs(np.diff(v[:arrived])) <= accel * dt + 1e-12)
    assert abs(v[arrived - 1]) <= math.sqrt(4 * accel * climb * dt)  # braking from <= 2 steps
    cruise = min(climb, math.sqrt(height_m * accel))
    expected_s = height_m / cruise + cruise / accel  # trapezoid; triangle when cruise < climb
    assert z[-1] == -height_m and v[-1] == 0.0
    assert arrived * dt == pytest.approx(expected_s, abs=0.1)  # the snap: within a tenth


def test_a_reference_within_the_limits_passes_untouched(vehicle_model):
    gains, model = _climb_limited(vehicle_model)
    dt = 1.0 / gains.options.inner_rate_hz
    state = np.zeros(O_COUNT)
    for k in range(2000):  # the helix's 0.2 m/s climb, from the vehicle's altitude
        ref = np.zeros(18)
        ref[R_POS + 2], ref[R_VEL + 2] = -2.0 - 0.2 * k * dt, -0.2
        before = ref.copy()
        limit_climb_rate(ref, -2.0, state, model)
        assert np.array_equal(ref, before)


def test_the_climb_limit_keeps_the_esc_vehicle_near_a_2_m_step(airframe, vehicle_model):
    """Raw, the 2 m step pumps the ESC vehicle up by metres (it brakes at 0.19 g); followed as
    the trapezoid of 1 m/s and 1 m/s^2 it overshoots by less than a tenth."""
    heights = {}
    for limited in (False, True):
        gains = _climb_limited(vehicle_model)[0] if limited else load_gains("pd-esc")
        log = simulate(FlightSetup(load_scenario("step-altitude-esc"), gains, airframe,
                                   vehicle_model))
        heights[limited] = float(np.max(log.odometry[0, 0, 2] - log.odometry[:, 0, 2]))
    assert heights[False] > 4.0
    assert 2.0 < heights[True] < 2.2


def _speed_limited(vehicle_model, speed=2.0, accel=1.0):
    gains = options("pd-esc", horizontal_speed_max_m_s=speed, horizontal_accel_max_m_s2=accel)
    return gains, pack_model(vehicle_model, gains.options)


@pytest.mark.parametrize("target, speed, accel", [((3.0, 4.0), 2.0, 1.0), ((0.5, 0.5), 2.0, 1.0),
                                                  ((-6.0, 1.0), 1.5, 3.0)])
def test_a_position_step_becomes_a_straight_trapezoid_of_the_limits(vehicle_model, target, speed,
                                                                     accel):
    """From the vehicle's position at the origin: on the straight line to the target, speed and
    acceleration within the limits (the feed-forward acceleration is the change of the
    velocity) until the setpoint snaps onto the target from within one step (speed limit x
    outer period, so from at most sqrt(2 a 2 step)), at rest on the target after the closed-form
    trapezoid (or triangle) time less the braking that the snap skips."""
    gains, model = _speed_limited(vehicle_model, speed, accel)
    dt = 1.0 / gains.options.outer_rate_hz
    state, p, v, a = np.zeros(O_COUNT), [], [], []
    for _ in range(int(12.0 / dt)):
        ref = np.zeros(18)
        ref[R_POS:R_POS + 2] = target
        limit_horizontal_speed(ref, 0.0, 0.0, state, model)
        p.append(ref[R_POS:R_POS + 2].copy())
        v.append(ref[R_VEL:R_VEL + 2].copy())
        a.append(ref[R_ACC:R_ACC + 2].copy())
    p, v, a = np.array(p), np.array(v), np.array(a)
    direction = np.array(target) / np.hypot(*target)
    arrived = int(np.argmax(np.all(p == target, axis=1)))
    assert np.allclose(p[:, 0] * direction[1] - p[:, 1] * direction[0], 0.0, atol=1e-9)  # line
    assert np.all(np.hypot(*v.T) <= speed + 1e-12)
    assert np.all(np.hypot(*a[:arrived].T) <= accel + 1e-9)
    assert np.allclose(np.diff(v[:arrived], axis=0), a[1:arrived] * dt)
    step = speed * dt
    assert np.hypot(*v[arrived - 1]) <= math.sqrt(4 * accel * step)  # braking from <= 2 steps
    distance = float(np.hypot(*target))
    cruise = min(speed, math.sqrt(distance * accel))
    closed_form_s = distance / cruise + cruise / accel
    skipped_s = math.sqrt(2 * step / accel)
    assert closed_form_s - skipped_s - 0.05 <= arrived * dt <= closed_form_s + 0.05
    assert np.array_equal(p[-1], target) and np.all(v[-1] == 0.0)


def test_a_horizontal_reference_within_the_limits_passes_untouched(vehicle_model):
    gains, model = _speed_limited(vehicle_model)
    dt = 1.0 / gains.options.outer_rate_hz
    state = np.zeros(O_COUNT)
    for k in range(1000):  # the helix: 8 m radius at 0.1 rad/s, from the vehicle's position
        t = k * dt
        ref = np.zeros(18)
        ref[R_POS:R_POS + 2] = 8 * math.sin(0.1 * t), 8 * math.cos(0.1 * t)
        ref[R_VEL:R_VEL + 2] = 0.8 * math.cos(0.1 * t), -0.8 * math.sin(0.1 * t)
        before = ref.copy()
        limit_horizontal_speed(ref, 0.0, 8.0, state, model)
        assert np.array_equal(ref, before)


def test_the_limited_setpoint_restarts_where_the_vehicle_is(vehicle_model):
    """Position control off resets it: the next hold starts from the vehicle, not the old
    setpoint (which would fly the vehicle back to it)."""
    gains, model = _speed_limited(vehicle_model)
    kind, g = KIND[gains.controller], pack_gains(gains)[None]
    state, u, cmd = np.zeros((1, O_COUNT)), np.zeros((1, 4)), np.zeros((1, 4))
    odom = np.zeros((1, 13))
    odom[0, 2], odom[0, 6] = -2.0, 1.0  # 2 m up, level (quaternion w = 1)
    ref = np.zeros((1, 18))
    ref[0, R_POS:R_POS + 3] = 5.0, 0.0, -2.0
    control_batch(kind, odom, ref, g, model, True, True, state, u, cmd)
    assert state[0, O_XY_HELD] == 1.0 and 0.0 < state[0, O_X_SP] < 0.05  # left at rest
    control_batch(kind, odom, ref, g, model, True, False, state, u, cmd)
    assert state[0, O_XY_HELD] == 0.0
    odom[0, 0] = 3.0  # the vehicle was flown elsewhere meanwhile
    control_batch(kind, odom, ref, g, model, True, True, state, u, cmd)
    assert state[0, O_X_SP] == pytest.approx(3.0, abs=0.05)


def test_the_speed_limit_takes_the_overshoot_out_of_a_position_step(airframe, vehicle_model):
    """The 0.5 m position step of the study's PD base: raw, the PID loop lags the jump and winds
    its integral up (most of the step past the target); followed at 3 m/s and 1 m/s^2, less
    than half of that."""
    base = load_gains("bench/vehicle-base/pd.yaml")
    overshoot = {}
    for limited in (False, True):
        gains = base if limited else options("bench/vehicle-base/pd.yaml",
                                             horizontal_speed_max_m_s=0.0,
                                             horizontal_accel_max_m_s2=0.0)
        log = simulate(FlightSetup(load_scenario("step-position-esc"), gains, airframe,
                                   vehicle_model))
        x = log.odometry[:, 0, 0]
        overshoot[limited] = float(np.max(x) - 0.5) / 0.5
    assert overshoot[False] > 0.6
    assert overshoot[True] < 0.35
