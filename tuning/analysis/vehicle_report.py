"""``quadsitl report vehicle``: the benchmark on the ST-450 as built (``docs/vehicle-report.md``).

The six presets the physical-vehicle study makes (``CONTROLLER-esc-{ga,pso}``, those that exist)
and the hand-tuned baseline ``pd-esc``, flown on the ESC vehicle (the tracks in the paper's
gusty wind, the steps in its mean wind):

* the columns of Tables 6-9 (rise, overshoot, settling, J) on the ESC step scenarios;
* the columns of Tables 13-14 (MSE, NRMSE, goodness) on ``triangle-esc`` and ``helix-esc``, on
  a perfect link and under 10 ms one way + 1 ms jitter + 5 % loss each way (the compiled loop
  with the seeded link schedule and the float32 wire: the lockstep pair's flight to the bit,
  ``tests/test_inprocess_link.py``);
* the largest delay survived on ``helix-esc`` (``latency_sweep``: goodness >= 90 % on every
  axis at it and every smaller delay);
* the worst case of the autopilot's model against the truth (mass and inertia -30 %, 0, +30 %);
* the six presets on the autopilot's filter with the ``sitl`` and the ``realistic`` sensor
  profiles (``ESTIMATION_RUNS``, sensor seed ``SENSOR_SEED``) on both tracks: goodness against
  the truth beside the flight on the truth, and the estimation errors
  (``tuning.analysis.estimation``);
* with a study directory, the tuning statistics per controller and algorithm.

Every flight but the filter's columns senses as ``sensing`` says (the default: ideal sensors,
the autopilot on the truth, as before sensors existed).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

from autopilot.control.gains import Gains, load_gains, preset_names
from autopilot.estimation.params import tuning_names
from autopilot.model import VehicleModel
from link.shaping import Impairment
from plant.airframe import Airframe
from tuning.analysis.estimation import EstimationErrors, estimation_errors
from tuning.analysis.latency_sweep import largest_survived, plot_sweep, sweep
from tuning.analysis.objective import Weights, flight_objective
from tuning.analysis.plots import plot_flights
from tuning.analysis.robustness import robustness
from tuning.analysis.scoring import FlightScore, score
from tuning.flights.inprocess import simulate
from tuning.flights.log import FlightLog
from tuning.flights.setup import FlightSetup, Sensing
from tuning.scenarios import load_scenario

BASELINE = "pd-esc"
CONTROLLERS = ("pd", "smc", "bsc")
TUNED = tuple(f"{c}-esc-{a}" for c in CONTROLLERS for a in ("ga", "pso"))  # the paper's names
STEPS = ("step-roll-esc", "step-pitch-esc", "step-yaw-esc", "step-altitude-esc",
         "step-position-esc")
TRACKS = ("triangle-esc", "helix-esc")
LINK = Impairment(0.01, 0.001, 0.05)
LINK_SEED = 1
SWEEP_DELAYS_S = (0.0, 0.005, 0.01, 0.02, 0.03, 0.05)
MISMATCH = (-0.3, 0.0, 0.3)
SENSOR_SEED = 0  # the sensor errors of the filter's columns (fixed: the report is reproducible)
# the filter tuning the realistic columns fly: the realistic tuning once
# autopilot/estimation/tunings/realistic.yaml exists, the sitl tuning until then
REALISTIC_EKF = "realistic" if "realistic" in tuning_names() else "sitl"
ESTIMATION_RUNS = (("sitl", "sitl"), ("realistic", REALISTIC_EKF))  # (sensor profile, tuning)
ESTIMATION_TRACKS = ("helix-esc", "triangle-esc")  # the headline's order
ESTIMATION_AFTER_S = 5.0  # errors after the filter's first seconds (it starts from readings)


def vehicle_presets() -> list[tuple[str, Gains]]:
    """(name, gains) of the tuned presets that exist, then the baseline."""
    names = [n for n in TUNED if n in preset_names()] + [BASELINE]
    return [(n, load_gains(n)) for n in names]


def fly(name: str, gains: Gains, scenario: str, airframe: Airframe, model: VehicleModel,
        link: Impairment = Impairment(), sensing: Sensing | None = None) -> FlightLog:
    """The in-process flight of ``gains`` on ``scenario`` over ``link`` (both directions),
    sensing as ``sensing`` says (default: ideal sensors, the truth)."""
    setup = (sensing or Sensing()).apply(FlightSetup(
        load_scenario(scenario), gains, airframe, model, gains_name=name, sensor_link=link,
        actuator_link=link, link_seed=LINK_SEED))
    return simulate(setup, wire_float32=not link.perfect)


def _fmt(value: float | None, digits: int = 3) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _validation(stage: dict) -> str:
    if stage.get("validation_j") is None:
        return "-"
    picked = stage["validation_status"] if stage["validation_status"] != "ok" else \
        f"{stage['validation_j']:.5g}"
    if stage.get("kept"):  # no trial validated better than the gains the loop came in with
        return f"{picked}; kept the incoming gains ({stage['kept']['validation_j']:.5g})"
    return picked


def _goodness(result: FlightScore) -> str:
    if result.diverged:
        return "diverged"
    return " / ".join(_fmt(result.metrics[a].goodness_pct, 2) for a in "xyz")


def step_table(presets: Sequence[tuple[str, Gains]], airframe: Airframe,
               model: VehicleModel, sensing: Sensing | None = None) -> str:
    """Tables 6-9's columns on every ESC step scenario (the stepped axes only); J is the stepped
    loop's term of eq. (56) with the tuner's weights (``Weights()``)."""
    lines = ["| Preset | Scenario | Axis | Rise (s) | Overshoot % | Settling (s) | J |",
             "|---|---|---|---|---|---|---|"]
    for name, gains in presets:
        for scenario in STEPS:
            log = fly(name, gains, scenario, airframe, model, sensing=sensing)
            result = score(log)
            loop = scenario.split("-")[1]
            j = float(flight_objective(log, Weights(), (loop,))[loop][0])
            for axis, m in result.metrics.items():
                if m.rise_time_s is None and m.overshoot_pct is None:
                    continue  # not a stepped axis (held at its start)
                lines.append(f"| {name} | {scenario} | {axis} | {_fmt(m.rise_time_s)} | "
                             f"{_fmt(m.overshoot_pct, 1)} | {_fmt(m.settling_time_s)} | "
                             f"{'diverged' if result.diverged else f'{j:.4g}'} |")
    return "\n".join(lines)


def tracking_table(presets: Sequence[tuple[str, Gains]], airframe: Airframe,
                   model: VehicleModel, sensing: Sensing | None = None) -> tuple[str, dict, dict]:
    """Tables 13-14's columns on both tracks, perfect link and ``LINK``; the table,
    {preset: {(track, delayed): FlightScore}} and {track: [perfect-link log per preset]}."""
    lines = ["| Preset | Track | Link | Axis | MSE (m^2) | NRMSE % | Goodness % |",
             "|---|---|---|---|---|---|---|"]
    scores: dict[str, dict] = {}
    logs: dict[str, list] = {track: [] for track in TRACKS}
    for name, gains in presets:
        scores[name] = {}
        for track in TRACKS:
            for delayed, link in ((False, Impairment()), (True, LINK)):
                log = fly(name, gains, track, airframe, model, link, sensing)
                if not delayed:
                    logs[track].append(log)
                result = score(log)
                scores[name][track, delayed] = result
                label = "10 ms + 1 ms, 5 %" if delayed else "perfect"
                for axis in "xyz":
                    m = result.metrics[axis]
                    lines.append(f"| {name} | {track} | {label} | {axis} | {_fmt(m.mse, 5)} | "
                                 f"{_fmt(m.nrmse_pct, 2)} | "
                                 f"{'diverged' if result.diverged else _fmt(m.goodness_pct, 2)} |")
    return "\n".join(lines), scores, logs


def estimation_logs(presets: Sequence[tuple[str, Gains]], airframe: Airframe,
                    model: VehicleModel) -> dict[str, dict[tuple[str, str], FlightLog]]:
    """{preset: {(track, sensor profile): log}}: each ``TUNED`` preset among ``presets`` on
    each track, perfect link, on the filter with each profile of ``ESTIMATION_RUNS``."""
    out: dict[str, dict[tuple[str, str], FlightLog]] = {}
    for name, gains in presets:
        if name not in TUNED:
            continue
        out[name] = {}
        for sensors, ekf in ESTIMATION_RUNS:
            sensing = Sensing.load(sensors, SENSOR_SEED, "ekf", ekf)
            for track in ESTIMATION_TRACKS:
                out[name][track, sensors] = fly(name, gains, track, airframe, model,
                                                sensing=sensing)
    return out


def _drop(truth: FlightScore, sensed: FlightScore) -> float:
    """The largest goodness lost on any axis from ``truth`` to ``sensed``, points (inf when
    the sensed flight diverged, NaN when the flight on the truth did)."""
    if truth.diverged:
        return math.nan
    if sensed.diverged:
        return math.inf
    return max(truth.metrics[a].goodness_pct - sensed.metrics[a].goodness_pct for a in "xyz")


def _worst(drops: list[float]) -> float:
    """The largest of ``drops``: inf (a diverged flight) before NaN (no reference) before any."""
    if math.inf in drops:
        return math.inf
    return math.nan if any(math.isnan(d) for d in drops) else max(drops)


def sensed_goodness_table(scores: dict[str, dict[tuple[str, str], FlightScore]],
                          reference: str = "truth") -> str:
    """Goodness x / y / z (%) per preset on each track: the ``reference`` flight (the report's,
    on the truth by default) beside each profile of ``ESTIMATION_RUNS``; then per profile the
    largest drop from the reference over both tracks and the three axes (points).
    ``scores`` is {preset: {(track, reference or profile): score}}."""
    profiles = [sensors for sensors, _ in ESTIMATION_RUNS]
    header = [f"{track}, {column}" for track in ESTIMATION_TRACKS
              for column in [reference] + profiles]
    lines = ["| Preset | " + " | ".join(header) + " | Largest drop, "
             + " / ".join(profiles) + " (points) |", "|---" * (len(header) + 2) + "|"]
    for name, s in scores.items():
        cells = [_goodness(s[track, column]) for track in ESTIMATION_TRACKS
                 for column in [reference] + profiles]
        drops = [_worst([_drop(s[track, reference], s[track, p]) for track in ESTIMATION_TRACKS])
                 for p in profiles]
        lines.append(f"| {name} | " + " | ".join(cells) + " | "
                     + " / ".join("diverged" if d == math.inf else _fmt(d, 2) for d in drops)
                     + " |")
    return "\n".join(lines)


def estimation_table(errors: dict[str, dict[tuple[str, str], EstimationErrors]]) -> str:
    """The RMS estimation errors per preset, track and sensor profile: horizontal and vertical
    position (m), velocity (m/s), tilt and yaw (deg). ``errors`` is {preset: {(track,
    profile): errors}}."""
    lines = [("| Preset | Track | Sensors | Horizontal (m) | Vertical (m) | Velocity (m/s) | "
              "Tilt (deg) | Yaw (deg) |"), "|---|---|---|---|---|---|---|---|"]
    for name, by_flight in errors.items():
        for (track, sensors), e in by_flight.items():
            lines.append(f"| {name} | {track} | {sensors} | {_fmt(e.horizontal_m)} | "
                         f"{_fmt(e.vertical_m)} | {_fmt(e.velocity_m_s)} | "
                         f"{_fmt(e.tilt_deg, 2)} | {_fmt(e.yaw_deg, 2)} |")
    return "\n".join(lines)


def estimation_section(presets: Sequence[tuple[str, Gains]], airframe: Airframe,
                       model: VehicleModel, scores: dict, reference: str) -> list[str]:
    """The report's lines on the filter (none when no ``TUNED`` preset is flown); ``scores``
    are ``tracking_table``'s, whose perfect-link flights are the ``reference`` columns."""
    logs = estimation_logs(presets, airframe, model)
    if not logs:
        return []
    goodness = {name: {**{(t, reference): scores[name][t, False] for t in ESTIMATION_TRACKS},
                       **{key: score(log) for key, log in flights.items()}}
                for name, flights in logs.items()}
    errors = {name: {key: estimation_errors(log, ESTIMATION_AFTER_S)
                     for key, log in flights.items()} for name, flights in logs.items()}
    tunings = ", ".join(f"{sensors}: tuning {ekf}" for sensors, ekf in ESTIMATION_RUNS)
    about = (f"The tuned presets with the autopilot on its filter (`--estimator ekf`) over the "
             f"`sitl` and the `realistic` sensor profiles ({tunings}; sensor seed "
             f"{SENSOR_SEED}), perfect link: goodness x / y / z in %, scored against the truth, "
             f"beside the same flight on the {reference}; the largest drop is over both tracks "
             f"and the three axes.")
    errors_about = (f"Estimation error: RMS of the estimate against the truth after the first "
                    f"{ESTIMATION_AFTER_S:g} s (the filter starts from the first readings): "
                    f"horizontal and vertical position, velocity (the 3-D error), tilt (the "
                    f"angle between the body z axes) and yaw.")
    return ["## On the filter", "", about, "", sensed_goodness_table(goodness, reference), "",
            errors_about, "", estimation_table(errors), ""]


