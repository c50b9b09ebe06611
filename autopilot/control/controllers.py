"""One control tick for a batch of vehicles: measurement, outer loop, inner law, saturation, mixer."""

from __future__ import annotations

import numpy as np
from link.jit import kernel

from autopilot.control.bsc import bsc_law
from autopilot.control.inner import PD, SMC, loop_errors, measurement
from autopilot.control.mixer import mix, saturate
from autopilot.control.layout import N_MEAS, N_REF, R_EUL, R_EUL_ACC, R_EUL_RATE
from autopilot.control.outer import position_law
from autopilot.control.pd import pd_law
from autopilot.control.smc import smc_law


@kernel
def control_batch(kind: int, odom: np.ndarray, ref: np.ndarray, gains: np.ndarray,
                  model: np.ndarray, run_outer: bool, position_control: bool,
                  attitude_sp: np.ndarray, u_out: np.ndarray, command_out: np.ndarray) -> None:
    """Compute virtual inputs ``u_out`` (N, 4) and motor commands ``command_out`` (N, 4).

    ``odom`` (N, 13) and ``ref`` (N, 18) as in ``autopilot.model``; ``gains`` (N, 16). With
    ``position_control`` the roll/pitch references come from the outer loop, recomputed when
    ``run_outer`` and held in ``attitude_sp`` (N, 2) between outer ticks.
    """
    meas = np.empty(N_MEAS)
    r = np.empty(N_REF)
    e, de, acc = np.empty(4), np.empty(4), np.empty(4)
    for n in range(odom.shape[0]):
        measurement(odom[n], meas)
        r[:] = ref[n]
        if position_control:
            if run_outer:
                attitude_sp[n, 0], attitude_sp[n, 1] = position_law(meas, r, gains[n], model)
            for i in range(2):
                r[R_EUL + i] = attitude_sp[n, i]
                r[R_EUL_RATE + i] = 0.0
                r[R_EUL_ACC + i] = 0.0
        loop_errors(meas, r, e, de, acc)
        u = u_out[n]
        if kind == PD:
            pd_law(meas, e, de, acc, gains[n], model, u)
        elif kind == SMC:
            smc_law(meas, e, de, acc, gains[n], model, u)
        else:
            bsc_law(meas, e, de, acc, gains[n], model, u)
        saturate(u, model)
        mix(u, model, command_out[n])
