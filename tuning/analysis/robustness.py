"""Robustness to model error: each set of gains flown by an autopilot that believes the wrong
mass and inertia.

The plant always simulates the true airframe; the autopilot's vehicle model
(``autopilot.model.VehicleModel``) has its ``mass_kg`` scaled by (1 + m) and each of its
inertias by (1 + i), for every combination of the errors m and i (fractions: -0.3 is a model
30 % lighter than the truth). Every point is one flight of the scenario, in process (the
compiled loop, fast) or as a lockstep pair of processes, scored by ``tuning.analysis.scoring``.
Errors at 0 give the model itself, so that row is the plain flight of the gains.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.control.gains import Gains
from autopilot.model import VehicleModel, scaled_model
from plant.airframe import Airframe
from tuning.analysis.scoring import score
from tuning.flights.log import FlightLog
from tuning.flights.setup import FlightSetup, Sensing
from tuning.scenarios import Scenario


@dataclass(frozen=True)
class RobustnessPoint:
    """One flight: ``gains`` believing mass and inertia off by ``mass_error`` and
    ``inertia_error`` (fractions), and what it scored (goodness per axis in %, NaN where the
    scenario has none; J NaN when the flight diverged)."""

    gains: str
    controller: str
    mass_error: float
    inertia_error: float
    goodness_pct: dict[str, float]
    objective: float
    diverged: bool


def parse_errors(text: str, flag: str) -> list[float]:
    """``-30%,0,+30%`` (or fractions, ``-0.3,0,0.3``) as fractions greater than -1."""
    out = []
    for item in (t.strip() for t in text.split(",")):
        try:
            value = float(item[:-1]) / 100.0 if item.endswith("%") else float(item)
        except ValueError:
            raise ValueError(f"{flag}: not a percentage: {item!r} (use e.g. -30%,0,+30%)") from None
        if not (math.isfinite(value) and value > -1.0):
            raise ValueError(f"{flag}: {item} is out of range (accepted: > -100 %, finite)")
        out.append(value)
    if len(set(out)) != len(out):
        raise ValueError(f"{flag}: a value given twice in {text!r}")
    return out


def believed_model(model: VehicleModel, mass_error: float, inertia_error: float) -> VehicleModel:
    """``model`` with its mass scaled by (1 + ``mass_error``) and each inertia by
    (1 + ``inertia_error``); the model itself (same name too) when both are 0."""
    return scaled_model(model, 1.0 + mass_error, 1.0 + inertia_error)


def setup_of(scenario: Scenario, gains_name: str, gains: Gains, airframe: Airframe,
             model: VehicleModel, mass_error: float, inertia_error: float,
             sensing: Sensing | None = None) -> FlightSetup:
    """The flight of one point: the true ``airframe``, the autopilot believing the scaled model,
    sensing as ``sensing`` says (default: ideal sensors, the truth)."""
    return (sensing or Sensing()).apply(FlightSetup(
        scenario, gains, airframe, believed_model(model, mass_error, inertia_error),
        gains_name=gains_name))


def fly(setup: FlightSetup, lockstep: bool = False) -> FlightLog:
    """The log of ``setup`` flown in process, or as a lockstep pair of processes."""
    if lockstep:
        from tuning.flights.pairs import fly_over_link
        return fly_over_link(setup)[0]
    from tuning.flights.inprocess import simulate
    return simulate(setup)


def fly_point(scenario: Scenario, gains_name: str, gains: Gains, airframe: Airframe,
              model: VehicleModel, mass_error: float, inertia_error: float,
              lockstep: bool = False, sensing: Sensing | None = None) -> RobustnessPoint:
    """Fly and score one point."""
    result = score(fly(setup_of(scenario, gains_name, gains, airframe, model, mass_error,
                                inertia_error, sensing), lockstep))
    goodness = {axis: (m.goodness_pct if m.goodness_pct is not None else math.nan)
                for axis, m in result.metrics.items()}
    return RobustnessPoint(gains_name, gains.controller, mass_error, inertia_error, goodness,
                           math.nan if result.diverged else result.objective.total,
                           result.diverged)


def robustness(scenario: Scenario, gains: Sequence[tuple[str, Gains]], airframe: Airframe,
               model: VehicleModel, mass_errors: Sequence[float], inertia_errors: Sequence[float],
               *, lockstep: bool = False, jobs: int = 1,
               sensing: Sensing | None = None) -> list[RobustnessPoint]:
    """Every (gains, mass error, inertia error) point, in that order, each sensing as
    ``sensing`` says; lockstep pairs ``jobs`` at a time (in-process flights run one after the
    other, each takes milliseconds)."""
    grid = [(scenario, name, g, airframe, model, m, i, lockstep, sensing)
            for name, g in gains for m in mass_errors for i in inertia_errors]
    if not lockstep or jobs <= 1:
        return [fly_point(*args) for args in grid]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(lambda args: fly_point(*args), grid))


def format_robustness(points: Sequence[RobustnessPoint]) -> str:
    """The points as a text table: gains, mass and inertia error in %, goodness, J, diverged."""
    axes = list(points[0].goodness_pct) if points else []
    width = max([len("gains")] + [len(p.gains) for p in points]) + 2
    lines = [f"{'gains':<{width}}{'mass_%':>7}{'inertia_%':>10}"
             + "".join(f"{'good_' + a + '_%':>11}" for a in axes) + f"{'J':>12}  diverged"]
    for p in points:
        good = "".join(f"{p.goodness_pct[a]:>11.2f}" if math.isfinite(p.goodness_pct[a])
                       else f"{'-':>11}" for a in axes)
        objective = f"{p.objective:.1f}" if math.isfinite(p.objective) else "-"
        lines.append(f"{p.gains:<{width}}{p.mass_error * 100:>+7g}{p.inertia_error * 100:>+10g}"
                     f"{good}{objective:>12}  {'yes' if p.diverged else 'no'}")
    return "\n".join(lines)


def as_records(points: Sequence[RobustnessPoint]) -> list[dict]:
    """The points as JSON-ready dicts (percent at this edge, None for NaN)."""
    def finite(value: float) -> float | None:
        return value if math.isfinite(value) else None
    return [{"gains": p.gains, "controller": p.controller,
             "mass_pct": round(p.mass_error * 100, 9), "inertia_pct": round(p.inertia_error * 100, 9),
             "J": finite(p.objective),
             "diverged": p.diverged,
             "goodness_pct": {a: finite(g) for a, g in p.goodness_pct.items()}} for p in points]


def worst_goodness(point: RobustnessPoint) -> float:
    """The point's lowest goodness over its axes (%); -inf when it diverged."""
    values = [g for g in point.goodness_pct.values() if math.isfinite(g)]
    return -math.inf if point.diverged or not values else min(values)