def study_table(study_dir: Path) -> str:
    """Per controller and algorithm and loop: best, mean and std J, time and evaluations, as
    the paper's Tables 6-9 give them, from the study's run directories; and the trial the
    validation flights picked, with its J on them (the full tracks), and the J of the gains
    the stage came in with when it kept those (no trial validated better)."""
    lines = ["| Run | Loop | Trials | Best J | Mean J | Std J | Time per trial (min) | "
             "Evaluations per trial | Picked trial | Its validation value |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name in TUNED:
        path = study_dir / name / "summary.json"
        if not path.exists():
            continue
        for stage in json.loads(path.read_text())["stages"]:
            lines.append(f"| {name} | {stage['loop']} | {stage['trials']} | "
                         f"{stage['best_j']:.4g} | {stage['mean_j']:.4g} | {stage['std_j']:.3g} | "
                         f"{stage['mean_time_min']:.2f} | {stage['mean_evaluations']:.0f} | "
                         f"{stage['best_trial']} | {_validation(stage)} |")
    return "\n".join(lines)


def vehicle_report(airframe: Airframe, model: VehicleModel, study_dir: str | Path | None = None,
                   plot_dir: str | Path | None = None,
                   presets: Sequence[tuple[str, Gains]] | None = None,
                   sensing: Sensing | None = None) -> str:
    """The whole report as markdown; with ``plot_dir`` also its plots (PNG), linked from it.
    ``presets`` (name, gains) replaces ``vehicle_presets()``; ``sensing`` is what every flight
    but the filter's columns senses and flies on (default: ideal sensors, the truth)."""
    presets = vehicle_presets() if presets is None else list(presets)
    sensing = sensing or Sensing()
    missing = [n for n in TUNED if n not in dict(presets)]
    tracks, scores, logs = tracking_table(presets, airframe, model, sensing)
    points = sweep(load_scenario("helix-esc"), presets, SWEEP_DELAYS_S, LINK.jitter_s,
                   [LINK.loss], airframe, model, seed=LINK_SEED, inprocess=True, sensing=sensing)
    survived = largest_survived(points)
    mismatch = robustness(load_scenario("helix-esc"), presets, airframe, model, MISMATCH,
                          MISMATCH, sensing=sensing)
    out = ["# The benchmark on the ST-450 as built", "",
           "Made by `quadsitl report vehicle` (tuning/analysis/vehicle_report.py): every flight "
           "in process through the ESCs and BLDC motors with the airframe's limits, the tracks "
           "in the paper's gusty wind (seed 1), the steps in its mean wind; link impairments "
           "with seed 1." + ("" if sensing.default else f" Flown with {sensing.describe()} "
                             "(but the section on the filter)."), ""]
    if missing:
        out += [f"Not yet made by the study (bench/vehicle_study.py --presets): "
                f"{', '.join(missing)}.", ""]
    out += ["## Headline", "",
            "Goodness x / y / z in %; largest delay survived on helix-esc (1 ms jitter, 5 % "
            "loss); the worst model mismatch (mass and inertia -30 % .. +30 %) by its lowest "
            "goodness on helix-esc.", "",
            "| Preset | helix-esc | helix-esc, 10 ms | triangle-esc | triangle-esc, 10 ms | "
            "Largest delay (ms) | Worst mismatch |", "|---|---|---|---|---|---|---|"]
    for name, _ in presets:
        s = scores[name]
        largest = survived[name][LINK.loss]
        worst = min((p for p in mismatch if p.gains == name),
                    key=lambda p: -math.inf if p.diverged else min(p.goodness_pct.values()))
        worst_text = (f"mass {worst.mass_error:+.0%}, inertia {worst.inertia_error:+.0%}: "
                      + ("diverged" if worst.diverged
                         else f"{min(worst.goodness_pct.values()):.2f} %"))
        out.append(f"| {name} | {_goodness(s['helix-esc', False])} | "
                   f"{_goodness(s['helix-esc', True])} | {_goodness(s['triangle-esc', False])} | "
                   f"{_goodness(s['triangle-esc', True])} | "
                   f"{'none' if largest is None else f'{largest * 1e3:g}'} | {worst_text} |")
    out += ["", "## Steps (the columns of Tables 6-9)", "",
            "Settling: the 2 % band, as the paper's tables; '-' where the response has not "
            "entered it for good by the end of the scenario.", "",
            step_table(presets, airframe, model, sensing), "",
            "## Tracking (the columns of Tables 13-14)", "", tracks, ""]
    reference = "truth" if sensing.estimator == "truth" else f"ekf on {sensing.sensors.name}"
    out += estimation_section(presets, airframe, model, scores, reference)
    if study_dir is not None:
        out += ["## Tuning statistics", "",
                "J of the tuning flights (the trajectory starts); the picked trial is the one "
                "the validation flights chose (the full tracks under the same link conditions "
                "on further link seeds), its value the run's validation objective (the "
                "study's: the worst NRMSE of x, y and z, %, i.e. 100 - the worst goodness).",
                "", study_table(Path(study_dir)), ""]
    if plot_dir is not None:
        plot_dir = Path(plot_dir)
        plot_dir.mkdir(parents=True, exist_ok=True)
        plot_sweep(points, plot_dir / "vehicle-delay.png")
        out += ["## Plots", "", "![goodness against delay](vehicle-delay.png)", ""]
        for track in TRACKS:
            plot_flights(logs[track], plot_dir / f"vehicle-{track}.png")
            out += [f"![{track}](vehicle-{track}.png)", ""]
    return "\n".join(out)
