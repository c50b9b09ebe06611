"""What the filter does with each aiding measurement when the horizon reaches it: alignment,
gating, sequential scalar fusion, timers, counters and resets (EKF2's control logic, simplified).

Gating (EKF2's innovation consistency test): test ratio = y^2 / (gate^2 S), y and S from the
state and covariance before the kind is fused (GPS position after GPS velocity), rejected when
> 1. The three GPS velocity components are gated together (all rejected if one fails, as
EKF2's fuseVelocity), so are GPS position N and E; a measurement that passes is fused
component by component, each innovation recomputed from the state the previous one left (EKF2
reuses the innovations computed before the first).

Noises (EKF2's): GPS velocity R = max(sacc, EKF2_GPS_V_NOISE, 0.01)^2 on N and E, 1.5^2 times
that on D; GPS position R = max(eph, EKF2_GPS_P_NOISE, 0.01)^2; baro R = EKF2_BARO_NOISE^2;
heading R = EKF2_HEAD_NOISE^2.

Alignment and resets:

* GPS fusion waits for the yaw alignment (EKF2's starting conditions). The first GPS at the
  horizon without a GPS position yet sets position N, E and velocity (a reset to the reading),
  and moves the height to the GPS's down position (and the baro offset with it), so the local
  frame is the GPS's from then on.
* A kind rejected for ``RESET_TIMEOUT_S`` (EKF2's reset_timeout_max, 7 s) while its readings
  keep arriving is reset to the reading: height to the baro, yaw to the magnetometer. The GPS
  follows EKF2's ``shouldResetGpsFusion`` (``timed_out``): position and velocity are reset when
  neither has been fused for 7 s, the position alone when it has not been for 14 s (a GPS
  whose velocity still agrees has a lasting offset or a glitch: its position is refused that
  long). A reset sets the state, zeroes the covariance's row and column and
  puts the measurement's variance on the diagonal, and moves the output predictor by the same
  step (EKF2's reset functions).
* The first ``BARO_INIT_SAMPLES`` baro readings set the baro offset, the mean of baro_alt +
  p_D (one reading's noise, 1 Pa = 9 cm in SITL, would offset the height frame for good; EKF2
  too filters its height sensors while it initialises); the baro is fused after them. The
  first magnetometer reading aligns the yaw (a rotation about NED down: the tilt is kept).

Time (``M_T_HOR_AID`` etc.) is the horizon's clock, as EKF2's _time_delayed_us.
"""

from __future__ import annotations

import numpy as np

from autopilot.estimation.fusion import (
    baro_model,
    fuse_scalar,
    heading_innovation,
    innovation_variance,
    position_model,
    reset_yaw,
    uncorrelate,
    velocity_model,
)
from autopilot.estimation.layout import (
    B_ALT,
    G_EPH,
    G_POS,
    G_SACC,
    G_VEL,
    K_BARO_GATE,
    K_BARO_NOISE,
    K_GPS_P_GATE,
    K_GPS_P_NOISE,
    K_GPS_V_GATE,
    K_GPS_V_NOISE,
    K_HDG_GATE,
    K_HEAD_NOISE,
    K_MAG_DECL_RAD,
    M_BARO_INIT,
    M_BARO_OFFSET,
    M_BARO_SAMPLES,
    M_GPS_INIT,
    M_HGT_FROM_GPS,
    M_INNOV_BARO,
    M_INNOV_MAG,
    M_INNOV_POS,
    M_INNOV_VEL,
    M_IVAR_BARO,
    M_IVAR_MAG,
    M_IVAR_POS,
    M_IVAR_VEL,
    M_N_BARO_FUSED,
    M_N_BARO_REJECTED,
    M_N_HGT_RESETS,
    M_N_MAG_FUSED,
    M_N_MAG_REJECTED,
    M_N_POS_FUSED,
    M_N_POS_REJECTED,
    M_N_POS_RESETS,
    M_N_VEL_FUSED,
    M_N_VEL_REJECTED,
    M_N_VEL_RESETS,
    M_N_YAW_RESETS,
    M_P,
    M_T_BARO_FUSED,
    M_T_GPS_POS_FUSED,
    M_T_GPS_VEL_FUSED,
    M_T_HOR_AID,
    M_T_HORIZON,
    M_T_MAG_FUSED,
    M_TR_BARO,
    M_TR_MAG,
    M_TR_POS,
    M_TR_VEL,
    M_UPDATED,
    M_V,
    M_YAW_ALIGNED,
    MG_FIELD,
    UPD_BARO,
    UPD_GPS_POS,
    UPD_GPS_VEL,
    UPD_MAG,
    X_POS,
    X_THETA,
    X_VEL,
)
from autopilot.estimation.output import rotate_output, shift_output
from link.jit import kernel

