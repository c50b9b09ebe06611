"""Tests of the plant (rigid body, RK4 integrator, motors/ESC, wind, batch axis).

Every expected value comes from an independent reference: a closed-form solution, a
conservation law, a statistical property of the wind process, or scipy's DOP853 applied to a
right-hand side written here from the Newton-Euler equations with numpy. The compiled plant is
never compared with itself, except in the batch test, whose point is exactly that the batch
axis does not change the arithmetic.

Airframe constants are read from the ``Airframe`` dataclass (the YAML file), not from the packed
parameter vector the kernels use, and unit conversions (rpm -> rad/s) are redone here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from plant.airframe import load_airframe, pack
from plant.integrator import step_batch
from plant.motors import esc_pwm, motor_speed, trim_integral
from plant.replay import replay_arrays
from plant.state import initial_state
from plant.vehicle import Plant
from plant.wind import Wind, WindParams

AF = load_airframe()
RATE_HZ = 1000.0
DT = 1.0 / RATE_HZ
G = AF.gravity_m_s2
J = np.array(AF.inertia_kg_m2)
HOVER = AF.hover_speed_rad_s
# Motor lag dOmega/dt = -a Omega + K PWM, with K converted here from rpm/(PWM s) to rad/(PWM s^2).
K = AF.motor.gain_rpm_per_pwm_s * 2.0 * math.pi / 60.0
A = AF.motor.pole_rad_s
PWM_MIN, PWM_MAX = AF.motor.pwm_min, AF.motor.pwm_max
SPEED_MAX = K * PWM_MAX / A  # steady rotor speed at full PWM: command 1.0


# ---------------------------------------------------------------------------
# Independent references
# ---------------------------------------------------------------------------


def rotation(q: np.ndarray) -> np.ndarray:
    """R(q) body FRD -> earth NED of the unit quaternion (w, x, y, z), Hamilton convention."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
    ])


def euler_zyx_to_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, av = a[0], a[1:]
    bw, bv = b[0], b[1:]
    return np.concatenate(([aw * bw - av @ bv], aw * bv + bw * av + np.cross(av, bv)))


def newton_euler_rhs(_t: float, y: np.ndarray, omega_rotor: np.ndarray) -> np.ndarray:
    """Full nonlinear quadrotor, paper eq. (6)-(8) rotor inputs, written from the equations.

    p' = v;  v' = g e3 - (U1/m) R(q) e3;  q' = 1/2 q (x) (0, w);
    J w' = tau - w x J w + Jr Omega_r (-q, p, 0).
    """
    v, q, w = y[3:6], y[6:10], y[10:13]
    s = omega_rotor ** 2
    ct, cd, arm = AF.thrust_coeff_n_s2, AF.drag_coeff_nm_s2, AF.arm_length_m
    u1 = ct * s.sum()
    tau = np.array([arm * ct * (s[3] - s[1]), arm * ct * (s[0] - s[2]),
                    cd * (s[0] - s[1] + s[2] - s[3])])
    omega_r = -omega_rotor[0] + omega_rotor[1] - omega_rotor[2] + omega_rotor[3]
    e3 = np.array([0.0, 0.0, 1.0])
    dv = G * e3 - (u1 / AF.mass_kg) * (rotation(q) @ e3)
    dq = 0.5 * quat_mul(q, np.concatenate(([0.0], w)))
    gyro = AF.rotor_inertia_kg_m2 * omega_r * np.array([-w[1], w[0], 0.0])
    dw = (tau - np.cross(w, J * w) + gyro) / J
    return np.concatenate((v, dv, dq, dw))


