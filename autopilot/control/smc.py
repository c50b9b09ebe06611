"""Sliding-mode inner loop (paper eq. 22-34), corrected for this plant's conventions.

Registers the ``smc`` controller; its loops have an extra setting, the boundary-layer width.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from link.jit import kernel

from autopilot.control.inner import invert_model
from autopilot.control.layout import G_BOUNDARY, M_SMC_PRINTED
from autopilot.control.registration import Controller, gain


@dataclass(frozen=True)
class SmcLoop:
    """Sliding surface slope ``k1``, switching gain ``k2``, boundary-layer width ``boundary``.

    ``boundary`` is in the units of the surface S = k1 e + de/dt (rad/s or m/s); 0 is the pure
    sign function of eq. (28).
    """

    k1: float = gain(unit="1/s", doc="sliding-surface slope, S = k1 e + de/dt")
    k2: float = gain(unit="rad/s^2", altitude_unit="m/s^2",
                     doc="switching gain: it multiplies the normalized sat(S / BND) "
                         "(-1..1), so it is the switching acceleration itself")
    boundary: float = gain(tag="BND", default=0.0, unit="rad/s", altitude_unit="m/s",
                           doc="boundary-layer width in units of S (0: the pure sign of eq. 28)")


@kernel
def switching(s: float, width: float) -> float:
    """sign(s) of eq. (28) for width 0, else the boundary-layer saturation sat(s / width)."""
    if width <= 0.0:
        return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    return min(1.0, max(-1.0, s / width))


@kernel
def smc_law(meas: np.ndarray, e: np.ndarray, de: np.ndarray, acc_ref: np.ndarray,
            g: np.ndarray, model: np.ndarray, out: np.ndarray) -> None:
    """U of the sliding-mode laws for altitude, roll, pitch, yaw (loop order of ``gains.INNER_LOOPS``).

    Per loop with gains (k1, k2) and boundary width Phi: surface S = k1 e + de (eq. 24),
    reaching law dS/dt = -k2 sat(S / Phi) (the constant-rate law behind eq. 30-33), so
    V = S^2 / 2 has dV/dt = -k2 |S| outside the layer. With dS/dt = k1 de + r_dd - y_dd the
    commanded acceleration is ``w = r_dd + k1 de + k2 sat(S / Phi)`` and U inverts the model.

    Differences from the print: (30) has ``+k2 sign(S)`` where NED needs ``-k2 sign(S)``
    (U1 = m (g - z_dd_d - k1 de - k2 sat) / (c phi c theta)); (31)-(33) have ``+k1 dphi`` where
    the surface needs ``-k1 dphi = +k1 de``; (32) and (33) switch on S_phi instead of S_theta,
    S_psi; (27) and (29) mix up the indices of k1, k2 with an extra -k2 S term that the final
    laws (30)-(33) do not contain and Table 11 has no gain for.

    With the ``printed`` rate term (``model[M_SMC_PRINTED]``) the law is (31)-(33) as printed,
    each on its own surface, for all four loops: ``w = k1 y' + k2 sat(S / Phi)`` with the
    measured rate y' (NED z' for altitude, the Euler rates for the angles). Inside the layer a
    step then obeys e'' + (k2 / Phi - k1) e' + (k1 k2 / Phi) e = 0: stable for k2 > k1 Phi, as
    every loop of the gains that fly the paper's SMC rows (printed as Table 12) has it.
    """
    printed = model[M_SMC_PRINTED] != 0.0
    for i in range(4):
        k1, k2 = g[2 * i], g[2 * i + 1]
        surface = k1 * e[i] + de[i]
        if printed:
            out[i] = k1 * meas[8 + i] + k2 * switching(surface, g[G_BOUNDARY + i])
        else:
            out[i] = acc_ref[i] + k1 * de[i] + k2 * switching(surface, g[G_BOUNDARY + i])
    invert_model(meas, out, model, out)


CONTROLLER = Controller(name="smc", title="sliding mode", loop=SmcLoop, law=smc_law,
                        default_preset="smc-ga",
                        vehicle_preset="smc-esc-pso")
