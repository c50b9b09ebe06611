"""Newton-Euler rigid-body dynamics of the quadrotor (paper §2.2, full nonlinear form).

    p_dot     = v                                              (earth NED)
    v_dot     = g e3 - (U1 / m) R(q) e3 + (F_wind - c_drag v) / m
    q_dot     = 1/2 q (x) (0, omega)
    J omega_dot = tau - omega x J omega + Jr Omega_r (-q, p, 0) + M_wind

with the rotor inputs of eq. (6)-(8) as printed, rotor order 1 front, 2 right, 3 back, 4 left:
U1 = CT sum Omega_i^2, tau = (l CT (Omega4^2 - Omega2^2), l CT (Omega1^2 - Omega3^2),
CD (Omega1^2 - Omega2^2 + Omega3^2 - Omega4^2)), Omega_r = -Omega1 + Omega2 - Omega3 + Omega4.
Rotor thrust and drag scale as Omega |Omega|, which is Omega^2 for the forward-spinning rotors
of the ESC path and lets the ideal actuator model reversible rotors. The gyroscopic torque is
-omega x (Jr Omega_r e3), the rotor term of eq. (7). The paper's eq. (4)
also lists a bare (0, 0, Jr Omega_r) term that is not a torque (its units are angular momentum);
it is left out. Small-angle simplifications of eq. (7) and (9) are not used here.
"""

from __future__ import annotations

import numpy as np
from link.jit import kernel

from plant.airframe import P_ARM, P_CD, P_CT, P_DRAG, P_G, P_IX, P_IY, P_IZ, P_JR, P_MASS


@kernel
def body_derivative(x: np.ndarray, speed: np.ndarray, wind: np.ndarray, p: np.ndarray,
                    dx: np.ndarray) -> None:
    """Write d/dt of the 13 body states ``x[0:13]`` into ``dx[0:13]``.

    ``speed``: rotor speeds Omega_1..4 in rad/s; ``wind``: force (N, earth NED) then moment
    (N m, body FRD); ``p``: packed airframe (``plant.airframe.pack``).
    """
    ct, l = p[P_CT], p[P_ARM]
    # Omega |Omega|: a rotor spun backwards (only the ideal actuator can) pushes backwards
    s1, s2 = speed[0] * abs(speed[0]), speed[1] * abs(speed[1])
    s3, s4 = speed[2] * abs(speed[2]), speed[3] * abs(speed[3])
    u1 = ct * (s1 + s2 + s3 + s4)
    tau_x = l * ct * (s4 - s2)
    tau_y = l * ct * (s1 - s3)
    tau_z = p[P_CD] * (s1 - s2 + s3 - s4)
    h_rotor = p[P_JR] * (-speed[0] + speed[1] - speed[2] + speed[3])

    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    m = p[P_MASS]
    # third column of R(q): the body z axis in NED
    r13 = 2.0 * (qx * qz + qw * qy)
    r23 = 2.0 * (qy * qz - qw * qx)
    r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
    c = p[P_DRAG]
    dx[0], dx[1], dx[2] = x[3], x[4], x[5]
    dx[3] = (-u1 * r13 + wind[0] - c * x[3]) / m
    dx[4] = (-u1 * r23 + wind[1] - c * x[4]) / m
    dx[5] = p[P_G] + (-u1 * r33 + wind[2] - c * x[5]) / m

    dx[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dx[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dx[8] = 0.5 * (qw * wy - qx * wz + qz * wx)
    dx[9] = 0.5 * (qw * wz + qx * wy - qy * wx)

    ix, iy, iz = p[P_IX], p[P_IY], p[P_IZ]
    dx[10] = (tau_x - (iz - iy) * wy * wz - h_rotor * wy + wind[3]) / ix
    dx[11] = (tau_y - (ix - iz) * wz * wx + h_rotor * wx + wind[4]) / iy
    dx[12] = (tau_z - (iy - ix) * wx * wy + wind[5]) / iz
