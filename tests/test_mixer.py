"""The mixers of ``autopilot.control.mixer`` against eq. (8) written out here, the airframe's
limits, the plant's ESC and a closed-loop ESC flight.

Expected numbers come from the forward map of eq. (6)-(8) (``forward_eq8``, ``eq8_matrix``), the
airframe's rotor-speed range and closed forms derived in the test docstrings, never from the
mixer itself.
"""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import linprog

from autopilot.control.gains import load_gains, preset_names
from autopilot.control.layout import M_TX_MAX, M_TY_MAX, M_TZ_MAX, M_U1_MAX, M_U1_MIN, pack_model
from autopilot.control.mixer import mix, mix_airmode, saturate
from autopilot.control.options import Options
from autopilot.control.outer import PositionLoop
from autopilot.control.pd import PdLoop
from plant.airframe import pack
from plant.motors import esc_pwm, motor_speed, trim_integral
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario

MIXERS = ("priority", "airmode")


def eq8_matrix(af) -> np.ndarray:
    """The matrix M of eq. (8), U = M (Omega_i^2): rows U1, tau_phi, tau_theta, tau_psi;
    columns the rotors front, right, back, left."""
    ct, cd, l = af.thrust_coeff_n_s2, af.drag_coeff_nm_s2, af.arm_length_m
    return np.array([[ct, ct, ct, ct], [0, -l * ct, 0, l * ct], [l * ct, 0, -l * ct, 0],
                     [cd, -cd, cd, -cd]])


def forward_eq8(speed: np.ndarray, af) -> np.ndarray:
    """U1 and the body torques of eq. (6)-(8) for rotor speeds (rad/s), Omega |Omega| as the plant."""
    return eq8_matrix(af) @ (speed * np.abs(speed))


def model_for(vehicle_model, mixer: str, saturation: str = "airframe") -> np.ndarray:
    return pack_model(vehicle_model, Options(saturation=saturation, mixer=mixer))


def speeds(af, u: np.ndarray, model: np.ndarray) -> np.ndarray:
    """Rotor speeds (rad/s) the mixer commands for U (saturated first, as ``control_batch``)."""
    u = np.array(u, dtype=float)
    command = np.empty(4)
    saturate(u, model)
    mix(u, model, command)
    return command * af.motor.speed_max_rad_s


# --- exact inverse inside the limits ------------------------------------------------------------

def yaw_free_squares_fit(truth: np.ndarray, af) -> bool:
    """Whether the squares without their yaw share, Omega_i^2 - dy/4 (1, -1, 1, -1), also lie in
    the range: the domain where the priority mixer (roll/pitch and collective fitted before yaw)
    is exact."""
    s = truth ** 2
    y = 0.25 * (s[0] - s[1] + s[2] - s[3]) * np.array([1.0, -1.0, 1.0, -1.0])
    lo2, hi2 = af.motor.speed_min_rad_s ** 2, af.motor.speed_max_rad_s ** 2
    return bool(np.all((s - y >= lo2) & (s - y <= hi2)))


@pytest.mark.parametrize("mixer", MIXERS)
def test_the_mixer_inverts_eq8_exactly_inside_the_limits(airframe, vehicle_model, mixer):
    """Rotor speeds drawn inside [Omega_min, Omega_max], mapped forward by eq. (8), come back:
    for air mode everywhere, for priority where the yaw-free squares fit too."""
    model = model_for(vehicle_model, mixer)
    lo, hi = airframe.motor.speed_min_rad_s, airframe.motor.speed_max_rad_s
    rng = np.random.default_rng(11)
    tested = 0
    for _ in range(2000):
        truth = rng.uniform(lo * (1 + 1e-9), hi * (1 - 1e-9), 4)
        if mixer == "priority" and not yaw_free_squares_fit(truth, airframe):
            continue
        u = forward_eq8(truth, airframe)
        inside = u.copy()
        saturate(inside, model)
        assert np.array_equal(inside, u)  # the limits of eq. (17)-(18) hold it already
        np.testing.assert_allclose(speeds(airframe, u, model), truth, rtol=1e-9)
        tested += 1
    assert tested > 1000