RESET_TIMEOUT_S = 7.0  # EKF2's reset_timeout_max (7e6 us), a constant there too
BARO_INIT_SAMPLES = 20  # readings averaged into the baro offset: 1 s at 20 Hz


@kernel
def gps_variances(m: np.ndarray, g: int, params: np.ndarray) -> tuple[float, float]:
    """(velocity N/E variance, position N/E variance) of the GPS entry at ``m[g]``, EKF2's."""
    vel = max(m[g + G_SACC], params[K_GPS_V_NOISE], 0.01)
    pos = max(m[g + G_EPH], params[K_GPS_P_NOISE], 0.01)
    return vel * vel, pos * pos


@kernel
def reset_position_ne(m: np.ndarray, g: int, variance: float) -> None:
    """Set position N, E to the GPS entry's, with ``variance``, and move the output with it."""
    for k in range(2):
        delta = m[g + G_POS + k] - m[M_P + k]
        m[M_P + k] = m[g + G_POS + k]
        uncorrelate(m, X_POS + k, variance)
        shift_output(m, k, delta, True)


@kernel
def reset_velocity(m: np.ndarray, g: int, variance: float) -> None:
    """Set the velocity to the GPS entry's (variance on N, E; 1.5^2 that on D), moving the
    output with it."""
    for k in range(3):
        delta = m[g + G_VEL + k] - m[M_V + k]
        m[M_V + k] = m[g + G_VEL + k]
        uncorrelate(m, X_VEL + k, variance * (2.25 if k == 2 else 1.0))
        shift_output(m, k, delta, False)


@kernel
def start_gps(m: np.ndarray, g: int, params: np.ndarray) -> None:
    """The first GPS at the horizon: reset position N, E and velocity to it, and move the height
    (and the baro offset) to its down position unless the height already came from a GPS."""
    vel_var, pos_var = gps_variances(m, g, params)
    reset_position_ne(m, g, pos_var)
    reset_velocity(m, g, vel_var)
    if m[M_HGT_FROM_GPS] == 0.0:
        delta = m[g + G_POS + 2] - m[M_P + 2]
        m[M_P + 2] += delta
        m[M_BARO_OFFSET] += delta
        shift_output(m, 2, delta, True)
        m[M_HGT_FROM_GPS] = 1.0
    t = m[M_T_HORIZON]
    m[M_GPS_INIT] = 1.0
    m[M_T_GPS_POS_FUSED] = t
    m[M_T_GPS_VEL_FUSED] = t
    m[M_T_HOR_AID] = t


@kernel
def timed_out(m: np.ndarray, t: float, position: bool) -> bool:
    """Whether the GPS's rejected readings must be believed at horizon time ``t`` (EKF2's
    ``shouldResetGpsFusion``): when neither GPS velocity nor position has been fused for
    ``RESET_TIMEOUT_S`` (the filter dead-reckons on the IMU alone), or, for the position, when
    it has not been fused for twice that while the velocity still was (a lasting offset, not a
    glitch: EKF2 gives in after 14 s)."""
    pos_age, vel_age = t - m[M_T_GPS_POS_FUSED], t - m[M_T_GPS_VEL_FUSED]
    both = pos_age > RESET_TIMEOUT_S and vel_age > RESET_TIMEOUT_S
    return both or (position and pos_age > 2.0 * RESET_TIMEOUT_S)