def run_plant(actuator: str, state: np.ndarray, command, n_steps: int, every: int = 1):
    """States after each block of ``every`` steps (row 0: the initial state)."""
    plant = Plant(AF, RATE_HZ, actuator=actuator, state=state)
    out = [plant.state[0].copy()]
    for _ in range(n_steps // every):
        plant.step(command, every)
        out.append(plant.state[0].copy())
    return np.array(out)


# ---------------------------------------------------------------------------
# 1. Hover trim
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("actuator", ["ideal", "esc"])
def test_hover_at_trim_speed_stays_put(actuator: str) -> None:
    # Trim from the airframe: 4 CT Omega^2 = m g. ESC: the integrator starts at the value whose
    # ki-share is the steady PWM Omega a / K, so with zero error nothing moves.
    assert 4.0 * AF.thrust_coeff_n_s2 * HOVER ** 2 == pytest.approx(AF.mass_kg * G, rel=1e-14)
    assert AF.esc.ki_pwm_per_rad * trim_integral(HOVER, AF) == pytest.approx(HOVER * A / K, rel=1e-14)
    x0 = initial_state(position_ned_m=(1.0, -2.0, -10.0), rotor_speed_rad_s=HOVER,
                       esc_integral=trim_integral(HOVER, AF))
    traj = run_plant(actuator, x0, np.full(4, HOVER / SPEED_MAX), 10_000, every=100)
    drift = np.linalg.norm(traj[:, 0:3] - x0[0:3], axis=1).max()
    assert drift < 1e-9
    assert np.abs(traj[:, 10:13]).max() < 1e-12                 # no rotation
    assert np.abs(traj[:, 13:17] - HOVER).max() < 1e-9 * HOVER  # rotors stay on trim


# ---------------------------------------------------------------------------
# 2. RK4 plant vs DOP853 on an aggressive open-loop replay (ideal actuator)
# ---------------------------------------------------------------------------


def aggressive_sequence(seed: int = 20240611, duration_s: float = 3.0, hold_s: float = 0.01):
    """Rotor speeds around hover (+-15 %), new values every 10 ms, with persistent roll, pitch
    and yaw differentials (a slow sinusoidal bias per axis) so the vehicle tumbles."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / hold_s))
    t = np.arange(n + 1) * hold_s
    tk = t[:, None]
    base = rng.uniform(-0.06, 0.06, (n + 1, 4))
    roll = 0.05 * np.sin(2 * math.pi * 0.7 * tk)    # rotor 4 vs 2
    pitch = 0.05 * np.cos(2 * math.pi * 0.5 * tk)   # rotor 1 vs 3
    yaw = 0.04 * np.ones_like(tk)                   # rotors 1,3 vs 2,4
    frac = base + np.hstack([pitch + yaw, -roll - yaw, -pitch + yaw, roll - yaw])
    assert np.abs(frac).max() <= 0.15 + 1e-12
    return t, HOVER * (1.0 + frac)


def test_rk4_plant_matches_dop853_on_aggressive_replay() -> None:
    t, w = aggressive_sequence()
    out = replay_arrays(t, w, "w", AF, RATE_HZ)

    y = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0], dtype=float)
    ref = [y]
    for i in range(len(t) - 1):  # zero-order hold: w[i] acts on [t_i, t_i+1)
        sol = solve_ivp(newton_euler_rhs, (t[i], t[i + 1]), y, method="DOP853",
                        rtol=1e-10, atol=1e-12, args=(w[i],))
        assert sol.success
        y = sol.y[:, -1]
        ref.append(y)
    ref = np.array(ref)

    # The trajectory really is aggressive: fast rotation, tumbling, metres of travel.
    rates = np.linalg.norm(ref[:, 10:13], axis=1)
    assert rates.max() > 2.0, rates.max()
    assert np.linalg.norm(ref[:, 0:3], axis=1).max() > 1.0
    tilt = np.degrees(np.arccos(np.clip([rotation(q)[2, 2] for q in ref[:, 6:10]], -1, 1)))
    assert tilt.max() > 45.0

    np.testing.assert_array_equal(out[:, 0], t)
    pos_err = np.linalg.norm(out[:, 1:4] - ref[:, 0:3], axis=1)
    assert pos_err.max() < 1e-6, pos_err.max()
    vel_err = np.linalg.norm(out[:, 4:7] - ref[:, 3:6], axis=1)
    assert vel_err.max() < 1e-6, vel_err.max()
    rate_err = np.linalg.norm(out[:, 10:13] - ref[:, 10:13], axis=1)
    assert rate_err.max() < 1e-6, rate_err.max()
    att_err = max(np.abs(euler_zyx_to_rotation(*o[7:10]) - rotation(q)).max()
                  for o, q in zip(out, ref[:, 6:10]))
    assert att_err < 1e-6, att_err


# ---------------------------------------------------------------------------
# 3. Torque-free spin: conservation laws and free fall
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("rates", [(3.0, -2.0, 5.0), (0.5, 4.0, -0.2)])
def test_torque_free_spin_conserves_energy_and_momentum(rates) -> None:
    # Rotors at 0 rad/s: no thrust, no rotor torque, no gyroscopic term. Rotation is then the
    # free asymmetric top (energy and earth-frame angular momentum are invariants) and the
    # translation is free fall, exact in closed form.
    x0 = initial_state()
    x0[10:13] = rates
    traj = run_plant("ideal", x0, np.zeros(4), 5000, every=10)
    t = np.arange(len(traj)) * 10 * DT
    w = traj[:, 10:13]
    energy = 0.5 * np.sum(J * w * w, axis=1)
    momentum = np.array([rotation(q) @ (J * wi) for q, wi in zip(traj[:, 6:10], w)])
    assert np.abs(energy / energy[0] - 1.0).max() < 1e-8
    dev = np.linalg.norm(momentum - momentum[0], axis=1) / np.linalg.norm(momentum[0])
    assert dev.max() < 1e-8
    assert np.abs(w - w[0]).max() > 0.1  # the body rates really evolve (not a trivial spin)

    np.testing.assert_allclose(traj[:, 3:5], 0.0, atol=0.0)
    np.testing.assert_allclose(traj[:, 5], G * t, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(traj[:, 2], 0.5 * G * t ** 2, rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------
# 4. Motor lag vs the first-order closed form
# ---------------------------------------------------------------------------


def lag_solution(t, omega0: float, pwm: float) -> np.ndarray:
    """Omega(t) of dOmega/dt = -a Omega + K PWM with constant PWM."""
    steady = K * pwm / A
    return steady + (omega0 - steady) * np.exp(-A * np.asarray(t))


@pytest.mark.parametrize(("omega0", "pwm", "h"),
                         [(HOVER, PWM_MAX, 1e-3), (0.0, PWM_MAX, 2.5e-4), (700.0, PWM_MIN, 1e-3)],
                         ids=["hover-to-max", "rest-to-max-4kHz", "fast-to-min"])
def test_motor_speed_matches_closed_form(omega0: float, pwm: float, h: float) -> None:
    p = pack(AF)
    n = int(round(2.0 / h))
    speed, got = omega0, [omega0]
    for _ in range(n):
        speed = motor_speed(speed, pwm, p, h)
        got.append(speed)
    expected = lag_solution(np.arange(n + 1) * h, omega0, pwm)
    np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_esc_saturated_step_follows_motor_lag() -> None:
    # Hover -> command 1.0: setpoint = speed_max. While kp e + ki I > pwm_max the PWM is clipped
    # at pwm_max (and the integrator frozen): the rotor follows the open lag with
    # Omega_ss = K pwm_max / a. That holds while the error exceeds (pwm_max - ki I_trim) / kp.
    x0 = initial_state(rotor_speed_rad_s=HOVER, esc_integral=trim_integral(HOVER, AF))
    traj = run_plant("esc", x0, np.ones(4), 2000)
    t = np.arange(len(traj)) * DT
    expected = lag_solution(t, HOVER, PWM_MAX)
    margin = (PWM_MAX - AF.esc.ki_pwm_per_rad * x0[17]) / AF.esc.kp_pwm_s_per_rad
    saturated = SPEED_MAX - expected > margin + 1.0
    assert saturated.sum() > 500
    for i in range(4):
        np.testing.assert_allclose(traj[saturated, 13 + i], expected[saturated], rtol=1e-9)
    assert np.all(traj[saturated, 17:21] == x0[17:21])  # anti-windup froze the integrators
    assert traj[-1, 13] > 0.99 * SPEED_MAX


# ---------------------------------------------------------------------------
# 5. ESC speed loop, small step
# ---------------------------------------------------------------------------
#
# What the parameters promise: the ESC is PWM = kp e + ki int(e) and the airframe file sets
# ki = a kp, so the PI zero cancels the motor pole a. The loop gain is then K kp / s and the
# unsaturated closed loop is exactly first order with time constant tau = 1 / (K kp) = 20 ms:
#     e(t) / Delta = e^{-t / tau}   for a step Delta from trim,
# within 5 % of the target after 3 tau. Only the ZOH sampling of the PI at 1 kHz differs.

TAU_PROMISED = 1.0 / (K * AF.esc.kp_pwm_s_per_rad)


def small_step(delta: float, seconds: float = 0.5):
    x0 = initial_state(rotor_speed_rad_s=HOVER, esc_integral=trim_integral(HOVER, AF))
    traj = run_plant("esc", x0, np.full(4, (HOVER + delta) / SPEED_MAX), int(seconds * RATE_HZ))
    t = np.arange(len(traj)) * DT
    error = (HOVER + delta - traj[:, 13]) / delta  # normalized error, 1 at t = 0
    return t, error, traj


def test_esc_parameters_promise_20ms() -> None:
    assert AF.esc.ki_pwm_per_rad == pytest.approx(A * AF.esc.kp_pwm_s_per_rad, rel=1e-5)
    assert TAU_PROMISED == pytest.approx(0.020, rel=1e-4)


@pytest.mark.parametrize("delta", [5.0, 10.0, -2.0])  # -5 would hit pwm_min
def test_esc_small_step_response(delta: float) -> None:
    t, error, traj = small_step(delta)
    # Unsaturated throughout (the linear analysis applies).
    first_pwm = HOVER * A / K + AF.esc.kp_pwm_s_per_rad * delta
    pwm0, _ = esc_pwm((HOVER + delta) / SPEED_MAX, HOVER, trim_integral(HOVER, AF), pack(AF), DT)
    assert pwm0 == pytest.approx(first_pwm, rel=1e-9)
    assert PWM_MIN < first_pwm < PWM_MAX
    # Within 5 % of the step at 3 tau.
    i3 = int(round(3 * TAU_PROMISED / DT))
    assert abs(error[i3]) < 0.05, error[i3]
    # The first-order response the parameters promise, to within the ZOH sampling (2 %).
    assert np.abs(error - np.exp(-t / TAU_PROMISED)).max() < 0.02
    # All four ESCs identical, integrators moving (not saturated / frozen).
    np.testing.assert_array_equal(traj[:, 13:17], traj[:, 13:14].repeat(4, axis=1))
    assert np.abs(traj[-1, 17:21]).max() > 0.0


# ---------------------------------------------------------------------------
# 6. PWM range and ESC off
# ---------------------------------------------------------------------------


def test_pwm_stays_in_range_while_esc_runs() -> None:
    p = pack(AF)
    rng = np.random.default_rng(7)
    hold = 200  # steps per command
    commands = 1.0 - rng.random(100)  # (0, 1]
    commands[::17] = 1.0
    commands[5::23] = 1e-6
    speed, integral, pwms = 0.0, 0.0, []
    for c in commands:
        for _ in range(hold):
            pwm, integral = esc_pwm(c, speed, integral, p, DT)
            pwms.append(pwm)
            speed = motor_speed(speed, pwm, p, DT)
    pwms = np.array(pwms)
    assert pwms.min() >= PWM_MIN and pwms.max() <= PWM_MAX
    assert pwms.min() == PWM_MIN and pwms.max() == PWM_MAX  # both limits were exercised
    assert np.mean((pwms > PWM_MIN) & (pwms < PWM_MAX)) > 0.2  # and the linear range too


@pytest.mark.parametrize("command", [0.0, -0.5])
def test_esc_off_coasts_down_with_motor_pole(command: float) -> None:
    p = pack(AF)
    assert esc_pwm(command, HOVER, 3.0, p, DT) == (0.0, 0.0)
    x0 = initial_state(rotor_speed_rad_s=HOVER)
    x0[17:21] = 0.7
    traj = run_plant("esc", x0, np.full(4, command), 1500)
    t = np.arange(len(traj)) * DT
    for i in range(4):
        np.testing.assert_allclose(traj[:, 13 + i], HOVER * np.exp(-A * t), rtol=1e-9)
    np.testing.assert_array_equal(traj[1:, 17:21], 0.0)


# ---------------------------------------------------------------------------
# 7. Wind
# ---------------------------------------------------------------------------

GUSTY = WindParams(mean_force_n=(0.3, -0.2, 0.1), mean_moment_nm=(0.01, 0.0, -0.02),
                   gust_force_std_n=0.5, gust_moment_std_nm=0.02, correlation_time_s=0.05)


def test_wind_seed_reproducible_and_distinct() -> None:
    a = Wind(GUSTY, 0.001, seed=1).next(2000)
    b = Wind(GUSTY, 0.001, seed=1).next(2000)
    c = Wind(GUSTY, 0.001, seed=2).next(2000)
    np.testing.assert_array_equal(a, b)
    assert np.mean(a != c) == 1.0  # every sample differs
    assert np.abs(a - c).mean() > 0.01
    assert a.shape == (2000, 6)


def test_wind_chunks_equal_one_request() -> None:
    whole = Wind(GUSTY, 0.001, seed=3).next(1000)
    w = Wind(GUSTY, 0.001, seed=3)
    parts = np.vstack([w.next(n) for n in (1, 7, 100, 392, 500)])
    np.testing.assert_allclose(parts, whole, rtol=0.0, atol=1e-15)


def test_wind_calm_is_zero() -> None:
    np.testing.assert_array_equal(Wind(WindParams(), 0.001, seed=0).next(10), 0.0)


def test_wind_statistics() -> None:
    h, n = 0.01, 200_000
    samples = Wind(GUSTY, h, seed=11).next(n)
    mean = np.array(GUSTY.mean_force_n + GUSTY.mean_moment_nm)
    sigma = np.array([GUSTY.gust_force_std_n] * 3 + [GUSTY.gust_moment_std_nm] * 3)
    rho = math.exp(-h / GUSTY.correlation_time_s)
    g = samples - mean
    # Sampling spread of the estimators for an AR(1) sequence; allow 5 standard deviations.
    sd_mean = sigma * math.sqrt((1 + rho) / ((1 - rho) * n))
    sd_std = math.sqrt((1 + rho ** 2) / (2 * n * (1 - rho ** 2)))
    sd_rho = math.sqrt((1 - rho ** 2) / n)
    assert np.all(np.abs(g.mean(axis=0)) < 5 * sd_mean)
    assert np.all(np.abs(g.std(axis=0) / sigma - 1.0) < 5 * sd_std)
    lag1 = np.sum(g[1:] * g[:-1], axis=0) / np.sum(g * g, axis=0)
    assert np.all(np.abs(lag1 - rho) < 5 * sd_rho), (lag1, rho)


# ---------------------------------------------------------------------------
# 8. Batch axis
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("ideal", [False, True])
def test_step_batch_equals_separate_runs(ideal: bool) -> None:
    rng = np.random.default_rng(5)
    n = 5
    x = initial_state(rotor_speed_rad_s=HOVER, n_vehicles=n)
    x[:, 0:3] = rng.normal(0.0, 3.0, (n, 3))
    x[:, 10:13] = rng.normal(0.0, 0.5, (n, 3))
    command = HOVER / SPEED_MAX * (1.0 + rng.uniform(-0.2, 0.2, (n, 4)))
    wind = Wind(GUSTY, DT, seed=9).next(400)
    p = pack(AF)

    batch = x.copy()
    step_batch(batch, command, wind, p, DT, ideal)
    for k in range(n):
        single = x[k:k + 1].copy()
        step_batch(single, command[k:k + 1].copy(), wind, p, DT, ideal)
        np.testing.assert_array_equal(batch[k], single[0])
    assert np.unique(batch[:, 10]).size == n  # the vehicles really differ


def test_linear_drag_gives_the_closed_form_fall() -> None:
    """Free fall with F = -c v: v(t) = (m g / c)(1 - exp(-c t / m)), rotors stopped."""
    import dataclasses
    c = 0.4
    af = dataclasses.replace(AF, linear_drag_n_s_m=c)
    plant = Plant(af, RATE_HZ, actuator="ideal", state=initial_state())
    plant.step(np.zeros(4), 3000)
    t = plant.time_s
    terminal = af.mass_kg * G / c
    v_expected = terminal * (1.0 - np.exp(-c * t / af.mass_kg))
    z_expected = terminal * (t - af.mass_kg / c * (1.0 - np.exp(-c * t / af.mass_kg)))
    assert plant.state[0, 5] == pytest.approx(v_expected, rel=1e-10)
    assert plant.state[0, 2] == pytest.approx(z_expected, rel=1e-10)
