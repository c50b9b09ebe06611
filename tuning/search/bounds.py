"""Search boxes from the vehicle: the gains whose closed-loop poles the vehicle can follow.

The paper searches every gain in [0, 100] (``paper`` bounds). On the ideal actuator that box
is mostly stable; through the ESCs and BLDC motors it is not: under 10 ms of link delay stable
PD roll gains fill about 0.05 % of it (docs/tuning.md), so a search drawn uniformly in it
finds nothing. The ``vehicle`` bounds are the box a control engineer would draw instead: each
loop linearised about hover, inside the sliding layer for SMC, has every closed-loop pole no
faster than a ceiling ``p`` (rad/s, ``POLE_CEILING_RAD_S``), and each gain ranges from 0 to
the value it takes when all poles sit at ``-p``:

    PD attitude (torque input, inertia I):  I e'' + kd e' + kp e = 0   kp <= I p^2,  kd <= 2 I p
    PD altitude (mass m): the same with m
    SMC (surface S = k1 e + e', layer width B):  (s + k1)(s + k2 / B) = 0   k1 <= p,  k2 <= B p
    BSC:  s^2 + (c1 + c2) s + (1 + c1 c2) = 0, poles about -c1, -c2     c1, c2 <= p
    position PID (an acceleration law):  s^3 + kd s^2 + kp s + ki = 0   kd <= 3 p, kp <= 3 p^2,
                                                                          ki <= p^3

The ceilings come from the vehicle as built: the ESC-driven rotors slow down at only about
140 rad/s^2 and the link may add 10 ms each way, so roll and pitch poles much beyond
10 rad/s cannot be followed, and each outer loop must stay a few times slower than the loop it
commands. They were set on the design point (below) of the trajectory starts under 10 ms,
varying one loop's pole at a time (J of the study's objective, the others at the design
point; docs/tuning.md has the table): a roll and pitch double pole is good from 7.5 to
10 rad/s, rings at 12.5 (J x60) and diverges at 15; the position loop's triple pole is good up
to 1.5 rad/s and rings at 2 (its velocity gain 3 p then nears the attitude bandwidth); yaw and
altitude are flat from 2.5 to 10 rad/s. So each box reaches past the good region, as a search
box must, without being mostly unstable.

``design_point`` is the box's centre in pole terms: every pole at ``-p / 2`` (a critically
damped loop at half the ceiling). It is what a loop flies while the tuner has not reached it
yet (stages run roll, pitch, yaw, altitude, position); with ``--start bounds`` it is never a
member of a population, so no gain of the tuner's result is it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from autopilot.control.gains import INNER_LOOPS, POSITION_LOOPS, Gains
from autopilot.model import VehicleModel

#: Fastest closed-loop pole (rad/s) of each loop of the vehicle as built.
POLE_CEILING_RAD_S = {"roll": 20.0, "pitch": 20.0, "yaw": 10.0, "altitude": 10.0, "position": 3.0}
#: Boundary-layer width of SMC on the vehicle (rad/s or m/s, units of S): a narrower layer
#: caps the correction (k2 / B) and chatters the ESCs.
SMC_BOUNDARY = 2.0
BOUNDS = ("paper", "vehicle")
_AXIS = {"roll": 0, "rp": 0, "pitch": 1, "yaw": 2}


def _pole_gains(controller: str, section: str, model: VehicleModel, p: float,
                boundary: float) -> dict[str, float]:
    """Every gain of ``section`` (``roll`` ... ``altitude``, ``x``, ``y``) with all its
    closed-loop poles at ``-p``."""
    if section in ("x", "y", "xy"):
        return {"kp": 3.0 * p * p, "kd": 3.0 * p, "ki": p ** 3}
    if controller == "pd":
        scale = model.mass_kg if section == "altitude" else model.inertia_kg_m2[_AXIS[section]]
        return {"kp": scale * p * p, "kd": 2.0 * scale * p}
    if controller == "smc":
        return {"k1": p, "k2": boundary * p}
    if controller == "bsc":
        return {"c1": p, "c2": p}
    raise ValueError(f"no vehicle bounds for controller {controller!r}")


def _loop_of(section: str) -> str:
    return {"x": "position", "y": "position", "xy": "position", "rp": "roll"}.get(section,
                                                                                  section)


def vehicle_box(controller: str, names: list[str], model: VehicleModel,
                boundary: float = SMC_BOUNDARY) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the ``vehicle`` bounds for the variables ``names`` (``section.gain``,
    ``rp`` for a variable of roll and pitch, ``xy`` of x and y):
    0 to each gain with every pole of its loop at the loop's ceiling."""
    upper = []
    for name in names:
        section, gain = name.split(".")
        ceiling = POLE_CEILING_RAD_S[_loop_of(section)]
        upper.append(_pole_gains(controller, section, model, ceiling, boundary)[gain])
    return np.zeros(len(names)), np.array(upper)


def design_point(base: Gains, model: VehicleModel, boundary: float = SMC_BOUNDARY) -> Gains:
    """``base`` (its options) with every loop's gains at the box's centre in pole terms: all
    poles at half the loop's ceiling; SMC's layers ``boundary`` wide."""
    changes = {}
    for section in INNER_LOOPS + POSITION_LOOPS:
        p = POLE_CEILING_RAD_S[_loop_of(section)] / 2.0
        values = _pole_gains(base.controller, section, model, p, boundary)
        if base.controller == "smc" and section in INNER_LOOPS:
            values["boundary"] = boundary
        changes[section] = dataclasses.replace(getattr(base, section), **values)
    return dataclasses.replace(base, **changes)