@kernel
def gps_model(m: np.ndarray, g: int, position: bool,
              k: int) -> tuple[float, float, int, float, float, float]:
    """(predicted h, measured z, and H as ``fusion``'s models give it: i0, h0, h1, h2) of GPS
    position (N, E) or velocity (N, E, D) axis ``k`` of the entry at ``m[g]``."""
    if position:
        h, i0, h0, h1, h2 = position_model(m, k)
        return h, m[g + G_POS + k], i0, h0, h1, h2
    h, i0, h0, h1, h2 = velocity_model(m, k)
    return h, m[g + G_VEL + k], i0, h0, h1, h2


@kernel
def gate_and_fuse_gps(m: np.ndarray, g: int, position: bool, var: float, gate2: float,
                      scratch: np.ndarray) -> bool:
    """Gate the GPS position N, E (``position``) or velocity N, E, D of the entry at ``m[g]``
    together, then, when every axis passes, fuse them one at a time (each innovation from the
    state the previous one left); True when fused. ``var`` is the N, E variance (D: 1.5^2
    times it); the innovations, their variances and test ratios are kept for the status."""
    n, innov, ivar, ratio = (2, M_INNOV_POS, M_IVAR_POS, M_TR_POS) if position else (
        3, M_INNOV_VEL, M_IVAR_VEL, M_TR_VEL)
    passed = True
    for k in range(n):
        h, z, i0, h0, h1, h2 = gps_model(m, g, position, k)
        y = h - z
        s = innovation_variance(m, i0, h0, h1, h2, var * (2.25 if k == 2 else 1.0))
        m[innov + k], m[ivar + k] = y, s
        m[ratio + k] = y * y / (gate2 * s)
        passed = passed and m[ratio + k] <= 1.0
    if passed:
        for k in range(n):
            h, z, i0, h0, h1, h2 = gps_model(m, g, position, k)
            fuse_scalar(m, i0, h0, h1, h2, h - z, var * (2.25 if k == 2 else 1.0), scratch)
    return passed


@kernel
def control_gps(m: np.ndarray, g: int, params: np.ndarray, scratch: np.ndarray) -> None:
    """Gate and fuse (or start with, or reset to) the GPS entry at ``m[g]`` at the horizon."""
    if m[M_YAW_ALIGNED] == 0.0:
        return
    if m[M_GPS_INIT] == 0.0:
        start_gps(m, g, params)
        return
    t = m[M_T_HORIZON]
    m[M_UPDATED] = float(int(m[M_UPDATED]) | UPD_GPS_VEL | UPD_GPS_POS)
    vel_var, pos_var = gps_variances(m, g, params)
    if gate_and_fuse_gps(m, g, False, vel_var, params[K_GPS_V_GATE] ** 2, scratch):
        m[M_N_VEL_FUSED] += 1.0
        m[M_T_GPS_VEL_FUSED] = t
        m[M_T_HOR_AID] = t
    else:
        m[M_N_VEL_REJECTED] += 1.0
        if timed_out(m, t, False):
            reset_velocity(m, g, vel_var)
            m[M_N_VEL_RESETS] += 1.0
            m[M_T_GPS_VEL_FUSED] = t
            m[M_T_HOR_AID] = t
    if gate_and_fuse_gps(m, g, True, pos_var, params[K_GPS_P_GATE] ** 2, scratch):
        m[M_N_POS_FUSED] += 1.0
        m[M_T_GPS_POS_FUSED] = t
        m[M_T_HOR_AID] = t
    else:
        m[M_N_POS_REJECTED] += 1.0
        if timed_out(m, t, True):
            reset_position_ne(m, g, pos_var)
            m[M_N_POS_RESETS] += 1.0
            m[M_T_GPS_POS_FUSED] = t
            m[M_T_HOR_AID] = t