def heatmap(points: Sequence[RobustnessPoint], path: str | Path, title: str = "") -> Path:
    """A PNG of the grid: one panel per gains, mass error across, inertia error up, each cell
    coloured and labelled by its worst axis's goodness (%, ``DIV`` where it diverged)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = list(dict.fromkeys(p.gains for p in points))
    masses = sorted({p.mass_error for p in points})
    inertias = sorted({p.inertia_error for p in points})
    figure = Figure(figsize=(3.2 * len(names) + 1.2, 3.4), layout="constrained")
    canvas = FigureCanvasAgg(figure)
    axes = figure.subplots(1, len(names), squeeze=False)[0]
    image = None
    for ax, name in zip(axes, names):
        grid = np.full((len(inertias), len(masses)), np.nan)
        for p in points:
            if p.gains == name:
                grid[inertias.index(p.inertia_error), masses.index(p.mass_error)] = \
                    worst_goodness(p)
        shown = np.clip(np.where(np.isfinite(grid), grid, 0.0), 80.0, 100.0)
        image = ax.imshow(shown, origin="lower", cmap="RdYlGn", vmin=80.0, vmax=100.0)
        for (i, j), value in np.ndenumerate(grid):
            ax.text(j, i, "DIV" if not np.isfinite(value) else f"{value:.1f}", ha="center",
                    va="center", fontsize=9)
        ax.set_xticks(range(len(masses)), [f"{m * 100:+g}" for m in masses])
        ax.set_yticks(range(len(inertias)), [f"{i * 100:+g}" for i in inertias])
        ax.set_xlabel("mass error of the model (%)")
        ax.set_ylabel("inertia error of the model (%)")
        ax.set_title(name, fontsize=10)
    figure.colorbar(image, ax=list(axes), label="worst-axis goodness (%), clipped to 80-100")
    if title:
        figure.suptitle(title, fontsize=10)
    path = Path(path)
    canvas.print_png(str(path))
    return path
