"""Tests for tuning.analysis.metrics and .objective against independent analytic references.

Every expected value below comes from a closed form or from
scipy.optimize.brentq applied to the analytic response, never from the
function under test.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from tuning.analysis.metrics import (
    ErrorIntegrals,
    StepMetrics,
    TrackingMetrics,
    error_integrals,
    step_metrics,
    tracking_metrics,
)
from tuning.analysis.objective import (
    U1_CONVENTIONS,
    Objective,
    effort_u1,
    loop_objective,
    objective,
)

DT = 1e-4  # [s] dense sampling for the continuous-time references
REL = 1e-5  # observed agreement is ~1e-7; brief asked for <= ~1e-3


# ---------------------------------------------------------------------------
# Analytic references
# ---------------------------------------------------------------------------


def first_order(t: np.ndarray, tau: float) -> np.ndarray:
    """Unit step response of 1/(tau s + 1)."""
    return 1.0 - np.exp(-t / tau)


def second_order(t, zeta: float, wn: float):
    """Unit step response of wn^2/(s^2 + 2 zeta wn s + wn^2), 0 < zeta < 1."""
    wd = wn * math.sqrt(1.0 - zeta**2)
    c = zeta / math.sqrt(1.0 - zeta**2)
    return 1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + c * np.sin(wd * t))


def second_order_reference(zeta: float, wn: float, band: float = 0.02):
    """(rise, overshoot %, settling, horizon) of the unit second-order step.

    The extrema of y - 1 are at t_k = k pi / wd with |y - 1| = exp(-zeta wn t_k),
    and |y - 1| is monotonic between consecutive extrema.  The last band exit
    therefore lies in (t_k*, t_k*+1), k* the last extremum outside the band,
    and is the unique root there of |y - 1| - band.
    """
    sigma = zeta * wn
    wd = wn * math.sqrt(1.0 - zeta**2)
    t_peak = math.pi / wd

    def y(t: float) -> float:
        return float(second_order(t, zeta, wn))

    t10 = brentq(lambda t: y(t) - 0.1, 0.0, t_peak, xtol=1e-14)
    t90 = brentq(lambda t: y(t) - 0.9, 0.0, t_peak, xtol=1e-14)
    overshoot = 100.0 * math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2))

    k_star = math.floor(math.log(1.0 / band) * wd / (sigma * math.pi))
    assert math.exp(-sigma * k_star * math.pi / wd) > band  # guard: not exactly on the band
    lo, hi = k_star * math.pi / wd, (k_star + 1) * math.pi / wd
    t_settle = brentq(lambda t: abs(y(t) - 1.0) - band, lo, hi, xtol=1e-14)
    horizon = (k_star + 3) * math.pi / wd
    return t90 - t10, overshoot, t_settle, horizon


# ---------------------------------------------------------------------------
# step_metrics
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("tau", [0.05, 0.5, 2.0])
@pytest.mark.parametrize("amplitude", [1.0, -3.5])
@pytest.mark.parametrize("band", [0.02, 0.05])
def test_first_order_step(tau: float, amplitude: float, band: float) -> None:
    t = np.arange(0.0, 10.0 * tau, DT)
    y = amplitude * first_order(t, tau)
    m = step_metrics(t, y, 0.0, amplitude, settling_band=band)
    assert isinstance(m, StepMetrics)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), rel=REL)
    assert m.settling_time_s == pytest.approx(tau * math.log(1.0 / band), rel=REL)
    assert m.overshoot_pct == 0.0


def test_first_order_step_nonuniform_sampling() -> None:
    tau = 0.3
    rng = np.random.default_rng(12345)
    t = np.concatenate(([0.0], np.sort(rng.uniform(0.0, 10.0 * tau, 40_000))))
    t = np.unique(t)
    y = first_order(t, tau)
    m = step_metrics(t, y, 0.0, 1.0)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), rel=REL)
    assert m.settling_time_s == pytest.approx(tau * math.log(50.0), rel=REL)


@pytest.mark.parametrize(
    ("zeta", "wn", "y0", "amplitude"),
    [
        (0.2, 2.0, 0.0, 1.0),
        (0.2, 10.0, 0.0, 1.0),
        (0.5, 5.0, 0.0, 1.0),
        (0.5, 1.5, 1.0, -2.0),
        (0.7, 1.0, 0.0, 1.0),
        (0.7, 20.0, -3.0, 0.5),
        (0.9, 3.0, 0.0, 1.0),
    ],
)
def test_second_order_step(zeta: float, wn: float, y0: float, amplitude: float) -> None:
    rise, overshoot, settle, horizon = second_order_reference(zeta, wn)
    t = np.arange(0.0, horizon, DT)
    y = y0 + amplitude * second_order(t, zeta, wn)
    m = step_metrics(t, y, y0, y0 + amplitude)
    assert m.rise_time_s == pytest.approx(rise, rel=REL)
    assert m.overshoot_pct == pytest.approx(overshoot, rel=REL, abs=1e-6)
    assert m.settling_time_s == pytest.approx(settle, rel=REL)


@pytest.mark.parametrize(
    ("y0", "y1", "t0"),
    [(2.0, -1.0, 0.0), (-5.0, 10.0, 3.0), (100.0, 100.5, -1.25)],
)
def test_nonzero_initial_value_and_time_offset(y0: float, y1: float, t0: float) -> None:
    tau = 0.4
    t = t0 + np.arange(0.0, 10.0 * tau, DT)
    y = y0 + (y1 - y0) * first_order(t - t0, tau)
    m = step_metrics(t, y, y0, y1)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), rel=REL)
    # settling time is measured from t_s[0]
    assert m.settling_time_s == pytest.approx(tau * math.log(50.0), rel=REL)
    assert m.overshoot_pct == 0.0


def test_piecewise_linear_interpolation_is_exact() -> None:
    # r(t) = t/2 on [0, 2], then 1: r=0.1 at 0.2, r=0.9 at 1.8, r=0.98 at 1.96.
    t = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 0.5, 1.0, 1.0])
    m = step_metrics(t, y, 0.0, 1.0)
    assert m.rise_time_s == pytest.approx(1.6, abs=1e-12)
    assert m.settling_time_s == pytest.approx(1.96, abs=1e-12)
    assert m.overshoot_pct == 0.0


def test_piecewise_linear_overshoot_exit_from_above() -> None:
    # r: 0 -> 1.2 on [0, 1] then back to 1 on [1, 2]; exits band (r=1.02) at t=1.9.
    t = np.array([0.0, 1.0, 2.0, 3.0])
    y = 10.0 - 2.0 * np.array([0.0, 1.2, 1.0, 1.0])  # step 10 -> 8
    m = step_metrics(t, y, 10.0, 8.0)
    assert m.overshoot_pct == pytest.approx(20.0, abs=1e-12)
    assert m.rise_time_s == pytest.approx((0.9 - 0.1) / 1.2, abs=1e-12)
    assert m.settling_time_s == pytest.approx(1.9, abs=1e-12)


def test_always_inside_band_gives_zero_settling() -> None:
    t = np.linspace(0.0, 1.0, 11)
    y = 1.0 + 0.01 * np.sin(t)
    m = step_metrics(t, y, 0.0, 1.0)
    assert m.settling_time_s == 0.0
    assert m.overshoot_pct == pytest.approx(100.0 * 0.01 * math.sin(1.0), rel=1e-12)


def test_last_sample_outside_band_gives_nan_settling() -> None:
    t = np.linspace(0.0, 1.0, 101)
    y = first_order(t, 1.0)  # reaches only 63 % of the step
    m = step_metrics(t, y, 0.0, 1.0)
    assert math.isnan(m.settling_time_s)
    assert math.isnan(m.rise_time_s)  # 90 % never reached
    assert m.overshoot_pct == 0.0


def test_step_metrics_is_frozen_and_inputs_untouched() -> None:
    t = np.linspace(0.0, 1.0, 11)
    y = t.copy()
    m = step_metrics(t, y, 0.0, 1.0)
    np.testing.assert_array_equal(y, t)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.rise_time_s = 0.0  # type: ignore[misc]


# ---------------------------------------------------------------------------
# error_integrals
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("tau", "horizon"),
    [(0.1, 1.0), (1.0, 0.5), (1.0, 5.0), (3.0, 10.0)],
)
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("t0", [0.0, 7.5])
def test_error_integrals_exponential(tau: float, horizon: float, sign: float, t0: float) -> None:
    n = round(horizon / DT) + 1
    t_rel = np.linspace(0.0, horizon, n)
    e = sign * np.exp(-t_rel / tau)
    got = error_integrals(t0 + t_rel, e)
    assert isinstance(got, ErrorIntegrals)
    decay = math.exp(-horizon / tau)
    assert got.ise == pytest.approx(tau / 2.0 * (1.0 - decay**2), rel=1e-6)
    assert got.iae == pytest.approx(tau * (1.0 - decay), rel=1e-6)
    assert got.itae == pytest.approx(tau**2 - tau * decay * (horizon + tau), rel=1e-6)


@pytest.mark.parametrize("c", [0.0, 2.5, -0.3])
def test_error_integrals_constant_exact(c: float) -> None:
    horizon = 4.0
    t = np.linspace(1.0, 1.0 + horizon, 9)
    got = error_integrals(t, np.full_like(t, c))
    assert got.ise == pytest.approx(c**2 * horizon, abs=1e-12)
    assert got.iae == pytest.approx(abs(c) * horizon, abs=1e-12)
    assert got.itae == pytest.approx(abs(c) * horizon**2 / 2.0, abs=1e-12)


# ---------------------------------------------------------------------------
# tracking_metrics, eqs. (59)-(61)
# ---------------------------------------------------------------------------


def _sine(amplitude: float, offset: float = 0.0, phase: float = 0.0, periods: int = 3, n: int = 3000):
    t = np.linspace(0.0, float(periods), n, endpoint=False)  # integer periods, uniform
    return offset + amplitude * np.sin(2.0 * np.pi * t - phase)


@pytest.mark.parametrize(
    ("amplitude", "k"),
    [(1.0, 0.9), (2.0, 0.9), (0.5, 1.25), (3.0, 0.0), (1.0, 1.0)],
)
def test_tracking_scaled_sine(amplitude: float, k: float) -> None:
    xd = _sine(amplitude)
    got = tracking_metrics(xd, k * xd)
    assert isinstance(got, TrackingMetrics)
    nrmse = 100.0 * abs(1.0 - k)  # ||(1-k) xd|| / ||xd||
    assert got.mse == pytest.approx((1.0 - k) ** 2 * amplitude**2 / 2.0, rel=1e-9, abs=1e-15)
    assert got.nrmse_pct == pytest.approx(nrmse, rel=1e-9, abs=1e-9)
    assert got.goodness_pct == pytest.approx(100.0 - nrmse, rel=1e-9, abs=1e-9)


def test_tracking_x_is_90_percent_gives_10_percent() -> None:
    xd = _sine(1.7)
    got = tracking_metrics(xd, 0.9 * xd)
    assert got.nrmse_pct == pytest.approx(10.0, rel=1e-9)
    assert got.goodness_pct == pytest.approx(90.0, rel=1e-9)


@pytest.mark.parametrize(
    ("amplitude", "offset", "bias"),
    [(1.0, 0.0, 0.1), (2.0, 5.0, -0.3), (0.5, -1.0, 0.05)],
)
def test_tracking_constant_bias(amplitude: float, offset: float, bias: float) -> None:
    xd = _sine(amplitude, offset=offset)
    got = tracking_metrics(xd, xd + bias)
    nrmse = 100.0 * math.sqrt(2.0) * abs(bias) / amplitude  # sqrt(N b^2)/sqrt(N A^2/2)
    assert got.mse == pytest.approx(bias**2, rel=1e-9)
    assert got.nrmse_pct == pytest.approx(nrmse, rel=1e-9)
    assert got.goodness_pct == pytest.approx(100.0 - nrmse, rel=1e-9)


@pytest.mark.parametrize("phase", [0.05, 0.3, math.pi / 2])
def test_tracking_phase_lag(phase: float) -> None:
    amplitude = 1.3
    xd = _sine(amplitude)
    x = _sine(amplitude, phase=phase)
    # sin a - sin(a - p) = 2 cos(a - p/2) sin(p/2)  ->  mean square 2 sin^2(p/2)
    assert tracking_metrics(xd, x).mse == pytest.approx(
        2.0 * amplitude**2 * math.sin(phase / 2.0) ** 2, rel=1e-9
    )
    assert tracking_metrics(xd, x).nrmse_pct == pytest.approx(
        200.0 * abs(math.sin(phase / 2.0)), rel=1e-9
    )


def test_tracking_constant_reference_gives_nan() -> None:
    xd = np.full(50, 2.0)
    got = tracking_metrics(xd, xd + 0.5)
    assert got.mse == pytest.approx(0.25)
    assert math.isnan(got.nrmse_pct)
    assert math.isnan(got.goodness_pct)


# ---------------------------------------------------------------------------
# Objective J, eq. (56)
# ---------------------------------------------------------------------------


def _j_closed_form(c: float, tau: float, horizon: float) -> float:
    """int_0^T (t exp(-t/tau) + c^2) dt."""
    return c**2 * horizon + tau**2 - tau * math.exp(-horizon / tau) * (horizon + tau)


@pytest.mark.parametrize(
    ("c", "tau", "horizon"),
    [(0.0, 0.5, 3.0), (1.5, 0.5, 3.0), (-0.2, 2.0, 1.0), (11.772, 0.1, 2.0)],
)
def test_loop_objective_closed_form(c: float, tau: float, horizon: float) -> None:
    t_rel = np.linspace(0.0, horizon, round(horizon / DT) + 1)
    e = -np.exp(-t_rel / tau)  # sign of the error must not matter
    u = np.full_like(t_rel, c)
    got = loop_objective(2.0 + t_rel, e, u)  # t measured from t_s[0]
    assert got == pytest.approx(_j_closed_form(c, tau, horizon), rel=1e-6)


def test_objective_four_loops() -> None:
    horizon = 2.0
    t = np.linspace(0.0, horizon, round(horizon / DT) + 1)
    params = {"altitude": (0.3, 0.4), "roll": (0.02, 0.1), "pitch": (-0.05, 0.2), "yaw": (0.0, 1.0)}
    errors = {k: np.exp(-t / tau) for k, (_, tau) in params.items()}
    efforts = {k: np.full_like(t, c) for k, (c, _) in params.items()}
    got = objective(t, errors, efforts)
    assert isinstance(got, Objective)
    assert list(got.per_loop) == list(params)
    expected = {k: _j_closed_form(c, tau, horizon) for k, (c, tau) in params.items()}
    for key, value in expected.items():
        assert got.per_loop[key] == pytest.approx(value, rel=1e-6)
    assert got.total == pytest.approx(sum(expected.values()), rel=1e-6)


@pytest.mark.parametrize(
    ("mass_kg", "horizon", "ripple"),
    [(1.2, 5.0, 0.0), (1.2, 5.0, 0.8), (2.5, 3.0, 2.0)],
)
def test_u1_conventions_differ_by_hover_thrust_squared(mass_kg: float, horizon: float, ripple: float) -> None:
    hover = mass_kg * 9.81
    t = np.linspace(0.0, horizon, 5001)  # ripple has integer periods on [0, T]
    u1 = hover + ripple * np.sin(2.0 * np.pi * t)
    e = np.zeros_like(t)
    j_abs = loop_objective(t, e, effort_u1(u1, hover, "absolute"))
    j_rel = loop_objective(t, e, effort_u1(u1, hover, "hover_relative"))
    # int (h + d)^2 - d^2 dt = h^2 T + 2 h int d dt, and int d dt = 0 here
    assert j_abs - j_rel == pytest.approx(hover**2 * horizon, rel=1e-9)
    if ripple == 0.0:
        assert j_rel == pytest.approx(0.0, abs=1e-12)


def test_effort_u1_values_and_no_aliasing() -> None:
    u1 = np.array([10.0, 11.0, 12.5])
    absolute = effort_u1(u1, 11.0, "absolute")
    relative = effort_u1(u1, 11.0, "hover_relative")
    np.testing.assert_array_equal(absolute, u1)
    np.testing.assert_array_equal(relative, [-1.0, 0.0, 1.5])
    absolute[0] = -99.0
    np.testing.assert_array_equal(u1, [10.0, 11.0, 12.5])
    assert set(U1_CONVENTIONS) == {"absolute", "hover_relative"}


def test_objective_key_mismatch_names_keys() -> None:
    t = np.linspace(0.0, 1.0, 11)
    z = np.zeros_like(t)
    errors = {"altitude": z, "roll": z, "pitch": z, "yaw": z}
    efforts = {"altitude": z, "roll": z, "pitch": z, "yawrate": z}
    with pytest.raises(ValueError, match=r"'yaw'.*'yawrate'"):
        objective(t, errors, efforts)


# ---------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------

_T = np.linspace(0.0, 1.0, 11)
_Y = _T.copy()


@pytest.mark.parametrize(
    ("call", "pattern"),
    [
        (lambda: step_metrics([0.0, 1.0, 1.0], [0.0, 1.0, 1.0], 0.0, 1.0), "t_s.*strictly increasing"),
        (lambda: step_metrics([0.0, 2.0, 1.0], [0.0, 1.0, 1.0], 0.0, 1.0), "t_s.*strictly increasing"),
        (lambda: step_metrics([0.0], [0.0], 0.0, 1.0), "t_s.*at least 2"),
        (lambda: step_metrics(np.zeros((2, 2)), np.zeros(4), 0.0, 1.0), "t_s.*1-D"),
        (lambda: step_metrics(_T, _Y[:-1], 0.0, 1.0), "y.*same length"),
        (lambda: step_metrics(_T, _Y, 0.5, 0.5), "amplitude"),
        (lambda: step_metrics(_T, _Y, 0.0, 1.0, settling_band=0.0), "settling_band"),
        (lambda: error_integrals(_T[::-1], _Y), "t_s.*strictly increasing"),
        (lambda: error_integrals(_T, _Y[:5]), r"\be\b.*same length"),
        (lambda: loop_objective(_T, _Y[:5], _Y), "error.*same length"),
        (lambda: loop_objective(_T, _Y, _Y[:5]), "effort.*same length"),
        (lambda: tracking_metrics(_Y, _Y[:5]), "measured.*same length"),
        (lambda: tracking_metrics([], []), "reference.*empty"),
        (lambda: objective(_T, {"roll": _Y}, {"roll": _Y[:3]}), "'roll'.*effort"),
        (lambda: effort_u1(_Y, 1.0, "relative"), "convention.*'absolute'.*'hover_relative'"),
    ],
)
def test_bad_input_raises(call, pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        call()