@kernel
def control_baro(m: np.ndarray, b: int, params: np.ndarray, scratch: np.ndarray) -> None:
    """Average the baro entry at ``m[b]`` into the offset (the first ``BARO_INIT_SAMPLES``), or
    gate and fuse it (or reset the height to it)."""
    t = m[M_T_HORIZON]
    alt = m[b + B_ALT]
    if m[M_BARO_SAMPLES] < BARO_INIT_SAMPLES:
        m[M_BARO_SAMPLES] += 1.0
        m[M_BARO_OFFSET] += (alt + m[M_P + 2] - m[M_BARO_OFFSET]) / m[M_BARO_SAMPLES]
        m[M_BARO_INIT] = 1.0
        m[M_T_BARO_FUSED] = t
        return
    m[M_UPDATED] = float(int(m[M_UPDATED]) | UPD_BARO)
    r = params[K_BARO_NOISE] ** 2
    h, i0, h0, h1, h2 = baro_model(m)
    y = h - alt
    s = innovation_variance(m, i0, h0, h1, h2, r)
    m[M_INNOV_BARO], m[M_IVAR_BARO] = y, s
    m[M_TR_BARO] = y * y / (params[K_BARO_GATE] ** 2 * s)
    if m[M_TR_BARO] <= 1.0:
        fuse_scalar(m, i0, h0, h1, h2, y, r, scratch)
        m[M_N_BARO_FUSED] += 1.0
        m[M_T_BARO_FUSED] = t
    else:
        m[M_N_BARO_REJECTED] += 1.0
        if t - m[M_T_BARO_FUSED] > RESET_TIMEOUT_S:
            delta = m[M_BARO_OFFSET] - alt - m[M_P + 2]
            m[M_P + 2] += delta
            uncorrelate(m, X_POS + 2, r)
            shift_output(m, 2, delta, True)
            m[M_N_HGT_RESETS] += 1.0
            m[M_T_BARO_FUSED] = t


@kernel
def align_yaw(m: np.ndarray, mx: float, my: float, mz: float, params: np.ndarray) -> bool:
    """Rotate the attitude (and the output predictor) about NED down so the field reading's
    heading is the declination (``fusion.reset_yaw``, heading noise EKF2_HEAD_NOISE). False if
    the horizontal field is too weak."""
    done, dq = reset_yaw(m, mx, my, mz, params[K_MAG_DECL_RAD], params[K_HEAD_NOISE] ** 2)
    if not done:
        return False
    rotate_output(m, dq)
    m[M_YAW_ALIGNED] = 1.0
    m[M_N_YAW_RESETS] += 1.0
    return True


@kernel
def control_mag(m: np.ndarray, e: int, params: np.ndarray, scratch: np.ndarray) -> None:
    """Align the yaw with, gate and fuse (or reset the yaw to) the magnetometer entry at
    ``m[e]`` (heading fusion)."""
    t = m[M_T_HORIZON]
    mx, my, mz = m[e + MG_FIELD], m[e + MG_FIELD + 1], m[e + MG_FIELD + 2]
    if m[M_YAW_ALIGNED] == 0.0:
        if align_yaw(m, mx, my, mz, params):
            m[M_T_MAG_FUSED] = t
        return
    y, h0, h1, h2, ok = heading_innovation(m, mx, my, mz, params[K_MAG_DECL_RAD])
    if not ok:
        return
    m[M_UPDATED] = float(int(m[M_UPDATED]) | UPD_MAG)
    r = params[K_HEAD_NOISE] ** 2
    s = innovation_variance(m, X_THETA, h0, h1, h2, r)
    m[M_INNOV_MAG], m[M_IVAR_MAG] = y, s
    m[M_TR_MAG] = y * y / (params[K_HDG_GATE] ** 2 * s)
    if m[M_TR_MAG] <= 1.0:
        fuse_scalar(m, X_THETA, h0, h1, h2, y, r, scratch)
        m[M_N_MAG_FUSED] += 1.0
        m[M_T_MAG_FUSED] = t
    else:
        m[M_N_MAG_REJECTED] += 1.0
        if t - m[M_T_MAG_FUSED] > RESET_TIMEOUT_S and align_yaw(m, mx, my, mz, params):
            m[M_T_MAG_FUSED] = t
