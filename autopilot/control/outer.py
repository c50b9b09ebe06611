"""Outer loop: PID position control producing the roll and pitch references (eq. 51-55), and
the speed and acceleration limits of the horizontal and altitude setpoints."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.control.layout import (G_X, G_X_KI, G_Y, G_Y_KI, M_ACC_FF, M_CLIMB_STEP_MAX,
                                      M_DESCENT_STEP_MAX, M_G, M_INNER_DT, M_OUTER_DT,
                                      M_TILT_MAX, M_TILT_STEP_MAX, M_XY_ACCEL_MAX,
                                      M_XY_STEP_MAX, M_Z_ACCEL_MAX, O_INT_X, O_INT_Y, O_PITCH_SP,
                                      O_ROLL_SP, O_VX_SP, O_VY_SP, O_VZ_SP, O_X_SP, O_XY_HELD,
                                      O_Y_SP, O_Z_HELD, O_Z_SP, R_ACC, R_POS, R_VEL)
from autopilot.control.registration import gain
from link.jit import kernel


@dataclass(frozen=True)
class PositionLoop:
    """Gains of the x or y position loop: ``kp`` (1/s^2) and ``kd`` (1/s), the k_x1, k_x2 of
    Tables 10-12, and the integral gain ``ki`` (1/s^3). The paper's tables have no integral
    (``ki`` 0, the default); the ESC-driven vehicle needs one to hold its track in wind."""

    kp: float = gain(unit="1/s^2", doc="proportional gain, acceleration per position error")
    kd: float = gain(unit="1/s", doc="derivative gain, acceleration per velocity error")
    ki: float = gain(default=0.0, unit="1/s^3",
                     doc="integral gain, acceleration per integrated error (0 in the paper)")


@kernel
def position_law(meas: np.ndarray, ref: np.ndarray, g: np.ndarray, model: np.ndarray,
                 state: np.ndarray) -> None:
    """Roll and pitch references (rad) that produce the PID accelerations of eq. (51)-(52).

    a_x = w ddx_d + kp_x (x_d - x) + kd_x (dx_d - dx) + ki_x int (x_d - x) dt, likewise a_y
    (NED, m/s^2), w the ``acceleration_feedforward`` option (``model[M_ACC_FF]``). Eq. (51)-(52)
    print the PD part; ``ki`` 0 and w 0 give them exactly. The thrust direction of eq.
    (53)-(54), with the altitude loop holding U1 cos(phi) cos(theta) = m g, gives in the
    heading frame of the current yaw psi
        a_fwd = -g tan(theta),   a_right = g tan(phi) / cos(theta),
    which is inverted exactly: theta_d = atan(-a_fwd / g), phi_d = atan(a_right cos(theta_d) / g).
    (Eq. 55 is its small-angle form.) The horizontal demand is first scaled, keeping its
    direction, to at most g tan(tilt limit), so the commanded tilt never exceeds the limit.

    ``state`` (layout ``O_*``) holds the setpoints written here and the error integrals. The
    integrals are anti-windup guarded as PX4's velocity integrator is: they do not grow while
    the demand is at the tilt limit, and each one's share ki * int stays within that limit.
    The step is forward Euler over the outer period (``model[M_OUTER_DT]``).

    Each setpoint then moves from its previous value by at most ``model[M_TILT_STEP_MAX]`` per
    outer tick (the ``tilt_rate_limit_deg_s`` option; infinite, i.e. no limit, by default).
    Why: the ESC-driven rotors speed up fast but slow down at only about 140 rad/s^2, so a
    setpoint jump (a trajectory that starts at speed from hover gives ~12 deg at once) leaves
    the rotors above the commanded thrust while the attitude loop swings; under 10 ms of link
    delay that swing pumps the vehicle up by metres (docs/tuning.md).
    """
    ex, ey = ref[R_POS] - meas[0], ref[R_POS + 1] - meas[1]
    ff = model[M_ACC_FF]
    ax = (ff * ref[R_ACC] + g[G_X] * ex + g[G_X + 1] * (ref[R_VEL] - meas[6])
          + g[G_X_KI] * state[O_INT_X])
    ay = (ff * ref[R_ACC + 1] + g[G_Y] * ey + g[G_Y + 1] * (ref[R_VEL + 1] - meas[7])
          + g[G_Y_KI] * state[O_INT_Y])
    grav = model[M_G]
    cap = grav * math.tan(model[M_TILT_MAX])
    norm = math.hypot(ax, ay)
    if norm > cap:
        ax *= cap / norm
        ay *= cap / norm
    else:
        dt = model[M_OUTER_DT]
        state[O_INT_X] = _clamped(state[O_INT_X] + ex * dt, cap, g[G_X_KI])
        state[O_INT_Y] = _clamped(state[O_INT_Y] + ey * dt, cap, g[G_Y_KI])
    cy, sy = math.cos(meas[5]), math.sin(meas[5])
    fwd = cy * ax + sy * ay
    right = -sy * ax + cy * ay
    pitch = math.atan(-fwd / grav)
    roll = math.atan(right * math.cos(pitch) / grav)
    step = model[M_TILT_STEP_MAX]
    state[O_PITCH_SP] = min(max(pitch, state[O_PITCH_SP] - step), state[O_PITCH_SP] + step)
    state[O_ROLL_SP] = min(max(roll, state[O_ROLL_SP] - step), state[O_ROLL_SP] + step)


@kernel
def _clamped(integral: float, cap: float, ki: float) -> float:
    """``integral`` limited so that |ki * integral| <= cap (unchanged when ki is 0)."""
    if ki <= 0.0:
        return 0.0
    limit = cap / ki
    return min(max(integral, -limit), limit)


@kernel
def limit_climb_rate(ref: np.ndarray, z_m: float, state: np.ndarray, model: np.ndarray) -> None:
    """Hold the altitude reference to the vertical speed and acceleration limits, in place (NED).

    The setpoint ``state[O_Z_SP]`` (m) starts at the vehicle's altitude ``z_m`` and follows
    ``ref``'s altitude exactly while that is within ``model[M_CLIMB_STEP_MAX]`` up or
    ``model[M_DESCENT_STEP_MAX]`` down of it per inner tick (``ref`` is then untouched: a
    trajectory within the limits flies as without them). Otherwise it flies towards it as a
    trapezoid: its rate ``state[O_VZ_SP]`` approaches the reference's rate plus
    min(speed limit, sqrt(2 a d)) towards it (d the distance left; within the speed limits) at
    acceleration ``a = model[M_Z_ACCEL_MAX]``, so it brakes at ``a`` to arrive on a resting
    reference at rest; ``ref`` gets that altitude, rate and acceleration. Why: the ESC-driven
    vehicle brakes a climb at only 0.19 g (its thrust floor is 0.81 g), so a raw 2 m step
    climbs it 20 m.
    """
    if state[O_Z_HELD] == 0.0:
        state[O_Z_SP] = z_m
        state[O_VZ_SP] = 0.0
        state[O_Z_HELD] = 1.0
    dz = ref[R_POS + 2] - state[O_Z_SP]
    up, down, dt = model[M_CLIMB_STEP_MAX], model[M_DESCENT_STEP_MAX], model[M_INNER_DT]
    if -up <= dz <= down:
        state[O_Z_SP] = ref[R_POS + 2]
        state[O_VZ_SP] = dz / dt
        return
    accel = model[M_Z_ACCEL_MAX]
    speed = (up if dz < 0.0 else down) / dt  # NED: a climb lowers z
    # close the gap on top of the reference's own rate, so a moving reference is caught
    wanted = ref[R_VEL + 2] + math.copysign(min(speed, math.sqrt(2.0 * accel * abs(dz))), dz)
    wanted = min(max(wanted, -up / dt), down / dt)
    change = min(max(wanted - state[O_VZ_SP], -accel * dt), accel * dt)
    state[O_VZ_SP] += change
    state[O_Z_SP] += state[O_VZ_SP] * dt
    ref[R_POS + 2] = state[O_Z_SP]
    ref[R_VEL + 2] = state[O_VZ_SP]
    ref[R_ACC + 2] = change / dt if accel < math.inf else 0.0  # no feed-forward of a jump


@kernel
def limit_horizontal_speed(ref: np.ndarray, x_m: float, y_m: float, state: np.ndarray,
                           model: np.ndarray) -> None:
    """Hold the horizontal position reference to the speed and acceleration limits, in place.

    The 2-D counterpart of ``limit_climb_rate``, run once per outer tick (NED x, y in m). The
    setpoint ``state[O_X_SP], state[O_Y_SP]`` starts at the vehicle's position and follows the
    reference exactly while that is within ``model[M_XY_STEP_MAX]`` of it (``ref`` is then
    untouched); otherwise it flies straight towards it: its velocity approaches the
    reference's velocity plus min(speed limit, sqrt(2 a d)) along the line to it (d the
    distance left, the sum within the speed limit) at acceleration ``a =
    model[M_XY_ACCEL_MAX]`` (PX4's ``MPC_XY_VEL_MAX`` and ``MPC_ACC_HOR``), so it brakes at
    ``a`` onto a resting reference. ``ref`` gets that position, velocity and acceleration; the
    position loop's derivative term then feeds the velocity forward. Why: a PID loop flying a
    raw position step winds its integral up while it lags the jump and overshoots by most of
    the step (70-90 % for 0.5 m on the ESC vehicle).
    """
    if state[O_XY_HELD] == 0.0:
        state[O_X_SP], state[O_Y_SP] = x_m, y_m
        state[O_VX_SP], state[O_VY_SP] = 0.0, 0.0
        state[O_XY_HELD] = 1.0
    dx, dy = ref[R_POS] - state[O_X_SP], ref[R_POS + 1] - state[O_Y_SP]
    distance = math.hypot(dx, dy)
    step, dt = model[M_XY_STEP_MAX], model[M_OUTER_DT]
    if distance <= step:
        state[O_X_SP], state[O_Y_SP] = ref[R_POS], ref[R_POS + 1]
        state[O_VX_SP], state[O_VY_SP] = dx / dt, dy / dt
        return
    accel, speed = model[M_XY_ACCEL_MAX], step / dt
    closing = min(speed, math.sqrt(2.0 * accel * distance)) / distance
    wx, wy = ref[R_VEL] + closing * dx, ref[R_VEL + 1] + closing * dy
    norm = math.hypot(wx, wy)
    if norm > speed:
        wx, wy = wx * speed / norm, wy * speed / norm
    cx, cy = wx - state[O_VX_SP], wy - state[O_VY_SP]
    change = math.hypot(cx, cy)
    if change > accel * dt:
        cx, cy = cx * accel * dt / change, cy * accel * dt / change
    state[O_VX_SP] += cx
    state[O_VY_SP] += cy
    state[O_X_SP] += state[O_VX_SP] * dt
    state[O_Y_SP] += state[O_VY_SP] * dt
    ref[R_POS], ref[R_POS + 1] = state[O_X_SP], state[O_Y_SP]
    ref[R_VEL], ref[R_VEL + 1] = state[O_VX_SP], state[O_VY_SP]
    if accel < math.inf:  # no feed-forward of a jump
        ref[R_ACC], ref[R_ACC + 1] = cx / dt, cy / dt
    else:
        ref[R_ACC], ref[R_ACC + 1] = 0.0, 0.0
