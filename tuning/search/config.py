"""The configuration of a tuning study (``TuneConfig``): what ``quadsitl tune`` runs, kept in
RUN_DIR/run.json, and the problem and optimizer of each loop it makes."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import yaml

from autopilot.control.gains import CONTROLLERS, Gains, Options, default_preset, load_gains
from autopilot.model import DEFAULT_MODEL, VehicleModel, load_model
from autopilot.sitl import ESTIMATORS
from link.config import ConfigError, build, limits
from link.shaping import Impairment
from plant.airframe import DEFAULT_AIRFRAME, Airframe
from tuning.analysis.objective import Weights
from tuning.flights.setup import DEFAULT_EKF, Sensing
from tuning.scenarios import Scenario, load_scenario
from tuning.search.bounds import BOUNDS, design_point, vehicle_box
from tuning.search.defaults import VEHICLE_OPTIONS, actuator_defaults
from tuning.search.evaluators import EVALUATORS
from tuning.search.ga import GaOptions, GeneticAlgorithm
from tuning.search.optimizer import Optimizer
from tuning.search.problem import COMBINE, LOOP_SCENARIOS, LOOPS, OBJECTIVES, TuningProblem
from tuning.search.pso import ParticleSwarm, PsoOptions

ALGORITHMS = ("ga", "mpso")


@dataclass(frozen=True)
class TuneConfig:
    """What a tuning run does. ``budget``: most evaluations per trial (None: the optimizer's
    own stopping rules only). ``gains``: base gains (preset or file; default
    ``<controller>-ga``, its registered default preset). ``population``: GA population / swarm
    size (None: Table 3). ``verify_top``: re-fly the K best candidates of each stage on SITL
    pairs (under the same link conditions).

    ``actuator``: ``esc`` or ``ideal`` replaces the loop scenarios' actuator (``scenario``
    keeps each one's). ``scenarios``: ``LOOP=FILE[,FILE...]`` entries replacing a loop's tuning
    scenario (several: every candidate flies all of them, combined as the link conditions).
    Link conditions: every delay of ``delays_s`` with every loss of ``losses``, each with
    ``jitter_s``, applied to both directions and seeded by ``seed``; their J combined by
    ``combine`` (``tuning.search.problem``). ``options``: ``KEY=VALUE`` entries replacing the
    base gains' options (e.g. ``saturation=airframe``, ``mixer=airmode`` for the ESC vehicle).
    ``bounds``: ``paper`` (every gain in [0, 100]) or ``vehicle`` (the box of gains whose
    closed-loop poles the vehicle can follow, ``tuning.search.bounds``; its design point is
    then the base of the loops not tuned yet). ``start``: ``bounds`` draws each trial's
    initial population uniformly in the bounds, as MATLAB's ``ga`` and ``particleswarm`` do;
    a preset or gain file makes its gains of the loop the first member (MATLAB's
    ``InitialPopulationMatrix``; the rest is drawn as without it) and, without ``gains``, the
    base. ``search_span``: each gain searches [base / F, base * F] within the bounds instead.
    ``integral``: the position stage also tunes the integral gains ``x.ki``, ``y.ki``.
    ``symmetric``: the roll stage tunes roll and pitch alike (no pitch stage), the position
    stage one set of gains that x and y both fly (``TuningProblem``).
    ``passes``: how many times the stages run; a later pass re-tunes each loop with every
    other loop at its latest gains, its initial population holding the loop's latest gains.
    ``mass_scales``, ``inertia_scales``: factors of the autopilot's model against the plant;
    every combination is a further case of every candidate (model-aware tuning), combined as
    the link conditions. ``objective``: ``loop`` (the tuned loop's term of eq. 56, the paper's
    procedure), ``total`` (all loops' terms), ``vehicle`` (``total`` plus the rotors' time at
    their speed limits plus the NRMSE of x, y and z summed, ``TuningProblem.cost``) or ``nrmse``.
    ``validate``: scenarios (e.g. the full ``helix-esc``, ``triangle-esc``) on which each
    stage's trial is picked, flown on ``validate_links`` link realizations
    (``tuning.search.validation``): the lowest value (ties: tuning J) gives the stage's gains.
    ``validate_top``: how many of each trial's best candidates (distinct) fly the validation;
    ``validate_max``: at most this many per stage, 0 for no limit (every trial's best always,
    then the trials' next best in turn: ``tuning.search.tuner.validated``);
    the trial gives the best of them, and the stage keeps the gains it came in with if they
    validate better than every trial. ``validate_objective``: what they are judged by
    (default: the tuning ``objective``; ``nrmse``: the worst axis's NRMSE of x, y, z, the
    reports' figure). ``validate_floor_pct``: a bound on the model grid (0: none): every
    validated candidate also flies the first ``validate`` scenario on the perfect link by an
    autopilot believing each combination of ``validate_mass_scales`` and
    ``validate_inertia_scales``, and one whose worst axis's goodness falls below the bound
    in any cell loses to every one that keeps it (``tuning.search.validation.floored``).
    ``sensors``,
    ``sensor_seed``, ``estimator``, ``ekf``: what every flight of the run senses and flies on
    (``tuning.flights.setup.Sensing``; names or files, as ``--sensors`` ... ``--ekf``).
    """

    controller: str = field(metadata=limits(choices=CONTROLLERS))
    loop: str = field(metadata=limits(choices=LOOPS + ("all",)))
    algo: str = field(metadata=limits(choices=ALGORITHMS))
    trials: int = field(default=10, metadata=limits(ge=1))
    seed: int = field(default=0, metadata=limits(ge=0))
    budget: int | None = field(default=None, metadata=limits(ge=1))
    evaluator: str = field(default="sitl", metadata=limits(choices=EVALUATORS))
    gains: str | None = None
    airframe: str = str(DEFAULT_AIRFRAME)
    model: str = str(DEFAULT_MODEL)
    weights: Weights = Weights()
    timeout_s: float | None = field(default=None, metadata=limits(gt=0))
    verify_top: int = field(default=0, metadata=limits(ge=0))
    population: int | None = field(default=None, metadata=limits(ge=2))
    max_generations: int | None = field(default=None, metadata=limits(ge=1))
    actuator: str = field(default="scenario", metadata=limits(choices=("scenario", "esc", "ideal")))
    scenarios: tuple[str, ...] = ()
    delays_s: tuple[float, ...] = field(default=(0.0,), metadata=limits(ge=0))
    jitter_s: float = field(default=0.0, metadata=limits(ge=0))
    losses: tuple[float, ...] = field(default=(0.0,), metadata=limits(ge=0, lt=1))
    combine: str = field(default="mean", metadata=limits(choices=COMBINE))
    options: tuple[str, ...] = ()
    bounds: str = field(default="paper", metadata=limits(choices=BOUNDS))
    start: str = "bounds"
    search_span: float | None = field(default=None, metadata=limits(gt=1))
    objective: str = field(default="loop", metadata=limits(choices=OBJECTIVES))
    validate: tuple[str, ...] = ()
    validate_links: int = field(default=1, metadata=limits(ge=1))
    validate_top: int = field(default=1, metadata=limits(ge=1))
    validate_max: int = field(default=0, metadata=limits(ge=0))
    validate_objective: str | None = field(default=None, metadata=limits(choices=OBJECTIVES))
    validate_floor_pct: float = field(default=0.0, metadata=limits(ge=0, lt=100))
    validate_mass_scales: tuple[float, ...] = field(default=(1.0,), metadata=limits(gt=0))
    validate_inertia_scales: tuple[float, ...] = field(default=(1.0,), metadata=limits(gt=0))
    sensors: str = "ideal"
    sensor_seed: int = field(default=0, metadata=limits(ge=0))
    estimator: str = field(default="truth", metadata=limits(choices=ESTIMATORS))
    ekf: str = DEFAULT_EKF
    integral: bool = False
    symmetric: bool = False
    passes: int = field(default=1, metadata=limits(ge=1))
    mass_scales: tuple[float, ...] = field(default=(1.0,), metadata=limits(gt=0))
    inertia_scales: tuple[float, ...] = field(default=(1.0,), metadata=limits(gt=0))

    def __post_init__(self) -> None:
        self.scenario_overrides()  # a bad LOOP=FILE fails when the run is made, not later
        for name in self.validate:
            load_scenario(name)
        for name in ("delays_s", "losses", "mass_scales", "inertia_scales",
                     "validate_mass_scales", "validate_inertia_scales"):
            if not getattr(self, name):
                raise ValueError(f"{name} needs at least one value")
        if self.start != "bounds":
            self.start_gains()  # a bad --start fails when the run is made
        self.sensing()  # so does a bad sensor profile or filter tuning

    def sensing(self) -> Sensing:
        """What every flight of the run senses and flies on."""
        return Sensing.load(self.sensors, self.sensor_seed, self.estimator, self.ekf)

    @property
    def stages(self) -> tuple[str, ...]:
        """The loop of each stage: the loop, or with ``all`` roll, pitch, yaw, altitude, then
        position (the paper's order: inner loops first); ``symmetric``: roll (with pitch),
        yaw, position, then altitude (the track's loops outer first: an altitude loop tuned
        against the untuned position loop's design point takes gains too stiff for the
        position loop tuned after it, docs/tuning.md); all of it ``passes`` times."""
        loops = ("roll", "yaw", "position", "altitude") if self.symmetric else LOOPS
        return (loops if self.loop == "all" else (self.loop,)) * self.passes

    def stage_label(self, stage: int) -> str:
        """``roll``, or ``roll (pass 2)`` for a later pass."""
        n = len(self.stages) // self.passes
        return self.stages[stage] + (f" (pass {stage // n + 1})" if stage >= n else "")

    @property
    def conditions(self) -> tuple[Impairment, ...]:
        """The link conditions every candidate flies (both directions)."""
        return tuple(Impairment(delay_s, self.jitter_s, loss)
                     for loss in self.losses for delay_s in self.delays_s)

    @property
    def model_scales(self) -> tuple[tuple[float, float], ...]:
        """(mass, inertia) factor of every model case: each mass with each inertia."""
        return tuple((m, i) for m in self.mass_scales for i in self.inertia_scales)

    def scenario_overrides(self) -> dict[str, tuple[Scenario, ...]]:
        """{loop: scenarios} of the ``LOOP=FILE[,FILE...]`` entries (ValueError naming a bad
        one)."""
        out = {}
        for entry in self.scenarios:
            loop, sep, names = entry.partition("=")
            if not sep or loop not in LOOPS or not names or "" in names.split(","):
                raise ValueError(f"scenario {entry!r} must be LOOP=FILE[,FILE...] with LOOP one "
                                 f"of {', '.join(LOOPS)}")
            out[loop] = tuple(load_scenario(name) for name in names.split(","))
        return out

    def command(self) -> str:
        """The ``quadsitl tune`` command line that makes this run (options left at their
        defaults, those of its actuator included, are left out; ``--out`` and where it runs do
        not change the result)."""
        default = {f.name: f.default for f in dataclasses.fields(self)}
        default.update(actuator_defaults(self.actuator))

        def ms(values: tuple[float, ...]) -> str:
            return ",".join(f"{v * 1e3:g}ms" for v in values)

        def factors(values: tuple[float, ...]) -> str:
            return ",".join(f"{v:g}" for v in values)
        flags = {"trials": str(self.trials), "seed": str(self.seed), "budget": str(self.budget),
                 "evaluator": self.evaluator, "gains": str(self.gains),
                 "airframe": self.airframe, "model": self.model,
                 "effort-weight": f"{self.weights.effort:g}",
                 "saturation-weight": f"{self.weights.saturation:g}",
                 "tracking-weight": f"{self.weights.tracking:g}", "timeout-s": f"{self.timeout_s:g}"
                 if self.timeout_s else "", "verify-top": str(self.verify_top),
                 "population": str(self.population), "passes": str(self.passes),
                 "max-generations": str(self.max_generations),
                 "actuator": self.actuator, "delays": ms(self.delays_s),
                 "jitter": ms((self.jitter_s,)), "loss": ",".join(f"{v * 100:g}%" for v in self.losses),
                 "combine": self.combine, "bounds": self.bounds, "start": self.start,
                 "search-span": f"{self.search_span:g}" if self.search_span else "",
                 "mass": factors(self.mass_scales), "inertia": factors(self.inertia_scales),
                 "objective": self.objective, "validate": ",".join(self.validate),
                 "validate-links": str(self.validate_links),
                 "validate-top": str(self.validate_top),
                 "validate-max": str(self.validate_max),
                 "validate-objective": str(self.validate_objective),
                 "validate-floor": f"{self.validate_floor_pct:g}",
                 "validate-mass": factors(self.validate_mass_scales),
                 "validate-inertia": factors(self.validate_inertia_scales),
                 "sensors": self.sensors,
                 "sensor-seed": str(self.sensor_seed), "estimator": self.estimator,
                 "ekf": self.ekf}
        names = {"effort-weight": "effort", "saturation-weight": "saturation",
                 "tracking-weight": "tracking", "timeout-s": "timeout_s", "verify-top": "verify_top",
                 "max-generations": "max_generations", "delays": "delays_s", "jitter": "jitter_s",
                 "loss": "losses", "search-span": "search_span", "mass": "mass_scales",
                 "inertia": "inertia_scales", "validate-links": "validate_links",
                 "validate-top": "validate_top", "validate-max": "validate_max",
                 "validate-objective": "validate_objective",
                 "validate-floor": "validate_floor_pct", "validate-mass": "validate_mass_scales",
                 "validate-inertia": "validate_inertia_scales",
                 "sensor-seed": "sensor_seed"}
        words = ["quadsitl", "tune", "--controller", self.controller, "--loop", self.loop,
                 "--algo", self.algo]
        weights = dataclasses.asdict(self.weights)
        default.update(dataclasses.asdict(default["weights"]))
        for flag, text in flags.items():
            name = names.get(flag, flag)
            if weights.get(name, getattr(self, name, None)) != default[name]:
                words += [f"--{flag}", text]
        for flag in ("integral", "symmetric"):
            if getattr(self, flag) != default[flag]:
                words.append(f"--{flag}" if getattr(self, flag) else f"--no-{flag}")
        for flag, name in (("--scenario", "scenarios"), ("--option", "options")):
            if getattr(self, name) != default[name]:
                for entry in getattr(self, name):
                    words += [flag, entry]
        return " ".join(words)

    def problem(self, base: Gains, loop: str, airframe: Airframe,
                model: VehicleModel) -> TuningProblem:
        """The tuning problem of ``loop`` from ``base``: its scenario (replaced or standard,
        with this run's actuator), the link conditions, the weights and the sensing of this
        run."""
        scenarios = (self.scenario_overrides().get(loop)
                     or (load_scenario(LOOP_SCENARIOS[loop]),))
        if self.actuator != "scenario":
            scenarios = tuple(dataclasses.replace(s, actuator=self.actuator) for s in scenarios)
        problem = TuningProblem(base, loop, scenarios[0], airframe, model, self.weights,
                                conditions=self.conditions, link_seed=self.seed,
                                combine=self.combine, more_scenarios=scenarios[1:],
                                span=self.search_span, objective=self.objective,
                                sensing=self.sensing(), integral=self.integral,
                                symmetric=self.symmetric,
                                model_scales=self.model_scales)
        if self.bounds == "vehicle":
            box = vehicle_box(base.controller, problem.names, model)
            problem = dataclasses.replace(problem, box=(tuple(box[0]), tuple(box[1])))
        return problem

    def validation_problem(self, base: Gains, loop: str, airframe: Airframe,
                           model: VehicleModel) -> TuningProblem:
        """``problem`` with the ``validate`` scenarios in place of the tuning scenarios, flown
        on the nominal model, under the perfect link too when the run's conditions impair it.
        The vehicle flies the perfect link first (gains that flew 1 ms of jitter and 5 % loss
        have lost the helix on it) and its model is what it was built to: the model cases
        make the tuning robust, the validation picks what tracks best on the truth (judged on
        the model corner too, the picks traded a point of the triangle's y for it)."""
        scenarios = tuple(load_scenario(name) for name in self.validate)
        problem = self.problem(base, loop, airframe, model)
        conditions = problem.conditions
        if Impairment() not in conditions:
            conditions = (Impairment(),) + conditions
        return dataclasses.replace(problem, scenario=scenarios[0], more_scenarios=scenarios[1:],
                                   objective=self.validate_objective or problem.objective,
                                   conditions=conditions, model_scales=((1.0, 1.0),))

    def floor_problem(self, validation: TuningProblem) -> TuningProblem:
        """The flights of the ``validate_floor_pct`` bound, from the ``validation`` problem:
        its first scenario on the perfect link, once per cell of the validation's model grid
        (each of ``validate_mass_scales`` with each of ``validate_inertia_scales``), J the
        worst cell's largest NRMSE of x, y, z (100 - the worst axis's goodness, %)."""
        return dataclasses.replace(
            validation, more_scenarios=(), conditions=(Impairment(),), objective="nrmse",
            combine="worst", model_scales=tuple((m, i) for m in self.validate_mass_scales
                                                for i in self.validate_inertia_scales))

    def start_gains(self) -> Gains | None:
        """The gains of ``start`` (None for ``bounds``)."""
        if self.start == "bounds":
            return None
        gains = load_gains(self.start)
        if gains.controller != self.controller:
            raise ConfigError(f"--start {self.start} holds {gains.controller} gains, "
                              f"but --controller is {self.controller}")
        return gains

    def base_gains(self, model: VehicleModel | None = None) -> Gains:
        """The gains of the loops not tuned (yet), and the options, with the ``options``
        entries applied: ``gains``; else the ``start`` gains; else with ``vehicle`` bounds the
        box's design point (``tuning.search.bounds.design_point``, about ``model``) with the
        vehicle's options (``VEHICLE_OPTIONS``); else the controller's default preset."""
        if self.gains or self.start != "bounds":
            gains = load_gains(self.gains or self.start)
            what = f"--gains {self.gains}" if self.gains else f"--start {self.start}"
        elif self.bounds == "vehicle":
            paper = load_gains(default_preset(self.controller))
            gains = design_point(dataclasses.replace(
                paper, source=f"vehicle design point ({self.controller})",
                options=build(Options, VEHICLE_OPTIONS, source="VEHICLE_OPTIONS")),
                model or load_model(self.model))
            what = "the design point"
        else:
            gains = load_gains(default_preset(self.controller))
            what = "the default preset"
        if gains.controller != self.controller:
            raise ConfigError(f"{what} holds {gains.controller} gains, "
                              f"but --controller is {self.controller}")
        if not self.options:
            return gains
        changes = {}
        for entry in self.options:
            key, sep, text = entry.partition("=")
            if not sep or not key:
                raise ConfigError(f"--option {entry!r} must be KEY=VALUE, KEY one of "
                                  f"{', '.join(f.name for f in dataclasses.fields(Options))}")
            changes[key] = yaml.safe_load(text)
        options = build(Options, {**dataclasses.asdict(gains.options), **changes},
                        source="--option")
        return dataclasses.replace(gains, options=options)

    def optimizer(self, lower: np.ndarray, upper: np.ndarray, seed: int,
                  initial: np.ndarray | None = None) -> Optimizer:
        """A fresh GA or MPSO over the box [lower, upper] with this run's options; ``initial``
        rows (if any) are the first members of its initial population or swarm."""
        if self.algo == "ga":
            options = GaOptions(**_given(population_size=self.population,
                                         max_generations=self.max_generations))
            return GeneticAlgorithm(lower, upper, options, seed=seed, initial=initial)
        options = PsoOptions(**_given(swarm_size=self.population,
                                      max_iterations=self.max_generations))
        return ParticleSwarm(lower, upper, options, seed=seed, initial=initial)

    def restore(self, state: dict) -> Optimizer:
        """The optimizer of this run's algorithm continuing from its checkpointed ``state``."""
        return (GeneticAlgorithm if self.algo == "ga" else ParticleSwarm).from_state(state)


def _given(**kwargs) -> dict:
    return {k: v for k, v in kwargs.items() if v is not None}