@pytest.mark.parametrize("mixer", MIXERS)
def test_the_mixer_option_leaves_thrust_saturation_unclipped(airframe, vehicle_model, mixer):
    """With thrust saturation any speeds, reversed ones too, come back (nothing is clipped)."""
    model = model_for(vehicle_model, mixer, "thrust")
    rng = np.random.default_rng(14)
    for _ in range(500):
        truth = rng.uniform(-2000.0, 2000.0, 4)
        command = np.empty(4)
        mix(forward_eq8(truth, airframe), model, command)
        np.testing.assert_allclose(command * airframe.motor.speed_max_rad_s, truth, rtol=1e-8)


def test_both_mixers_agree_where_the_priority_mixer_is_exact(airframe, vehicle_model):
    rng = np.random.default_rng(12)
    lo, hi = airframe.motor.speed_min_rad_s, airframe.motor.speed_max_rad_s
    for _ in range(500):
        truth = rng.uniform(lo * 1.001, hi * 0.999, 4)
        if yaw_free_squares_fit(truth, airframe):
            u = forward_eq8(truth, airframe)
            got = [speeds(airframe, u, model_for(vehicle_model, m)) for m in MIXERS]
            np.testing.assert_allclose(got[0], got[1], rtol=1e-12)


# --- range and finiteness --------------------------------------------------------------------

HOSTILE = [np.array(v, dtype=float) for v in (
    [np.nan, 0, 0, 0], [0, np.nan, np.nan, np.nan], [np.inf, -np.inf, np.inf, -np.inf],
    [-np.inf, np.inf, -np.inf, np.inf], [1e300, -1e300, 1e300, -1e300], [-1e300, 1e300, 1e300, 1e300],
    [1.7e308, 1.7e308, -1.7e308, 1.7e308], [0, 0, 0, 0], [-0.0, 5e-324, -5e-324, 0],
    [9.87, 1e300, np.nan, -np.inf], [np.nan, 1e-300, 1e300, 0.0])]


@pytest.mark.parametrize("mixer", MIXERS)
def test_commands_stay_in_the_rotor_range_and_finite(airframe, vehicle_model, mixer):
    model = model_for(vehicle_model, mixer)
    lo = airframe.motor.speed_min_rad_s / airframe.motor.speed_max_rad_s
    rng = np.random.default_rng(13)
    cases = [rng.normal(0, 1, 4) * [50, 10, 10, 2] for _ in range(1000)]
    cases += [rng.normal(0, 1, 4) * 10.0 ** rng.uniform(-3, 300) for _ in range(300)]
    for u in cases + HOSTILE:
        command = np.empty(4)
        v = u.copy()
        saturate(v, model)
        mix(v, model, command)
        assert np.isfinite(command).all(), u
        assert (command >= lo * (1 - 1e-12)).all() and (command <= 1.0 + 1e-12).all(), u
        if mixer == "airmode":  # bounds its inputs itself: the same without saturate
            alone = np.empty(4)
            mix_airmode(u.copy(), model, alone)
            assert np.array_equal(alone, command), u


# --- what gives way ---------------------------------------------------------------------------

@pytest.mark.parametrize("tau_phi, tau_theta", [(0.0, 1.0), (0.0, -0.5), (0.6, 1.0), (-2.0, 0.3),
                                                (0.25, -0.25)])
