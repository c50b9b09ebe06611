"""What ``quadsitl tune`` does by default for the actuator chosen.

With the ideal actuator (or each scenario's own) the defaults are the paper's procedure: each
loop on its step, every gain in [0, 100], J the loop's term of eq. (56), Table 3's options.

With ``--actuator esc`` they are what the vehicle as built needs (docs/tuning.md, "Tuning for
the vehicle as built" says why each one):

- every loop tuned on the two trajectory starts (``helix-start-esc``, ``triangle-start-esc``:
  the first 20 s from hover in the paper's gusty wind) under 10 ms one way with 1 ms jitter
  and 5 % loss each way, by an autopilot whose model underestimates the mass and the inertias
  by 30 % (the corner of model error where every model-based law gives least), J the worst of
  those flights;
- J the ``vehicle`` objective: eq. (56) over every loop plus the rotors' time at their speed
  limits plus the NRMSE of x, y and z summed;
- the ``vehicle`` bounds (``tuning.search.bounds``), the position loop's integral gain searched
  too and one set of position gains for x and y, and the vehicle's autopilot options
  (``VEHICLE_OPTIONS``);
- the stages roll (with pitch), yaw, position, then altitude;
- each trial's five best candidates flown on the full ``helix-esc`` and ``triangle-esc`` over
  three link realizations and on the perfect link, on the nominal model, the stage's gains the best of them by the reports' figure (the worst axis's NRMSE); at
  most 20 candidates per stage (with ten trials, each one's two best); a candidate that
  falls below 95 % goodness on an axis of ``helix-esc`` in a cell of the 3 x 3 grid of
  believed mass and inertia (0.7, 1, 1.3 each) loses to every one that keeps it;
- a budget (300 evaluations per stage) and a population (30) with which a single trial of
  every controller and algorithm found gains that fly both tracks (docs/tuning.md).

A flag given on the command line always wins over these.
"""

from __future__ import annotations

#: The autopilot options of the vehicle as built (``autopilot.control.options.Options``):
#: the airframe's rotor limits with the air-mode mixer, PX4-like limits on the position and
#: altitude setpoints and the tilt rate, the derived SMC and BSC laws (Options' defaults).
VEHICLE_OPTIONS = {
    "inner_rate_hz": 500.0, "outer_rate_hz": 100.0, "tilt_limit_deg": 35.0,
    "attitude_input": "torque", "saturation": "airframe", "max_thrust_to_weight": 2.0,
    "mixer": "airmode", "tilt_rate_limit_deg_s": 90.0, "climb_rate_max_m_s": 1.0,
    "descent_rate_max_m_s": 0.5, "vertical_accel_max_m_s2": 1.0,
    "horizontal_speed_max_m_s": 3.0, "horizontal_accel_max_m_s2": 1.0,
}

TRAJECTORY_STARTS = "helix-start-esc,triangle-start-esc"
_LOOPS = ("roll", "pitch", "yaw", "altitude", "position")

#: ``TuneConfig`` values by ``actuator``, where they differ from the dataclass's defaults.
ACTUATOR_DEFAULTS: dict[str, dict[str, object]] = {
    "esc": {
        "scenarios": tuple(f"{loop}={TRAJECTORY_STARTS}" for loop in _LOOPS),
        "delays_s": (0.01,), "jitter_s": 0.001, "losses": (0.05,), "combine": "worst",
        "mass_scales": (0.7,), "inertia_scales": (0.7,),
        "objective": "vehicle", "bounds": "vehicle", "integral": True,
        "symmetric": True,
        "validate": ("helix-esc", "triangle-esc"), "validate_links": 3, "validate_top": 5,
        "validate_max": 20,
        "validate_objective": "nrmse", "validate_floor_pct": 95.0,
        "validate_mass_scales": (0.7, 1.0, 1.3), "validate_inertia_scales": (0.7, 1.0, 1.3),
        "budget": 300, "population": 30,
    },
}


def actuator_defaults(actuator: str) -> dict[str, object]:
    """The ``TuneConfig`` values ``actuator`` changes from the dataclass's defaults."""
    return dict(ACTUATOR_DEFAULTS.get(actuator, {}))
