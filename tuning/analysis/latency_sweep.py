"""``quadsitl latency-sweep``: how much link delay each set of gains survives.

Every (gains, delay, loss) point is a real lockstep flight of a plant and an autopilot
process, with the delay (plus the jitter) applied to both directions of the link and the loss to
each. In lockstep the impairments act in simulated time, so a seed gives the same table, and
the points are independent: they run on any ``PointMap`` (threads here, a Dask cluster from the
CLI) and are put back in grid order. A set of gains survives a point when the flight did not
diverge and goodness is at least 90 % on every scored axis.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.control.gains import Gains, default_preset, load_gains
from autopilot.model import VehicleModel
from link.shaping import Impairment
from plant.airframe import Airframe
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.flights.link_schedule import link_schedule, loop_latencies_s
from tuning.flights.pairs import fly_over_link
from tuning.flights.setup import FlightSetup, Sensing
from tuning.scenarios import Scenario

SURVIVAL_GOODNESS_PCT = 90.0
_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}


def parse_durations(text: str) -> list[float]:
    """``0,2,5ms`` or ``0.01s,20ms`` as seconds; a bare number takes the unit of the last item."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    unit = re.fullmatch(r"[\d.]+\s*(s|ms|us)", items[-1]) if items else None
    default = _UNITS[unit.group(1)] if unit else 1.0
    out = []
    for item in items:
        m = re.fullmatch(r"([\d.]+)\s*(s|ms|us)?", item)
        if not m:
            raise ValueError(f"not a duration: {item!r} (use e.g. 5ms, 0.01s)")
        out.append(float(m.group(1)) * (_UNITS[m.group(2)] if m.group(2) else default))
    return out


def parse_fractions(text: str) -> list[float]:
    """``0,5%`` or ``0,0.05`` as fractions in [0, 1)."""
    out = []
    for item in (t.strip() for t in text.split(",") if t.strip()):
        value = float(item[:-1]) / 100.0 if item.endswith("%") else float(item)
        if not 0.0 <= value < 1.0:
            raise ValueError(f"loss must be in [0, 100) %, got {item!r}")
        out.append(value)
    return out


@dataclass(frozen=True)
class SweepPoint:
    """One flight of the sweep and what it scored; ``gains`` names the gains flown."""

    gains: str
    controller: str
    delay_s: float
    loss: float
    goodness_pct: dict
    loop_latency_p50_s: float | None
    diverged: bool
    objective: float

    @property
    def survived(self) -> bool:
        """Not diverged, and goodness at least ``SURVIVAL_GOODNESS_PCT`` on every scored axis."""
        return not self.diverged and all(
            math.isfinite(g) and g >= SURVIVAL_GOODNESS_PCT for g in self.goodness_pct.values())


# map_points(fn, calls) runs fn(*args) for every args of calls, anywhere, and yields
# (index into calls, result) as each finishes, in any order
PointMap = Callable[[Callable[..., SweepPoint], Sequence[tuple]], Iterable[tuple[int, SweepPoint]]]


def fly_point(scenario: Scenario, gains_name: str, gains: Gains, delay_s: float, jitter_s: float,
              loss: float, airframe: Airframe, model: VehicleModel, seed: int,
              fork: bool = False, inprocess: bool = False,
              sensing: Sensing | None = None) -> SweepPoint:
    """Fly one point of the sweep: a lockstep pair (spawned, or ``fork``ed from this warm
    process) with ``delay_s`` plus up to ``jitter_s`` and ``loss`` on both directions; or, with
    ``inprocess``, the compiled loop flying the same seeded impairments and float32 wire (the
    same flight, ``tuning.flights.inprocess``). ``sensing`` (default: ideal sensors, the truth)
    is what the plant senses and the autopilot flies on."""
    impairment = Impairment(delay_s, jitter_s, loss)
    setup = (sensing or Sensing()).apply(FlightSetup(
        scenario, gains, airframe, model, gains_name=gains_name, sensor_link=impairment,
        actuator_link=impairment, link_seed=seed))
    if inprocess:
        log = simulate(setup, wire_float32=True, end_diverged=True)
        config = setup.plant_config()
        flown = int(np.isfinite(log.odometry[:, 0, 0]).sum())  # a diverged flight ends early
        latencies = loop_latencies_s(link_schedule(config, setup.n_ticks), config.tick_us,
                                     1.0 / config.physics_rate_hz, flown)
        latency = float(np.percentile(latencies, 50)) if latencies.size else None
        link_diverged = False
    else:
        log, link = fly_over_link(setup, fork=fork)
        latency, link_diverged = link.get("loop_latency_p50_s"), link["diverged"]
    result = score(log)
    goodness = {axis: (m.goodness_pct if m.goodness_pct is not None else math.nan)
                for axis, m in result.metrics.items()}
    diverged = result.diverged or link_diverged
    return SweepPoint(gains_name, gains.controller, delay_s, loss, goodness, latency, diverged,
                      math.nan if diverged else result.objective.total)


def preset_gains(controllers: Sequence[str]) -> list[tuple[str, Gains]]:
    """(name, gains) of the default preset (the paper's GA gains) of each controller."""
    return [(default_preset(c), load_gains(default_preset(c))) for c in controllers]


def thread_map(jobs: int) -> PointMap:
    """A ``PointMap`` on ``jobs`` threads of this process (each waits on its own pair)."""
    def run(fn: Callable[..., SweepPoint], calls: Sequence[tuple]):
        with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            futures = {pool.submit(fn, *args): i for i, args in enumerate(calls)}
            for future in as_completed(futures):
                yield futures[future], future.result()
    return run


