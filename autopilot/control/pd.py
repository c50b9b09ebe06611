"""PD inner loop (paper eq. 21) with hover feed-forward and tilt compensation on altitude.

Registers the ``pd`` controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.control.inner import MIN_TILT_COS
from autopilot.control.layout import (G_ALT, G_PITCH, G_ROLL, G_YAW, M_ACC_FF, M_ATT_SCALE, M_G,
                                      M_MASS)
from autopilot.control.registration import Controller, gain
from link.jit import kernel


@dataclass(frozen=True)
class PdLoop:
    """Proportional gain ``kp`` and derivative gain ``kd`` of one PD loop (Table 10)."""

    kp: float = gain(unit="N m/rad", altitude_unit="N/m", force_times_arm_unit="N/rad",
                     doc="proportional gain on the error")
    kd: float = gain(unit="N m s/rad", altitude_unit="N s/m", force_times_arm_unit="N s/rad",
                     doc="derivative gain on the error rate")


@kernel
def pd_law(meas: np.ndarray, e: np.ndarray, de: np.ndarray, acc_ref: np.ndarray,
           g: np.ndarray, model: np.ndarray, out: np.ndarray) -> None:
    """U = (U1, tau_phi, tau_theta, tau_psi) of the PD laws, eq. (21), NED.

    U1 = (m (g - w z_dd_d) - kp_z e_z - kd_z de_z) / (cos phi cos theta), e_z = z_d - z. This
    is eq. (21a), ``kp (z - z_d) + kd (dz - dz_d)``, plus the hover feed-forward, the
    reference's acceleration with weight w (the ``acceleration_feedforward`` option, 0 by
    default: the print has none) and tilt compensation.
    tau = s (kp e + kd de) for roll, pitch (s = 1 when U2, U3 are torques, s = l when they are
    force differences acting through the arm) and tau_psi = kp e + kd de. The print's (21b-d)
    use (phi - phi_d): with the positive input gains of eq. (7) that sign is destabilizing; it
    is the error convention of (21a) carried over, and is flipped here.
    """
    tilt = max(MIN_TILT_COS, math.cos(meas[3]) * math.cos(meas[4]))
    weight = model[M_MASS] * (model[M_G] - model[M_ACC_FF] * acc_ref[0])
    out[0] = (weight - g[G_ALT] * e[0] - g[G_ALT + 1] * de[0]) / tilt
    s = model[M_ATT_SCALE]
    out[1] = s * (g[G_ROLL] * e[1] + g[G_ROLL + 1] * de[1])
    out[2] = s * (g[G_PITCH] * e[2] + g[G_PITCH + 1] * de[2])
    out[3] = g[G_YAW] * e[3] + g[G_YAW + 1] * de[3]


CONTROLLER = Controller(name="pd", title="PD", loop=PdLoop, law=pd_law, default_preset="pd-ga",
                        vehicle_preset="pd-esc-pso")
