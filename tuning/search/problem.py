"""The tuning problem: which gains a loop search varies, what it flies, and J of eq. (56).

Following the paper's procedure the inner loops are tuned one at a time on their step
scenarios (``step-roll``, ``step-pitch``, ``step-yaw``, ``step-altitude``), each candidate
giving that loop's two gains while the others keep the base gains; the outer position loop is
tuned afterwards (``step-position``, four gains: x and y), with the tuned inner gains as base.

J of one loop is that loop's term of eq. (56), ``tuning.analysis.objective.flight_objective``
(the same function the reports use), with the tuner's weights: with ``w = 1`` the effort
dominates and the optimum is a slow loop (roll kp about 2); the default ``w = 1e-4`` puts the
PD roll and altitude optima near Table 10's gains (docs/tuning.md has the scan; the paper's
yaw gains match a heavier weight). U1 enters relative to hover (``m g``), otherwise the hover
thrust alone (about 97 N^2 per second) swamps the error terms. A candidate that diverges
(non-finite state, or more than 50 m off the reference) gets the finite ``DIVERGED_PENALTY``.

Latency-aware tuning: ``conditions`` lists link impairments (``link.shaping.Impairment``,
applied to both directions, seeded by ``link_seed``); every candidate flies every condition
with the same seed (common random numbers: candidates are compared on the same link), and
the J of the conditions are combined by ``combine``: ``mean`` (the default: every condition
counts, so the nominal performance is not traded away for the worst link alone) or ``worst``
(minimax: the gains that are best on their worst link). A candidate that diverges under any
condition gets the penalty.

A loop may be tuned on more than one scenario (``more_scenarios``): every candidate then flies
every scenario under every condition (the *cases*, scenario-major) and ``combine`` takes the
mean or the worst over all of them. The ESC vehicle needs this: gains tuned on one trajectory
start (the helix's) can diverge on another (the triangle's) as soon as x and y part ways.

On a trajectory every loop acts at once, and a loop's own term misleads: roll gains that lower
the roll term can pump the altitude away (docs/tuning.md). ``objective="total"`` makes J of a
candidate the sum of every loop's term of eq. (56) on its flight, as the paper's J is.
``objective="nrmse"`` (trajectories only: a constant reference has no NRMSE) makes it the
largest NRMSE of x, y and z (eq. 60, %): 100 minus the worst axis's goodness of fit, the
figure the reports judge a track by. Eq. (56)'s time weight t |e| all but ignores an error in
the first seconds, so J can prefer gains that lose metres of altitude at a trajectory's start.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.integrate import trapezoid

from autopilot.control.gains import (G_ALT, G_EXTRA, G_PITCH, G_ROLL, G_X, G_Y, G_YAW,
                                     INNER_LOOPS, POSITION_LOOPS, Gains, pack_gains)
from autopilot.control.registration import GAIN_MAX, GAIN_MIN, extra_field, tuned_fields
from autopilot.model import VehicleModel, scaled_model
from link.shaping import Impairment
from plant.airframe import Airframe
from tuning.analysis.metrics import nrmse_denominator
from tuning.analysis.objective import Weights
from tuning.search.batch_cost import C_DIVERGED, C_SATURATED, COLUMN, flight_terms
from tuning.flights.log import FlightLog
from tuning.flights.setup import FlightSetup, Sensing
from tuning.scenarios import Scenario, load_scenario

INNER = ("roll", "pitch", "yaw", "altitude")
LOOPS = INNER + ("position",)
LOOP_SCENARIOS = {"roll": "step-roll", "pitch": "step-pitch", "yaw": "step-yaw",
                  "altitude": "step-altitude", "position": "step-position"}
# gain-file sections each loop's candidate sets (two gains per section)
LOOP_SECTIONS = {"roll": ("roll",), "pitch": ("pitch",), "yaw": ("yaw",),
                 "altitude": ("altitude",), "position": ("x", "y")}
SECTION_COLUMN = {"roll": G_ROLL, "pitch": G_PITCH, "yaw": G_YAW, "altitude": G_ALT,
                  "x": G_X, "y": G_Y}
SECTION_ORDER = INNER_LOOPS + POSITION_LOOPS  # the packing order of the extra settings
DIVERGED_PENALTY = 1e9
COMBINE = ("mean", "worst")
OBJECTIVES = ("loop", "total", "vehicle", "nrmse")



@dataclass(frozen=True)
class TuningProblem:
    """One loop search: the base gains, the loop whose gains vary, its scenario, the airframe
    flown and the model the autopilot believes, and the weights of J.

    The variables are each section's two tuned gains (``roll.kp``, ``roll.kd`` ...); with
    ``integral`` the position loop's integral gains ``x.ki``, ``y.ki`` join them; with
    ``symmetric`` the roll problem sets roll and pitch alike (``rp.kp`` ..., the same poles
    for both: the ST-450's inertias differ by 3.5 %) and the position problem x and y
    (``xy.kp`` ...: its law is an acceleration law, the same along either axis). Bounds are
    the paper's [0, 100] per gain (``GAIN_MIN``, ``GAIN_MAX``, which also bound the gain
    parameters), or ``box`` (lower, upper per variable, e.g. ``tuning.search.bounds``); with
    ``span`` each gain searches [base / span, base * span] within them instead (a base gain of
    0 keeps [0, upper]). ``model_scales``: (mass, inertia) factors of the autopilot's model
    against ``model``, each a further case (model-aware tuning; (1, 1) is ``model`` itself).
    Every flight senses as ``sensing`` says (the default: ideal sensors, the truth), whichever
    evaluator flies it.
    """

    base: Gains
    loop: str
    scenario: Scenario
    airframe: Airframe
    model: VehicleModel
    weights: Weights = Weights()
    lower: float = GAIN_MIN
    upper: float = GAIN_MAX
    conditions: tuple[Impairment, ...] = (Impairment(),)
    link_seed: int = 0
    combine: str = "mean"
    more_scenarios: tuple[Scenario, ...] = ()
    span: float | None = None
    objective: str = "loop"
    sensing: Sensing = dataclasses.field(default_factory=Sensing)
    box: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    integral: bool = False
    symmetric: bool = False
    model_scales: tuple[tuple[float, float], ...] = ((1.0, 1.0),)

    def __post_init__(self) -> None:
        if self.loop not in LOOPS:
            raise ValueError(f"loop must be one of {', '.join(LOOPS)}, got {self.loop!r}")
        if self.combine not in COMBINE:
            raise ValueError(f"combine must be one of {', '.join(COMBINE)}, got {self.combine!r}")
        if not self.conditions:
            raise ValueError("a tuning problem needs at least one link condition")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, "
                             f"got {self.objective!r}")
        if self.span is not None and not self.span > 1.0:
            raise ValueError(f"span must be above 1, got {self.span!r}")
        if self.box is not None and not (len(self.box[0]) == len(self.box[1]) == self.n_vars):
            raise ValueError(f"box must give {self.n_vars} lower and upper bounds, got {self.box!r}")
        if not self.model_scales or any(not (m > 0 and i > 0) for m, i in self.model_scales):
            raise ValueError(f"model_scales must be (mass, inertia) factors > 0, "
                             f"got {self.model_scales!r}")

    @classmethod
    def for_loop(cls, base: Gains, loop: str, airframe: Airframe, model: VehicleModel,
                 weights: Weights = Weights(), scenario: Scenario | None = None) -> "TuningProblem":
        """The problem of ``loop`` on its standard scenario (``LOOP_SCENARIOS``)."""
        if loop not in LOOPS:
            raise ValueError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
        return cls(base, loop, scenario or load_scenario(LOOP_SCENARIOS[loop]), airframe, model,
                   weights)

    @property
    def sections(self) -> tuple[str, ...]:
        return LOOP_SECTIONS[self.loop]

    def _variables(self) -> list[tuple[str, tuple[tuple[str, str, int, float], ...]]]:
        """(name, targets) of each variable in candidate order; a target is (section, gain,
        column of the packed gains, factor): the section's gain is the variable times the
        factor. With ``symmetric`` one variable sets roll and pitch (``rp.kp`` ...; PD's
        pitch gains scaled by the model's pitch over roll inertia, so that both loops have the
        same poles) and one sets x and y (``xy.kp`` ...)."""
        tied = {"roll": ("rp", ("roll", "pitch")), "position": ("xy", ("x", "y"))}
        if self.symmetric and self.loop in tied:
            label, targets = tied[self.loop]
            groups = [(label, targets)]
        else:
            groups = [(section, (section,)) for section in self.sections]
        out = []
        for label, targets in groups:
            loop = type(getattr(self.base, targets[0]))
            fields = [f.name for f in tuned_fields(loop)]
            if self.integral and targets[0] in POSITION_LOOPS:
                fields.append(extra_field(loop).name)
            for gain in fields:
                out.append((f"{label}.{gain}", tuple(
                    (t, gain, _column(t, gain, loop), self._factor(targets[0], t))
                    for t in targets)))
        return out

    def _factor(self, first: str, section: str) -> float:
        """What a tied variable of ``first`` is multiplied by for ``section``: PD's torque
        gains scale with the inertia for equal poles; every other gain is a rate."""
        if first == section or self.base.controller != "pd" or section != "pitch":
            return 1.0
        return self.model.inertia_kg_m2[1] / self.model.inertia_kg_m2[0]

    @property
    def names(self) -> list[str]:
        """Names of the variables, as ``section.gain`` (``roll.kp``, ``x.kd``, ``yaw.k1``...;
        ``xy.kp`` when one sets x and y)."""
        return [name for name, _ in self._variables()]

    @property
    def n_vars(self) -> int:
        return len(self._variables())

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if self.box is not None:
            lower, upper = (np.array(b, dtype=float) for b in self.box)
        else:
            lower, upper = np.full(self.n_vars, self.lower), np.full(self.n_vars, self.upper)
        if self.span is None:
            return lower, upper
        base = np.clip(self._base_vector(), lower, upper)
        around = base > 0
        lower[around] = np.maximum(lower[around], base[around] / self.span)
        upper[around] = np.minimum(upper[around], base[around] * self.span)
        return lower, upper

    def _base_vector(self) -> np.ndarray:
        """The base's value of each variable (of its first target)."""
        return np.array([getattr(getattr(self.base, targets[0][0]), targets[0][1])
                         for _, targets in self._variables()], dtype=float)

    def base_candidate(self) -> np.ndarray:
        """The base gains of this loop as a candidate (the inverse of ``gains``), clipped to the
        bounds."""
        return np.clip(self._base_vector(), *self.bounds)

    def candidate_of(self, gains: Gains) -> np.ndarray:
        """``gains``' values of this loop's variables as a candidate, clipped to the bounds."""
        return np.clip(dataclasses.replace(self, base=gains)._base_vector(), *self.bounds)

    def gains(self, x: np.ndarray) -> Gains:
        """The base gains with this loop's gains taken from the candidate ``x``."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_vars,):
            raise ValueError(f"a {self.loop} candidate has {self.n_vars} gains, got shape {x.shape}")
        values: dict[str, dict[str, float]] = {}
        for (_, targets), value in zip(self._variables(), x):
            for section, gain, _, factor in targets:
                values.setdefault(section, {})[gain] = float(value) * factor
        return dataclasses.replace(self.base, **{
            section: dataclasses.replace(getattr(self.base, section), **changes)
            for section, changes in values.items()})

    @property
    def scenarios(self) -> tuple[Scenario, ...]:
        """Every scenario a candidate flies: ``scenario`` first, then ``more_scenarios``."""
        return (self.scenario,) + self.more_scenarios

    @property
    def n_cases(self) -> int:
        """Flights per candidate: every scenario with every model under every link condition."""
        return len(self.scenarios) * len(self.model_scales) * len(self.conditions)

    def case_of(self, case: int) -> tuple[Scenario, tuple[float, float], Impairment]:
        """(scenario, (mass, inertia) scale, link condition) of case number ``case``:
        scenario-major, then model, then link condition."""
        per_scenario = len(self.model_scales) * len(self.conditions)
        rest = case % per_scenario
        return (self.scenarios[case // per_scenario],
                self.model_scales[rest // len(self.conditions)],
                self.conditions[rest % len(self.conditions)])

    def setup(self, gains: Gains | None = None, case: int = 0) -> FlightSetup:
        """The flight of ``gains`` (default: the base gains) in case number ``case``
        (``case_of``; case 0 is the first scenario, the first model scale, the first link
        condition), sensing as ``sensing`` says."""
        gains = self.base if gains is None else gains
        scenario, (mass, inertia), link = self.case_of(case)
        model = scaled_model(self.model, mass, inertia)
        return self.sensing.apply(FlightSetup(scenario, gains, self.airframe, model,
                                              gains_name=gains.source, sensor_link=link,
                                              actuator_link=link, link_seed=self.link_seed))

    @property
    def impaired(self) -> bool:
        """True when some link condition delays, jitters or loses messages."""
        return not all(c.perfect for c in self.conditions)

    @property
    def wire_float32(self) -> bool:
        """Whether the batch flight needs the wire's float32 to be the SITL pair's flight bit
        for bit: on an impaired link, and on the filter (new with it: the truth on a perfect
        link keeps its float64 batch flight, 1e-3 from the pair's J, as before)."""
        return self.impaired or self.sensing.estimator == "ekf"

    def combined(self, j: np.ndarray, lost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J, diverged) per candidate from (cases, P) arrays of each case's."""
        lost = np.asarray(lost).any(axis=0)
        j = np.asarray(j)
        total = j.mean(axis=0) if self.combine == "mean" else j.max(axis=0)
        return np.where(lost, DIVERGED_PENALTY, total), lost

    def gain_matrix(self, candidates: np.ndarray) -> np.ndarray:
        """Packed gains (P, 18) of a population: the base with the loop's columns replaced."""
        candidates = np.atleast_2d(np.asarray(candidates, dtype=float))
        if candidates.shape[1] != self.n_vars:
            raise ValueError(f"{self.loop} candidates have {self.n_vars} columns, "
                             f"got {candidates.shape[1]}")
        matrix = np.tile(pack_gains(self.base), (candidates.shape[0], 1))
        for i, (_, targets) in enumerate(self._variables()):
            for _, _, column, factor in targets:
                matrix[:, column] = candidates[:, i] * factor
        return matrix

    def cost(self, log: FlightLog) -> tuple[np.ndarray, np.ndarray]:
        """(J, diverged) of every vehicle of ``log``, both of shape (N,): the loop's term of
        eq. (56) (``flight_objective``), with ``objective`` ``total`` the sum of every loop's
        (position included), ``vehicle`` that plus ``weights.saturation`` times
        ``saturated_time_s`` plus ``weights.tracking`` times ``summed_nrmse_pct`` (%),
        ``nrmse`` the largest NRMSE of x, y, z (``worst_nrmse_pct``); diverged as
        ``scoring.diverged``. Eq. (56), the time at
        the limits and the divergence come from one compiled pass
        (``tuning.search.batch_cost``)."""
        floor = self.model.rotor_speed_min_rad_s / self.model.rotor_speed_max_rad_s
        terms = flight_terms(log, self.weights, floor)  # what the numpy functions named give
        if self.objective == "nrmse":
            j = worst_nrmse_pct(log)
        else:
            j = 0
            for loop in (self.loop,) if self.objective == "loop" else LOOPS:
                j = j + terms[:, COLUMN[loop]]  # in the order the loops' terms were summed
            if self.objective == "vehicle":
                j = (j + self.weights.saturation * terms[:, C_SATURATED]
                     + self.weights.tracking * summed_nrmse_pct(log))
        lost = (terms[:, C_DIVERGED] > 0) | ~np.isfinite(j)
        return np.where(lost, DIVERGED_PENALTY, np.minimum(j, DIVERGED_PENALTY)), lost


def _column(section: str, gain: str, loop: type) -> int:
    """Column of ``section.gain`` in the packed gains (layout ``G_*``)."""
    if gain in [f.name for f in tuned_fields(loop)]:
        return SECTION_COLUMN[section] + [f.name for f in tuned_fields(loop)].index(gain)
    return G_EXTRA + SECTION_ORDER.index(section)


def axis_nrmse_pct(log: FlightLog) -> np.ndarray:
    """NRMSE (eq. 60, %) of x, y and z of each vehicle of ``log``, shape (N, 3): the figure
    ``tracking_metrics`` gives (the same sums, so the same digits), for all vehicles at once.
    An axis whose reference is constant has none (NaN); a vehicle whose state went non-finite
    has inf on every axis."""
    out = np.full((log.odometry.shape[1], 3), np.nan)
    with np.errstate(invalid="ignore", over="ignore"):
        for i in range(3):
            xd = log.reference[:, i]
            denom = nrmse_denominator(xd)
            if denom is None:
                continue
            err = xd[None, :] - np.ascontiguousarray(log.odometry[:, :, i].T)
            out[:, i] = 100.0 * np.sqrt(np.sum(err * err, axis=1)) / denom
        out[~np.isfinite(log.odometry[:, :, :3]).all(axis=(0, 2))] = np.inf
    return out


def worst_nrmse_pct(log: FlightLog) -> np.ndarray:
    """The largest NRMSE of x, y and z (eq. 60, %) of each vehicle of ``log``: 100 minus its
    worst axis's goodness of fit, the figure the reports judge a track by."""
    return np.fmax.reduce(axis_nrmse_pct(log), axis=1)  # NaN (no reference) ignored


def summed_nrmse_pct(log: FlightLog) -> np.ndarray:
    """The NRMSE of x, y and z (eq. 60, %) of each vehicle of ``log``, summed over the axes
    that have one: the vehicle objective's tracking term. Unlike the worst axis alone it
    answers to every loop's gains: while the altitude loop still flies its design point on a
    model that underestimates the mass, z is the worst axis of every candidate, and a roll or
    position stage judged by the worst axis alone would see no difference between them."""
    return np.nansum(axis_nrmse_pct(log), axis=1)


def saturated_time_s(log: FlightLog, model: VehicleModel) -> np.ndarray:
    """Time (s) each vehicle of ``log`` spent with its rotors at a speed limit, per rotor over
    four: integral of (rotors whose command is at the floor Omega_min / Omega_max or at 1) / 4,
    trapezoidal on the log's grid. A rotor at a limit has no authority left in one direction:
    on the ESC vehicle a floor held under a swinging attitude loop rectifies into climb."""
    floor = model.rotor_speed_min_rad_s / model.rotor_speed_max_rad_s
    command = np.nan_to_num(log.command, nan=1.0)
    at_limit = ((command <= floor + 1e-6) | (command >= 1.0 - 1e-6)).mean(axis=2)
    return trapezoid(at_limit, log.t_s, axis=0)
