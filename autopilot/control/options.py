"""The ``options`` section of a gain file: loop rates, limits and the readings of the paper."""

from __future__ import annotations

from dataclasses import dataclass, field

from link.config import limits


@dataclass(frozen=True)
class Options:
    """Rates, limits and modelling readings of the autopilot.

    ``attitude_input``: ``torque`` - the attitude laws' U2..U4 are body torques (N m);
    ``force_times_arm`` - U2, U3 are rotor force differences (N) that act through the arm, as
    eq. (7) prints. Only PD is affected: SMC and BSC invert their model either way.
    ``input_factors``: ``exact`` - the SMC and BSC laws invert the model (15) exactly;
    ``printed`` - they divide by b1 = l/Ix, b2 = l/Iy, b3 = 1/Iz of eq. (34) as (31)-(33) and
    (48)-(50) print, flown by a plant that takes U2-U4 as torques: roll and pitch then answer
    1/l (4.4 for the ST-450) times harder than the law designs, yaw exactly. The paper's SMC and
    BSC step rows come from this reading (docs/paper-reproduction.md).
    ``smc_rate_term``: ``derived`` - the sliding-mode law of ``autopilot.control.smc``;
    ``printed`` - (30)-(33) as printed: the commanded acceleration ``k1 y' + k2 sat(S / BND)``
    with the measured rate y' (a positive rate feedback that the surface's own damping, k2 > k1,
    outweighs) and no reference acceleration.
    ``bsc_second_error``: ``derived`` - the backstepping law of ``autopilot.control.bsc``;
    ``printed`` - the second error of eq. (42), L2 = L1' - c1 L1, in (47)-(50) as printed:
    ``w = r_dd + (1 + c1 c2) e + (c1 - c2) e'`` (unstable for c2 > c1).
    ``law_angle_unit``: ``rad`` - the laws read angle errors in radians; ``deg`` - the roll,
    pitch and yaw errors and their rates reach the laws in degrees (their output still read in
    SI units), a reading the search of ``bench/paper_readings.py`` tries.
    ``saturation``: ``airframe`` - eq. (17)-(18) with limits from the rotor-speed range of the
    running ESC and the rotor-speed range kept by the ``mixer``; ``thrust`` - only
    0 <= U1 <= ``max_thrust_to_weight`` m g, torques unbounded, and rotor speeds unbounded and
    reversible (only the ideal actuator can fly that). ``thrust`` with a thrust-to-weight of 2
    is the reading that reproduces the paper's step tables (docs/paper-reproduction.md).
    ``mixer`` (``airframe`` saturation only; ``thrust`` never clips): what gives way when a
    rotor would leave its speed range (``autopilot.control.mixer.mix``). ``priority``: at the
    top the collective is lowered, at the bottom roll and pitch shrink (thrust is never raised,
    PX4's air mode off), yaw gets what is left; ``airmode``: roll and pitch are kept whole and
    the collective moves either way to make room (PX4's ``MC_AIRMODE`` roll/pitch), yaw still
    gets what is left. Air mode keeps attitude authority at low thrust, which the ESC-driven
    vehicle needs (its rotors slow down at only about 140 rad/s^2 near hover); ``priority`` is
    the default because it never raises the thrust above the command (the safe choice on the
    ground, as PX4's default).
    ``tilt_rate_limit_deg_s``: the fastest the position loop may move its roll and pitch
    setpoints, deg/s; 0 (the default, the paper's loop) means no limit.
    ``climb_rate_max_m_s``, ``descent_rate_max_m_s``: the fastest the altitude setpoint the
    inner loop flies may rise or sink (PX4's ``MPC_Z_VEL_MAX_UP`` / ``_DN``); a reference
    that moves faster (a step) is followed at that speed, speeding up and braking at
    ``vertical_accel_max_m_s2`` (PX4's ``MPC_ACC_UP_MAX`` / ``_DOWN_MAX``). 0 (the defaults)
    means no limit.
    ``horizontal_speed_max_m_s``, ``horizontal_accel_max_m_s2``: the same for the horizontal
    position setpoint of the position loop (PX4's ``MPC_XY_VEL_MAX`` and ``MPC_ACC_HOR``): a
    reference that jumps (a position step, a new waypoint) is approached in a straight line at
    that speed and acceleration; one that moves within the speed limit is flown untouched.
    ``acceleration_feedforward``: the weight (0..1) with which the reference's acceleration is
    added to the commanded acceleration of the position loop and of PD's altitude loop (SMC
    and BSC always carry it: their laws contain r_dd). 0 (the default) is the paper's eq.
    (21) and (51)-(52); 1 is PX4's position control, which flies a jerk-limited setpoint with
    its velocity and acceleration fed forward (the ground-station vehicle's default).
    """

    inner_rate_hz: float = field(default=500.0, metadata=limits(gt=0))
    outer_rate_hz: float = field(default=100.0, metadata=limits(gt=0))
    tilt_limit_deg: float = field(default=35.0, metadata=limits(gt=0, lt=90))
    attitude_input: str = field(default="torque", metadata=limits(choices=("torque", "force_times_arm")))
    input_factors: str = field(default="exact", metadata=limits(choices=("exact", "printed")))
    smc_rate_term: str = field(default="derived", metadata=limits(choices=("derived", "printed")))
    bsc_second_error: str = field(default="derived",
                                  metadata=limits(choices=("derived", "printed")))
    law_angle_unit: str = field(default="rad", metadata=limits(choices=("rad", "deg")))
    saturation: str = field(default="airframe", metadata=limits(choices=("airframe", "thrust")))
    max_thrust_to_weight: float = field(default=2.0, metadata=limits(gt=1))
    mixer: str = field(default="priority", metadata=limits(choices=("priority", "airmode")))
    tilt_rate_limit_deg_s: float = field(default=0.0, metadata=limits(ge=0))
    climb_rate_max_m_s: float = field(default=0.0, metadata=limits(ge=0))
    descent_rate_max_m_s: float = field(default=0.0, metadata=limits(ge=0))
    vertical_accel_max_m_s2: float = field(default=0.0, metadata=limits(ge=0))
    horizontal_speed_max_m_s: float = field(default=0.0, metadata=limits(ge=0))
    horizontal_accel_max_m_s2: float = field(default=0.0, metadata=limits(ge=0))
    acceleration_feedforward: float = field(default=0.0, metadata=limits(ge=0, le=1))