def sweep(scenario: Scenario, gains: Sequence[tuple[str, Gains]], delays_s: Sequence[float],
          jitter_s: float, losses: Sequence[float], airframe: Airframe, model: VehicleModel,
          seed: int = 0, jobs: int = 2, *, map_points: PointMap | None = None, fork: bool = False,
          inprocess: bool = False, sensing: Sensing | None = None,
          on_point: Callable[[SweepPoint], None] | None = None) -> list[SweepPoint]:
    """Fly every point; the points in (gains, loss, delay) order, the order of ``gains``.

    ``gains`` are (name, gains) pairs (``preset_gains`` for the controllers' presets). The
    points run on ``map_points`` (default ``thread_map(jobs)``, spawned pairs; a Dask client's
    map with ``fork`` for warm workers; ``inprocess`` flies the compiled loop instead of pairs)
    and are put back in grid order, so the result does not
    depend on where they ran; ``on_point`` is called as each one finishes (a progress bar).
    Every point senses as ``sensing`` says (``fly_point``; it travels with the point to the
    worker that flies it).
    """
    names = [name for name, _ in gains]
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise ValueError(f"gains named twice: {', '.join(twice)}")
    grid = [(scenario, name, g, d, jitter_s, loss, airframe, model, seed, fork, inprocess,
             sensing) for name, g in gains for loss in losses for d in delays_s]
    points: list[SweepPoint | None] = [None] * len(grid)
    for index, point in (map_points or thread_map(jobs))(fly_point, grid):
        points[index] = point
        if on_point is not None:
            on_point(point)
    return points


def largest_survived(points: list[SweepPoint]) -> dict[str, dict[float, float | None]]:
    """{gains: {loss: largest delay (s) such that it and every smaller delay survived}}, in the
    order the gains and losses first appear."""
    out: dict[str, dict[float, float | None]] = {}
    for name, loss in dict.fromkeys((p.gains, p.loss) for p in points):
        best = None
        for p in sorted((p for p in points if (p.gains, p.loss) == (name, loss)),
                        key=lambda p: p.delay_s):
            if not p.survived:
                break
            best = p.delay_s
        out.setdefault(name, {})[loss] = best
    return out


def format_sweep(points: list[SweepPoint], jitter_s: float) -> str:
    """The sweep as a text table, then the largest delay each set of gains survives."""
    axes = list(points[0].goodness_pct) if points else []
    width = max([len("gains")] + [len(p.gains) for p in points]) + 2
    lines = [f"{'gains':<{width}}{'delay_ms':>9}{'jitter_ms':>10}{'loss_%':>7}{'latency_ms':>11}"
             + "".join(f"{'good_' + a + '_%':>11}" for a in axes) + f"{'J':>12}  survived"]
    for p in points:
        latency = "-" if p.loop_latency_p50_s is None else f"{p.loop_latency_p50_s * 1e3:.1f}"
        good = "".join(f"{p.goodness_pct[a]:>11.2f}" if math.isfinite(p.goodness_pct[a])
                       else f"{'-':>11}" for a in axes)
        objective = f"{p.objective:.1f}" if math.isfinite(p.objective) else "-"
        lines.append(f"{p.gains:<{width}}{p.delay_s * 1e3:>9.1f}{jitter_s * 1e3:>10.1f}"
                     f"{p.loss * 100:>7.1f}{latency:>11}{good}{objective:>12}  "
                     f"{'yes' if p.survived else 'no'}")
    lines.append("largest delay survived (each direction; goodness >= 90 % on every axis):")
    for name, by_loss in largest_survived(points).items():
        parts = [f"loss {loss * 100:g} %: " + ("none" if d is None else f"{d * 1e3:g} ms")
                 for loss, d in by_loss.items()]
        lines.append(f"  {name}: " + ", ".join(parts))
    return "\n".join(lines)


def plot_sweep(points: list[SweepPoint], path: str | Path) -> Path:
    """Goodness (worst axis) and loop latency against delay, one line per gains and loss."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 6.5), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax_good, ax_lat = fig.subplots(2, 1, sharex=True)
    keys = list(dict.fromkeys((p.gains, p.loss) for p in points))
    for name, loss in keys:
        pts = sorted((p for p in points if (p.gains, p.loss) == (name, loss)),
                     key=lambda p: p.delay_s)
        delays = [p.delay_s * 1e3 for p in pts]
        worst = [min(p.goodness_pct.values()) if p.survived or not p.diverged else math.nan
                 for p in pts]
        label = f"{name}, loss {loss * 100:g} %"
        ax_good.plot(delays, worst, marker="o", label=label)
        ax_lat.plot(delays, [math.nan if p.loop_latency_p50_s is None else p.loop_latency_p50_s * 1e3
                             for p in pts], marker="o", label=label)
    ax_good.axhline(SURVIVAL_GOODNESS_PCT, color="k", linestyle=":", label="survival threshold")
    ax_good.set_ylabel("worst-axis goodness [%]")
    ax_good.set_title("tracking against link delay (missing points diverged)")
    ax_good.legend(fontsize=8)
    ax_lat.set_ylabel("loop latency p50 [ms]")
    ax_lat.set_xlabel("one-way delay, each direction [ms]")
    for ax in (ax_good, ax_lat):
        ax.grid(alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path
