"""The vehicle bounds and their design point, checked against the closed-loop poles: the roots
of each loop's linearised characteristic polynomial (numpy's ``roots``, written out here from
the control laws' docstrings, not from ``tuning.search.bounds``)."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.control.gains import load_gains
from autopilot.model import load_model
from tuning.search.bounds import POLE_CEILING_RAD_S, SMC_BOUNDARY, design_point, vehicle_box

MODEL = load_model()
AXIS = {"roll": 0, "pitch": 1, "yaw": 2}


def poles(controller: str, section: str, gains: dict[str, float]) -> np.ndarray:
    """Closed-loop poles of one loop about hover (SMC inside its layer)."""
    if section in ("x", "y"):  # acceleration PID: s^3 + kd s^2 + kp s + ki
        return np.roots([1.0, gains["kd"], gains["kp"], gains["ki"]])
    if controller == "pd":  # I s^2 + kd s + kp (m for altitude)
        scale = MODEL.mass_kg if section == "altitude" else MODEL.inertia_kg_m2[AXIS[section]]
        return np.roots([scale, gains["kd"], gains["kp"]])
    if controller == "smc":  # e'' + (k1 + k2 / B) e' + k1 k2 / B e = 0
        b = gains["boundary"]
        return np.roots([1.0, gains["k1"] + gains["k2"] / b, gains["k1"] * gains["k2"] / b])
    return np.roots([1.0, gains["c1"] + gains["c2"], 1.0 + gains["c1"] * gains["c2"]])  # bsc


@pytest.mark.parametrize("controller", ["pd", "smc", "bsc"])
@pytest.mark.parametrize("section", ["roll", "pitch", "yaw", "altitude", "x"])
def test_the_design_point_puts_every_pole_at_half_the_ceiling(controller, section):
    gains = design_point(load_gains(f"{controller}-ga"), MODEL)
    loop = getattr(gains, section)
    values = {k: getattr(loop, k) for k in ("kp", "kd", "ki", "k1", "k2", "c1", "c2", "boundary")
              if hasattr(loop, k)}
    if controller == "smc" and section != "x":
        assert values["boundary"] == SMC_BOUNDARY
    half = POLE_CEILING_RAD_S["position" if section == "x" else section] / 2
    got = poles(controller, section, values)
    # BSC's 1 + c1 c2 moves its double pole off -c off by a little: within 1/c of it
    tolerance = 2.0 / half if controller == "bsc" and section != "x" else 1e-4 * half
    np.testing.assert_allclose(got.real, -half, atol=tolerance)
    assert np.all(got.real < 0)


@pytest.mark.parametrize("controller", ["pd", "smc", "bsc"])
def test_the_box_reaches_the_ceiling_and_no_further(controller):
    names = ["roll.kp", "roll.kd"] if controller == "pd" else (
        ["roll.k1", "roll.k2"] if controller == "smc" else ["roll.c1", "roll.c2"])
    lower, upper = vehicle_box(controller, names, MODEL)
    assert np.all(lower == 0)
    values = dict(zip([n.split(".")[1] for n in names], upper))
    values["boundary"] = SMC_BOUNDARY
    fastest = np.abs(poles(controller, "roll", values)).max()
    assert fastest == pytest.approx(POLE_CEILING_RAD_S["roll"], rel=0.01)
    lower, upper = vehicle_box(controller, ["x.kp", "x.kd", "x.ki"], MODEL)
    np.testing.assert_allclose(np.roots([1.0, upper[1], upper[0], upper[2]]),
                               -POLE_CEILING_RAD_S["position"], atol=1e-3)