def test_airmode_keeps_roll_and_pitch_and_raises_the_collective(airframe, vehicle_model,
                                                                tau_phi, tau_theta):
    """At hover thrust with a roll/pitch demand beyond the floor: the low rotor sits at
    Omega_min and its partner takes the whole difference, so the squares are Omega_min^2 + (0,
    (d - dr)/2, ..., d) with d = max(|dr|, |dp|) and U1 = 4 C_T Omega_min^2 + 2 max|tau| / l."""
    model = model_for(vehicle_model, "airmode")
    lo = airframe.motor.speed_min_rad_s
    hover = airframe.hover_thrust_n
    got = speeds(airframe, [hover, tau_phi, tau_theta, 0.0], model)
    realised = forward_eq8(got, airframe)
    np.testing.assert_allclose(realised[1:3], [tau_phi, tau_theta], rtol=1e-9, atol=1e-12)
    thrust_min = 4 * airframe.thrust_coeff_n_s2 * lo ** 2
    raised = thrust_min + 2 * max(abs(tau_phi), abs(tau_theta)) / airframe.arm_length_m
    assert realised[0] == pytest.approx(raised, rel=1e-9) and raised > hover
    assert got.min() == pytest.approx(lo, rel=1e-12)
    assert abs(realised[3]) < 1e-12  # no yaw demanded, none made


@pytest.mark.parametrize("tau_theta", [0.5, 1.0, 2.0])
def test_priority_keeps_thrust_and_shrinks_pitch_to_its_floor_cap(airframe, vehicle_model, tau_theta):
    """The old mixer at hover: thrust held, pitch capped at 2 l C_T (U1 / (4 C_T) - Omega_min^2)
    = l (U1 / 2 - 2 C_T Omega_min^2), 0.206 N m for the ST-450 (the cause of the ESC divergence)."""
    model = model_for(vehicle_model, "priority")
    hover = airframe.hover_thrust_n
    realised = forward_eq8(speeds(airframe, [hover, 0.0, tau_theta, 0.0], model), airframe)
    cap = airframe.arm_length_m * (hover / 2 - 2 * airframe.thrust_coeff_n_s2
                                   * airframe.motor.speed_min_rad_s ** 2)
    assert cap == pytest.approx(0.2058, abs=1e-4)
    assert realised[0] == pytest.approx(hover, rel=1e-12)
    assert realised[2] == pytest.approx(cap, rel=1e-9)


@pytest.mark.parametrize("mixer", MIXERS)
@pytest.mark.parametrize("tau_phi, tau_theta", [(0.8, 0.0), (-0.4, 1.1), (2.5, -2.5)])
def test_both_mixers_lower_the_collective_at_the_top(airframe, vehicle_model, mixer,
                                                     tau_phi, tau_theta):
    """At full thrust the high rotor sits at Omega_max: U1 = 4 C_T Omega_max^2 - 2 max|tau| / l."""
    model = model_for(vehicle_model, mixer)
    hi = airframe.motor.speed_max_rad_s
    thrust_max = 4 * airframe.thrust_coeff_n_s2 * hi ** 2
    got = speeds(airframe, [thrust_max, tau_phi, tau_theta, 0.0], model)
    realised = forward_eq8(got, airframe)
    np.testing.assert_allclose(realised[1:3], [tau_phi, tau_theta], rtol=1e-9)
    lowered = thrust_max - 2 * max(abs(tau_phi), abs(tau_theta)) / airframe.arm_length_m
    assert realised[0] == pytest.approx(lowered, rel=1e-9)
    assert got.max() == pytest.approx(hi, rel=1e-12)


def largest_yaw(af, u1: float, tau_phi: float, tau_theta: float, sign: float) -> float:
    """The most yaw torque (N m) of the sign ``sign`` that leaves U1, tau_phi, tau_theta unchanged
    with every rotor in range: along the yaw direction (1, -1, 1, -1) of the squares from eq. (8)
    solved with zero yaw, until the first rotor meets Omega_min^2 or Omega_max^2."""
    lo2, hi2 = af.motor.speed_min_rad_s ** 2, af.motor.speed_max_rad_s ** 2
    s0 = np.linalg.solve(eq8_matrix(af), [u1, tau_phi, tau_theta, 0.0])
    d = sign * np.array([1.0, -1.0, 1.0, -1.0])
    t = min((hi2 - s) / di if di > 0 else (lo2 - s) / di for s, di in zip(s0, d))
    return sign * 4 * af.drag_coeff_nm_s2 * t


