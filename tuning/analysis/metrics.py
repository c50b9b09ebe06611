"""Performance metrics of flown signals: step response, error integrals, tracking (eq. 59-61).

All functions are pure: they take 1-D numpy arrays (anything accepted by
:func:`numpy.asarray`), never modify their inputs, and return frozen
dataclasses.  Times are in seconds (``t_s``); signals keep the unit of the
quantity they describe (m for altitude, rad for attitude angles).  Integrals
use the trapezoidal rule on the sample grid, so non-uniform sampling is handled
exactly as given.  The objective J of eq. (56) is in :mod:`tuning.analysis.objective`.

Contents
--------
* :func:`step_metrics` -> :class:`StepMetrics`: 10-90 % rise time, percent
  overshoot and settling time of a step response (standard definitions).
* :func:`error_integrals` -> :class:`ErrorIntegrals`: ISE, IAE and ITAE.
* :func:`tracking_metrics` -> :class:`TrackingMetrics`: MSE, NRMSE and
  goodness of fit, eqs. (59)-(61) of the paper.
* :func:`check_time_grid`, :func:`check_signal`: the input checks every
  metric (and the objective) applies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import trapezoid

__all__ = [
    "ErrorIntegrals",
    "StepMetrics",
    "TrackingMetrics",
    "check_signal",
    "check_time_grid",
    "error_integrals",
    "step_metrics",
    "tracking_metrics",
]

# Rise-time thresholds on the normalised response (10 % and 90 %).
_RISE_LOW = 0.1
_RISE_HIGH = 0.9


# ---------------------------------------------------------------------------
# Input validation helpers
# ---------------------------------------------------------------------------


def check_time_grid(t_s: ArrayLike, name: str = "t_s") -> NDArray[np.float64]:
    """Return ``t_s`` as a float array after checking it is a valid time grid.

    A valid grid is 1-D, has at least 2 samples, is finite and strictly
    increasing.  Raises :class:`ValueError` naming ``name`` otherwise.
    """
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {t.shape}")
    if t.size < 2:
        raise ValueError(f"{name} must have at least 2 samples, got {t.size}")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{name} must contain only finite values")
    dt = np.diff(t)
    if not np.all(dt > 0.0):
        i = int(np.argmax(dt <= 0.0))
        raise ValueError(
            f"{name} must be strictly increasing; {name}[{i + 1}]={t[i + 1]!r} "
            f"<= {name}[{i}]={t[i]!r}"
        )
    return t


def check_signal(x: ArrayLike, n: int, name: str, ref_name: str = "t_s") -> NDArray[np.float64]:
    """Return ``x`` as a 1-D float array of length ``n`` (else ValueError)."""
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {a.shape}")
    if a.size != n:
        raise ValueError(
            f"{name} must have the same length as {ref_name}: "
            f"len({name})={a.size}, len({ref_name})={n}"
        )
    return a


def _first_crossing(t: NDArray[np.float64], r: NDArray[np.float64], level: float) -> float:
    """Time of the first sample-interval where ``r`` reaches ``level`` upward.

    Returns ``t[0]`` if ``r[0] >= level``, the linearly interpolated crossing
    time between the last sample below and the first sample at/above
    ``level`` otherwise, and NaN if ``level`` is never reached.
    """
    above = r >= level
    if not np.any(above):
        return float("nan")
    i = int(np.argmax(above))
    if i == 0:
        return float(t[0])
    r0, r1 = r[i - 1], r[i]
    frac = (level - r0) / (r1 - r0)  # r1 >= level > r0, so r1 > r0
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


# ---------------------------------------------------------------------------
# Step response
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class StepMetrics:
    """Step-response characteristics.

    Attributes
    ----------
    rise_time_s:
        10 %-90 % rise time [s]; NaN if the response never reaches 90 %.
    overshoot_pct:
        Percent overshoot beyond the target [%], >= 0.
    settling_time_s:
        Settling time [s] measured from ``t_s[0]``; NaN if the response is
        outside the band at the last sample.
    """

    rise_time_s: float
    overshoot_pct: float
    settling_time_s: float


def step_metrics(
    t_s: ArrayLike,
    y: ArrayLike,
    y_initial: float,
    y_target: float,
    *,
    settling_band: float = 0.02,
) -> StepMetrics:
    """Rise time, overshoot and settling time of a step response.

    With the step amplitude :math:`A = y_{target} - y_{initial}` (either
    sign) the response is normalised as
    :math:`r(t) = (y(t) - y_{initial}) / A`, so that it goes from 0 to 1.

    * Rise time: :math:`t_{90} - t_{10}`, where :math:`t_p` is the first time
      :math:`r` reaches :math:`p`; crossing times are linearly interpolated
      between samples (:math:`t_{10} = t_0` if :math:`r(t_0) \\ge 0.1`).
      NaN if :math:`r` never reaches 0.9.
    * Overshoot: :math:`M_p = 100 \\max(0, \\max_t r - 1)` [%].
    * Settling time: the time, measured from ``t_s[0]``, after which
      :math:`|r - 1| \\le` ``settling_band`` until the end of the record.
      The last exit from the band is located by linear interpolation between
      the last sample outside and the following sample inside.  0.0 if all
      samples are inside the band, NaN if the last sample is outside.

    These are the standard (textbook) definitions; the band is relative to
    the step amplitude (0.02 = 2 % band).

    Parameters
    ----------
    t_s:
        Sample times [s], 1-D, strictly increasing, at least 2 samples.
    y:
        Response samples [unit of the signal], same length as ``t_s``.
    y_initial, y_target:
        Value before the step and commanded final value [unit of ``y``].
    settling_band:
        Half-width of the settling band as a fraction of :math:`|A|` [-].

    Raises
    ------
    ValueError
        On an invalid time grid, a length mismatch, a zero step amplitude,
        non-finite ``y_initial``/``y_target`` or a non-positive band.
    """
    t = check_time_grid(t_s)
    yy = check_signal(y, t.size, "y")
    y0 = float(y_initial)
    y1 = float(y_target)
    if not (np.isfinite(y0) and np.isfinite(y1)):
        raise ValueError(
            f"y_initial and y_target must be finite, got y_initial={y0!r}, y_target={y1!r}"
        )
    amplitude = y1 - y0
    if amplitude == 0.0:
        raise ValueError(
            f"step amplitude y_target - y_initial is zero (y_initial = y_target = {y0!r}); "
            "step metrics are undefined"
        )
    band = float(settling_band)
    if not (np.isfinite(band) and band > 0.0):
        raise ValueError(f"settling_band must be a positive finite fraction, got {band!r}")

    r = (yy - y0) / amplitude

    # Rise time (10 % -> 90 %).
    t10 = _first_crossing(t, r, _RISE_LOW)
    t90 = _first_crossing(t, r, _RISE_HIGH)
    rise = t90 - t10 if np.isfinite(t90) else float("nan")

    # Overshoot.
    overshoot = max(0.0, float(np.max(r)) - 1.0) * 100.0

    # Settling time.
    dev = r - 1.0
    outside = np.abs(dev) > band
    if outside[-1]:
        settling = float("nan")
    elif not np.any(outside):
        settling = 0.0
    else:
        k = int(outside.size - 1 - np.argmax(outside[::-1]))  # last sample outside
        d0, d1 = dev[k], dev[k + 1]  # |d0| > band >= |d1|
        edge = band if d0 > 0.0 else -band
        frac = (edge - d0) / (d1 - d0)
        settling = float(t[k] + frac * (t[k + 1] - t[k]) - t[0])

    return StepMetrics(
        rise_time_s=float(rise),
        overshoot_pct=float(overshoot),
        settling_time_s=float(settling),
    )


# ---------------------------------------------------------------------------
# Error integrals
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ErrorIntegrals:
    """Classical integral error criteria.

    Attributes
    ----------
    ise:
        Integral of squared error [unit^2 * s].
    iae:
        Integral of absolute error [unit * s].
    itae:
        Integral of time-weighted absolute error [unit * s^2].
    """

    ise: float
    iae: float
    itae: float


def error_integrals(t_s: ArrayLike, e: ArrayLike) -> ErrorIntegrals:
    """ISE, IAE and ITAE of an error signal (trapezoidal rule).

    .. math::

        ISE = \\int e^2\\, dt, \\qquad IAE = \\int |e|\\, dt, \\qquad
        ITAE = \\int t\\, |e|\\, dt,

    with :math:`t` measured from ``t_s[0]`` (so shifting the time axis does
    not change ITAE).  The ITAE term is the error part of the paper's
    eq. (56).

    Parameters
    ----------
    t_s:
        Sample times [s], 1-D, strictly increasing, at least 2 samples.
    e:
        Error samples [unit], same length as ``t_s``.
    """
    t = check_time_grid(t_s)
    err = check_signal(e, t.size, "e")
    tau = t - t[0]
    abs_e = np.abs(err)
    return ErrorIntegrals(
        ise=float(trapezoid(err * err, t)),
        iae=float(trapezoid(abs_e, t)),
        itae=float(trapezoid(tau * abs_e, t)),
    )


# ---------------------------------------------------------------------------
# Tracking quality
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TrackingMetrics:
    """Trajectory-tracking quality, eqs. (59)-(61) of the paper.

    Attributes
    ----------
    mse:
        Mean squared error [unit^2].
    nrmse_pct:
        Normalised root-mean-square error [%]; NaN for a constant reference.
    goodness_pct:
        Goodness of fit, 100 - NRMSE [%]; NaN for a constant reference.
    """

    mse: float
    nrmse_pct: float
    goodness_pct: float


def nrmse_denominator(xd: np.ndarray) -> float | None:
    """||x_d - mean(x_d)|| of eq. (60), or None for a constant reference (to rounding)."""
    # numpy's pairwise sum, not BLAS's dot (np.linalg.norm): the dot's rounding depends on the
    # array's alignment in memory, so one vehicle's figure could differ in its last digit
    # between two batches, and a tuner's pick between two runs of the same seed
    centred = xd - np.mean(xd)
    denom = float(np.sqrt(np.sum(centred * centred)))
    # a constant reference leaves only rounding in the denominator
    if denom <= 1e-12 * max(1.0, float(np.abs(xd).max())) * np.sqrt(xd.size):
        return None
    return denom


def tracking_metrics(reference: ArrayLike, measured: ArrayLike) -> TrackingMetrics:
    """MSE, NRMSE and goodness of fit of a tracked trajectory.

    Eqs. (59)-(61) of the paper, with :math:`x_d` the reference and
    :math:`x` the measured samples (norms are Euclidean over the samples):

    .. math::

        MSE = \\frac{1}{N} \\sum_i (x_{d,i} - x_i)^2                 \\quad (59)

        NRMSE = 100 \\frac{\\lVert x_d - x \\rVert}
                          {\\lVert x_d - \\bar{x}_d \\rVert}  \\; [\\%]  \\quad (60)

        Goodness = 100 - NRMSE \\; [\\%]                              \\quad (61)

    If the reference is constant the denominator of (60) is zero (to rounding); NRMSE and
    goodness are then NaN (no exception is raised).

    Parameters
    ----------
    reference:
        Reference samples :math:`x_d` [unit], 1-D, non-empty.
    measured:
        Measured samples :math:`x` [unit], same length as ``reference``.
    """
    xd = np.asarray(reference, dtype=float)
    if xd.ndim != 1:
        raise ValueError(f"reference must be a 1-D array, got shape {xd.shape}")
    if xd.size == 0:
        raise ValueError("reference must not be empty")
    x = check_signal(measured, xd.size, "measured", ref_name="reference")

    err = xd - x
    mse = float(np.mean(err * err))
    denom = nrmse_denominator(xd)
    if denom is None:
        nrmse = float("nan")
    else:
        nrmse = 100.0 * float(np.sqrt(np.sum(err * err))) / denom
    return TrackingMetrics(mse=mse, nrmse_pct=nrmse, goodness_pct=100.0 - nrmse)
