"""Which reading of the paper's SMC and BSC (eq. 22-50, Tables 11-12) gives its step rows
(Tables 6-9)? A systematic search, flown with the project's own kernels (issue 12).

    python bench/paper_readings.py [--markdown FILE]

A reading says where each controller's gains come from and how its law is flown:

* ``table``: ``captioned`` (SMC from Table 11, BSC from Table 12, as the captions say) or
  ``swapped`` (the two tables trade places, as a whole table can move in typesetting);
* ``roles``: each loop's two gains as printed, or trading places (slope against reaching
  gain, c1 against c2);
* ``law``: the project's derived law or the print's (SMC: the ``+k1 y'`` rate term of
  (30)-(33); BSC: the second error of (42) in (47)-(50));
* ``factors``: the inversion ``exact`` or with the printed b1 = l/Ix, b2 = l/Iy, b3 = 1/Iz
  of eq. (34) in a plant that takes U2-U4 as torques (the reading under which PD matches);
* ``switch`` (SMC): the pure sign of eq. (28) or a boundary layer of width 0.1 ... 2;
* ``units``: angle errors in radians or in degrees; ``thrust``: the thrust bound in m g.

Every combination of table, law, factors and switch is flown (the full grid), then each of
roles, units and thrust changed alone from the best of the grid. Each reading flies the
paper's four step scenarios (roll, pitch, yaw, altitude) with the GA and the PSO gains: 8 rows
per controller. A row matches when rise and settling time are within 20 % and overshoot within
2 points of the print. The table swap moves both controllers at once, so the total counts PD's
8 rows (flown with their presets) with the best SMC and BSC readings of the same table.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import sys
import time

from autopilot.control.gains import gains_from_mapping, gains_mapping, load_gains
from autopilot.model import load_model
from plant.airframe import load_airframe
from tuning.analysis.paper_tables import GAIN_TABLES, STEP_TABLES, step_row_matches
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario

LOOPS = ("roll", "pitch", "yaw", "altitude")
ALGOS = ("ga", "pso")
FIELDS = {"smc": ("k1", "k2"), "bsc": ("c1", "c2")}
SWITCHES = (0.0, 0.1, 0.5, 1.0, 2.0)


@dataclasses.dataclass(frozen=True)
class Reading:
    """One way of reading the print for one controller (see the module docstring)."""

    controller: str
    table: str = "captioned"
    roles: str = "printed"
    law: str = "derived"
    factors: str = "exact"
    switch: float = 0.5
    units: str = "rad"
    thrust: float = 2.0

    def label(self) -> str:
        parts = [self.table, f"law {self.law}", f"factors {self.factors}"]
        if self.controller == "smc":
            parts.append("sign" if self.switch == 0 else f"sat {self.switch:g}")
        if self.roles != "printed":
            parts.append("roles swapped")
        if self.units != "rad":
            parts.append("degrees")
        if self.thrust != 2.0:
            parts.append(f"thrust {self.thrust:g} m g")
        return ", ".join(parts)

    def gains(self, algo: str):
        """The gains of this reading for the ``algo`` row (GA or PSO)."""
        source = self.controller if self.table == "captioned" else \
            {"smc": "bsc", "bsc": "smc"}[self.controller]
        printed = GAIN_TABLES[source][1][algo]
        data = gains_mapping(load_gains(f"{self.controller}-{algo}"))
        first, second = FIELDS[self.controller]
        for loop in LOOPS:
            a, b = printed[loop]
            if self.roles != "printed":
                a, b = b, a
            data[loop] = {first: float(a), second: float(b)}
            if self.controller == "smc":
                data[loop]["boundary"] = self.switch
        for loop in ("x", "y"):
            data[loop] = {"kp": float(printed[loop][0]), "kd": float(printed[loop][1])}
        options = {**data["options"], "input_factors": self.factors, "law_angle_unit": self.units,
                   "max_thrust_to_weight": self.thrust, "smc_rate_term": "derived",
                   "bsc_second_error": "derived"}
        options["smc_rate_term" if self.controller == "smc" else "bsc_second_error"] = self.law
        data["options"] = options
        return gains_from_mapping(data, f"reading {self.label()}")


class Flights:
    """Flies step rows in process (the flights of ``tuning.analysis.paper_report.step_rows``,
    with a reading's gains instead of a preset's); counts them."""

    def __init__(self) -> None:
        self.airframe, self.model = load_airframe(), load_model()
        self.scenarios = {loop: load_scenario(f"step-{loop}") for loop in LOOPS}
        self.flown = 0

    def row(self, gains, loop: str) -> tuple[float | None, float | None, float | None]:
        scenario = self.scenarios[loop]
        self.flown += 1
        m = score(simulate(FlightSetup(scenario, gains, self.airframe, self.model))).metrics[
            scenario.reference.axes[0]]
        return m.rise_time_s, m.overshoot_pct, m.settling_time_s

    def reading(self, reading: Reading) -> tuple[int, list[str]]:
        """(rows matched, one cell per row) of ``reading``."""
        matched, cells = 0, []
        for algo in ALGOS:
            gains = reading.gains(algo)
            for loop in LOOPS:
                rise, over, settle = self.row(gains, loop)
                ok = step_row_matches(rise, over, settle,
                                      STEP_TABLES[loop][1][f"{reading.controller}-{algo}"])
                matched += ok
                cells.append(_cell(rise, over, settle, ok))
        return matched, cells


def _cell(rise, over, settle, ok: bool) -> str:
    if rise is None or not math.isfinite(rise):
        return "diverged" if rise is None else "no rise"
    settled = f"{settle:.3f}" if settle is not None and math.isfinite(settle) else "unsettled"
    return f"{rise:.3f}/{over:.1f}/{settled}{' *' if ok else ''}"


def grid(controller: str) -> list[Reading]:
    switches = SWITCHES if controller == "smc" else (0.5,)
    return [Reading(controller, table, law=law, factors=factors, switch=switch)
            for table, law, factors, switch in itertools.product(
                ("captioned", "swapped"), ("derived", "printed"), ("exact", "printed"), switches)]


def alone(best: Reading) -> list[Reading]:
    """Each of the remaining readings changed alone from ``best``."""
    return [dataclasses.replace(best, roles="swapped"), dataclasses.replace(best, units="deg"),
            dataclasses.replace(best, thrust=1.5), dataclasses.replace(best, thrust=3.0)]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--markdown", metavar="FILE", help="also write the tables as Markdown")
    args = p.parse_args()
    flights, start = Flights(), time.perf_counter()
    header = ["controller", "reading"] + [f"{loop} {algo}" for algo in ALGOS for loop in LOOPS] \
        + ["matched"]
    rows: list[list[str]] = []
    best: dict[tuple[str, str], tuple[int, Reading]] = {}
    for controller in ("bsc", "smc"):
        tried = grid(controller)
        for reading in tried:
            matched, cells = flights.reading(reading)
            rows.append([controller, reading.label(), *cells, f"{matched}/8"])
            key = (controller, reading.table)
            if key not in best or matched > best[key][0]:
                best[key] = (matched, reading)
        top = max((best[(controller, t)] for t in ("captioned", "swapped")), key=lambda b: b[0])
        for reading in alone(top[1]):
            matched, cells = flights.reading(reading)
            rows.append([controller, reading.label(), *cells, f"{matched}/8"])
    pd_matched = sum(step_row_matches(*flights.row(load_gains(f"pd-{algo}"), loop),
                                      STEP_TABLES[loop][1][f"pd-{algo}"])
                     for algo in ALGOS for loop in LOOPS)
    print("Cells: rise s / overshoot % / settling s, * = within 20 % / 2 points of the print.")
    print(_text_table(header, rows))
    print(f"\nPD (presets pd-ga, pd-pso): {pd_matched}/8 rows")
    summary = []
    for table in ("captioned", "swapped"):
        b, s = best[("bsc", table)], best[("smc", table)]
        total = pd_matched + b[0] + s[0]
        summary.append(f"tables {table}: {total}/24 rows (PD {pd_matched}, BSC {b[0]} with "
                       f"{b[1].label()}; SMC {s[0]} with {s[1].label()})")
    print("\n".join(["best of the grid per table reading:"] + [f"  {s}" for s in summary]))
    print(f"\n{flights.flown} step flights in {time.perf_counter() - start:.0f} s")
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write("# The readings of the paper's SMC and BSC, searched\n\nGenerated by `python "
                    "bench/paper_readings.py --markdown docs/paper-readings.md` (see "
                    "docs/paper-reproduction.md). Cells: rise s / overshoot % / settling s of "
                    "the step, * = within 20 % / 2 points of Tables 6-9.\n\n"
                    + _markdown_table(header, rows) + "\n\n" + "\n\n".join(summary) + "\n")
    return 0


def _text_table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in [header, *rows])


def _markdown_table(header: list[str], rows: list[list[str]]) -> str:
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                     + ["| " + " | ".join(r) + " |" for r in rows])


if __name__ == "__main__":
    sys.exit(main())