@pytest.mark.parametrize("mixer", MIXERS)
@pytest.mark.parametrize("u", [(9.869, 0.05, -0.15, 0.05), (9.869, 0.0, 0.0, -1.0),
                               (20.0, -0.3, 0.2, 0.3), (50.0, 0.1, 0.1, -0.2)])
def test_yaw_is_given_up_first(airframe, vehicle_model, mixer, u):
    """Thrust, roll and pitch exactly as demanded (inside the range at these thrusts); yaw the
    demand or the most the rotors give around them, whichever is smaller: the yaw demand never
    moves the collective."""
    model = model_for(vehicle_model, mixer)
    realised = forward_eq8(speeds(airframe, u, model), airframe)
    np.testing.assert_allclose(realised[:3], u[:3], rtol=1e-9)
    most = largest_yaw(airframe, *u[:3], np.sign(u[3]))
    assert abs(most) < abs(u[3])  # the demand really is beyond the rotors
    assert realised[3] == pytest.approx(most, rel=1e-9)


def lexicographic_reference(af, u: np.ndarray) -> tuple[float, float]:
    """(thrust, yaw torque) of the lexicographic optimum, by linear programming on the squares
    x = Omega_i^2 / Omega_max^2 in [Omega_min^2 / Omega_max^2, 1]: roll and pitch exact; then
    |U1(x) - U1| smallest with the yaw between 0 and its demand; then, at that thrust, the yaw
    nearest its demand. ``u`` must be inside eq. (17)-(18) (``saturate``d)."""
    hi2 = af.motor.speed_max_rad_s ** 2
    m = eq8_matrix(af) * hi2
    bounds = [((af.motor.speed_min_rad_s / af.motor.speed_max_rad_s) ** 2, 1.0)] * 4 + [(0, None)]
    sign = 1.0 if u[3] >= 0 else -1.0
    a_eq = np.hstack([m[1:3], np.zeros((2, 1))])
    # rows: U1(x) - e <= U1, -U1(x) - e <= -U1, -sign yaw(x) <= 0, sign yaw(x) <= |yaw demand|
    a_ub = np.array([[*m[0], -1.0], [*-m[0], -1.0], [*(-sign * m[3]), 0.0], [*(sign * m[3]), 0.0]])
    b_ub = np.array([u[0], -u[0], 0.0, abs(u[3])])
    first = linprog([0, 0, 0, 0, 1.0], a_ub, b_ub, a_eq, u[1:3], bounds, method="highs")
    assert first.status == 0, first.message
    error = first.x[4]
    bounds[4] = (0.0, error + 1e-9)
    second = linprog([*(-sign * m[3]), 0.0], a_ub, b_ub, a_eq, u[1:3], bounds, method="highs")
    assert second.status == 0, second.message
    return float(m[0] @ second.x[:4]), float(m[3] @ second.x[:4])


def test_airmode_is_the_lexicographic_optimum(airframe, vehicle_model):
    """Random demands, most beyond the rotors: roll/pitch exact, thrust as near U1 as any rotor
    speeds allow, then yaw as near its demand as that thrust allows (a linear program says)."""
    model = model_for(vehicle_model, "airmode")
    limits = np.array([model[M_U1_MAX], model[M_TX_MAX], model[M_TY_MAX], model[M_TZ_MAX]])
    rng = np.random.default_rng(15)
    saturating = 0
    for _ in range(300):
        u = np.array([rng.uniform(model[M_U1_MIN], model[M_U1_MAX]),
                      *rng.uniform(-1.2, 1.2, 3) * limits[1:]])
        saturate(u, model)
        realised = forward_eq8(speeds(airframe, u, model), airframe)
        thrust, yaw = lexicographic_reference(airframe, u)
        np.testing.assert_allclose(realised[1:3], u[1:3], rtol=1e-9, atol=1e-12)
        assert realised[0] == pytest.approx(thrust, abs=1e-5)
        assert realised[3] == pytest.approx(yaw, abs=1e-6)
        saturating += not np.allclose(realised, u, rtol=1e-9, atol=1e-12)
    assert saturating > 150


# --- options ----------------------------------------------------------------------------------

