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
* with a study directory, the tuning statistics per controller and algorithm.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

from autopilot.control.gains import Gains, load_gains, preset_names
from autopilot.model import VehicleModel
from link.shaping import Impairment
from plant.airframe import Airframe
from tuning.analysis.latency_sweep import largest_survived, plot_sweep, sweep
from tuning.analysis.objective import Weights, flight_objective
from tuning.analysis.plots import plot_flights
from tuning.analysis.robustness import robustness
from tuning.analysis.scoring import FlightScore, score
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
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


def vehicle_presets() -> list[tuple[str, Gains]]:
    """(name, gains) of the tuned presets that exist, then the baseline."""
    names = [n for n in TUNED if n in preset_names()] + [BASELINE]
    return [(n, load_gains(n)) for n in names]


def fly(name: str, gains: Gains, scenario: str, airframe: Airframe, model: VehicleModel,
        link: Impairment = Impairment()):
    """The in-process flight of ``gains`` on ``scenario`` over ``link`` (both directions)."""
    setup = FlightSetup(load_scenario(scenario), gains, airframe, model, gains_name=name,
                        sensor_link=link, actuator_link=link, link_seed=LINK_SEED)
    return simulate(setup, wire_float32=not link.perfect)


def _fmt(value: float | None, digits: int = 3) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _validation(stage: dict) -> str:
    if stage.get("validation_j") is None:
        return "-"
    return stage["validation_status"] if stage["validation_status"] != "ok" else \
        f"{stage['validation_j']:.5g}"


def _goodness(result: FlightScore) -> str:
    if result.diverged:
        return "diverged"
    return " / ".join(_fmt(result.metrics[a].goodness_pct, 2) for a in "xyz")


def step_table(presets: Sequence[tuple[str, Gains]], airframe: Airframe,
               model: VehicleModel) -> str:
    """Tables 6-9's columns on every ESC step scenario (the stepped axes only); J is the stepped
    loop's term of eq. (56) with the tuner's weights (``Weights()``)."""
    lines = ["| Preset | Scenario | Axis | Rise (s) | Overshoot % | Settling (s) | J |",
             "|---|---|---|---|---|---|---|"]
    for name, gains in presets:
        for scenario in STEPS:
            log = fly(name, gains, scenario, airframe, model)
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
                   model: VehicleModel) -> tuple[str, dict]:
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
                log = fly(name, gains, track, airframe, model, link)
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


def study_table(study_dir: Path) -> str:
    """Per controller and algorithm and loop: best, mean and std J, time and evaluations, as
    the paper's Tables 6-9 give them, from the study's run directories; and the trial the
    validation flights picked, with its J on them (the full tracks)."""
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
                   presets: Sequence[tuple[str, Gains]] | None = None) -> str:
    """The whole report as markdown; with ``plot_dir`` also its plots (PNG), linked from it.
    ``presets`` (name, gains) replaces ``vehicle_presets()``."""
    presets = vehicle_presets() if presets is None else list(presets)
    missing = [n for n in TUNED if n not in dict(presets)]
    tracks, scores, logs = tracking_table(presets, airframe, model)
    points = sweep(load_scenario("helix-esc"), presets, SWEEP_DELAYS_S, LINK.jitter_s,
                   [LINK.loss], airframe, model, seed=LINK_SEED, inprocess=True)
    survived = largest_survived(points)
    mismatch = robustness(load_scenario("helix-esc"), presets, airframe, model, MISMATCH,
                          MISMATCH)
    out = ["# The benchmark on the ST-450 as built", "",
           "Made by `quadsitl report vehicle` (tuning/analysis/vehicle_report.py): every flight "
           "in process through the ESCs and BLDC motors with the airframe's limits, the tracks "
           "in the paper's gusty wind (seed 1), the steps in its mean wind; link impairments "
           "with seed 1.", ""]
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
            step_table(presets, airframe, model), "",
            "## Tracking (the columns of Tables 13-14)", "", tracks, ""]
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
