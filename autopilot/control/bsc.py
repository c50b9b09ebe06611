"""Backstepping inner loop (paper eq. 35-50), corrected for this plant's conventions.

Registers the ``bsc`` controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from link.jit import kernel

from autopilot.control.inner import invert_model
from autopilot.control.layout import M_BSC_PRINTED
from autopilot.control.registration import Controller, gain


@dataclass(frozen=True)
class BscLoop:
    """Backstepping gains ``c1`` (first error) and ``c2`` (second error) of one loop (the
    paper's Table 11 in its paper reading, where Tables 11 and 12 trade places:
    docs/paper-reproduction.md)."""

    c1: float = gain(unit="1/s", doc="first-error gain, virtual rate dr + c1 e")
    c2: float = gain(unit="1/s", doc="second-error gain; the law's bare L1 term carries an "
                                     "implied 1/s^2, error polynomial s^2 + (c1+c2) s + 1 + c1 c2")


@kernel
def bsc_law(meas: np.ndarray, e: np.ndarray, de: np.ndarray, acc_ref: np.ndarray,
            g: np.ndarray, model: np.ndarray, out: np.ndarray) -> None:
    """U of the backstepping laws (eq. 35-50) for altitude, roll, pitch, yaw (``gains.INNER_LOOPS``).

    Per loop with gains (c1, c2): tracking error L1 = e = r - y, V1 = L1^2 / 2. The virtual
    rate ``dy_des = dr + c1 L1`` gives the second error L2 = dy_des - dy = de + c1 L1, so
    dL1/dt = L2 - c1 L1. With V2 = V1 + L2^2 / 2 and the commanded acceleration
    ``w = r_dd + c1 de + L1 + c2 L2``, dV2/dt = -c1 L1^2 - c2 L2^2 < 0; the error obeys
    L1_dd + (c1 + c2) L1_d + (1 + c1 c2) L1 = 0. U inverts the model.

    In NED the altitude law is U1 = m (g - z_dd_d - c1 de - L1 - c2 L2) / (c phi c theta).

    Differences from the print: (42) defines L2 = dL1 - c1 L1, for which (43) does not follow;
    (48)-(50) subtract c2 times the second error where the Lyapunov step adds it; (47) has the
    signs of L1, c1 dL1 and z_dd_d flipped for the NED model (36) of the same section, and
    taken literally with (42) gives the error polynomial s^2 + (c2 - c1) s - (1 + c1 c2),
    unstable; (50) uses L6 where the yaw error L8 belongs. The paper's BSC rows come from this
    law with the printed b factors of eq. (34) (the ``input_factors`` option). The
    ``bsc_second_error`` option ``printed`` flies (42) and (47)-(50) as printed instead:
    L2 = de - c1 e and ``w = r_dd + e + c1 de - c2 L2``.
    """
    printed = model[M_BSC_PRINTED] != 0.0
    for i in range(4):
        c1, c2 = g[2 * i], g[2 * i + 1]
        if printed:
            out[i] = acc_ref[i] + e[i] + c1 * de[i] - c2 * (de[i] - c1 * e[i])
        else:
            out[i] = acc_ref[i] + c1 * de[i] + e[i] + c2 * (de[i] + c1 * e[i])
    invert_model(meas, out, model, out)


CONTROLLER = Controller(name="bsc", title="backstepping", loop=BscLoop, law=bsc_law,
                        default_preset="bsc-ga",
                        vehicle_preset="bsc-esc-pso")