def test_the_mixer_option_is_inert_with_thrust_saturation(vehicle_model):
    """The paper's presets (``saturation: thrust``) pack the same model whatever the mixer."""
    assert Options().mixer == "priority"
    paper = [p for p in preset_names() if load_gains(p).options.saturation == "thrust"]
    assert len(paper) >= 6
    for name in paper:
        options = load_gains(name).options
        packed = [pack_model(vehicle_model, dataclasses.replace(options, mixer=m)) for m in MIXERS]
        assert np.array_equal(packed[0], packed[1]), name
    assert load_gains("pd-esc").options.mixer == "airmode"


# --- the ESC: why air mode --------------------------------------------------------------------

def realised_pitch_after(airframe, command: np.ndarray, seconds: float) -> float:
    """Pitch torque (N m) of the plant's ESC-driven rotors ``seconds`` after ``command`` is
    applied from a trimmed hover (ESC PI and motor lag of ``plant.motors``, 1 kHz)."""
    p = pack(airframe)
    w = np.full(4, airframe.hover_speed_rad_s)
    integral = np.full(4, trim_integral(airframe.hover_speed_rad_s, airframe))
    for _ in range(int(round(seconds * 1000))):
        for i in range(4):
            pwm, integral[i] = esc_pwm(command[i], w[i], integral[i], p, 0.001)
            w[i] = motor_speed(w[i], pwm, p, 0.001)
    return float(forward_eq8(w, airframe)[2])


def test_airmode_torque_is_realised_by_rotors_that_speed_up(airframe, vehicle_model):
    """A 0.5 N m pitch step from hover through the ESCs: the priority mixer commands at most its
    floor cap (0.206 N m), half of it from a rotor at the PWM floor; air mode puts the torque on
    the rotor that speeds up and the rotors realise most of it in 100 ms."""
    tau = 0.5
    cap = airframe.arm_length_m * (airframe.hover_thrust_n / 2 - 2 * airframe.thrust_coeff_n_s2
                                   * airframe.motor.speed_min_rad_s ** 2)
    got = {}
    for mixer in MIXERS:
        command = speeds(airframe, [airframe.hover_thrust_n, 0.0, tau, 0.0],
                         model_for(vehicle_model, mixer)) / airframe.motor.speed_max_rad_s
        got[mixer] = realised_pitch_after(airframe, command, 0.1)
    assert got["priority"] < cap
    assert got["airmode"] > 0.75 * tau and got["airmode"] > 2 * got["priority"]


# --- closed loop ------------------------------------------------------------------------------

def edge_gains(mixer: str):
    """pd-esc with roll/pitch kp 2.5, kd 0.4 and x/y kp 3.5, kd 4.0: diverged with the priority
    mixer on helix-esc."""
    base = load_gains("pd-esc")
    return dataclasses.replace(base, roll=PdLoop(2.5, 0.4), pitch=PdLoop(2.5, 0.4),
                               x=PositionLoop(3.5, 4.0), y=PositionLoop(3.5, 4.0),
                               options=dataclasses.replace(base.options, mixer=mixer))


def test_gains_that_diverged_with_priority_fly_helix_esc_in_airmode(airframe):
    """The whole 62.8 s helix in process (about 0.1 s of compiled flight). Measured: priority
    diverges near 3 s; air mode 97.73 / 97.98 / 95.94 % goodness on x / y / z."""
    scenario = load_scenario("helix-esc")
    old = score(simulate(FlightSetup.of(scenario, edge_gains("priority"), airframe)))
    assert old.diverged
    log = simulate(FlightSetup.of(scenario, edge_gains("airmode"), airframe))
    new = score(log)
    assert not new.diverged
    assert new.metrics["x"].goodness_pct > 97.0 and new.metrics["y"].goodness_pct > 97.0
    assert new.metrics["z"].goodness_pct > 95.0
    speed = log.rotor_speed[:, 0]
    assert speed.min() >= airframe.motor.speed_min_rad_s * (1 - 1e-9)
    assert speed.max() <= airframe.motor.speed_max_rad_s
