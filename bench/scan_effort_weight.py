"""Where the optimum of J lies as the effort weight w changes: the scan behind Weights' default.

    python bench/scan_effort_weight.py [--controller pd] [--points 40]

For each loop (roll, yaw, altitude) a log-spaced grid of the loop's two gains is flown as one
batch, and for each weight w the grid point with the least J = int(t|e| + w U^2) dt is
printed with its time-weighted error and effort parts, beside the paper's tuned gains
(Table 10 for PD). The paper does not give its weights; this shows which w puts the optimum
near its gains.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from autopilot.control.gains import load_gains
from autopilot.model import load_model
from plant.airframe import load_airframe
from tuning.analysis.objective import Weights
from tuning.analysis.paper_tables import READ_GAIN_TABLES
from tuning.search.evaluators import evaluate_batch
from tuning.search.problem import TuningProblem

WEIGHTS = (1.0, 1e-1, 1e-2, 1e-3, 1e-4, 0.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="pd", choices=("pd", "smc", "bsc"))
    parser.add_argument("--points", type=int, default=40, help="grid points per gain")
    args = parser.parse_args()
    airframe = load_airframe()
    grid = np.geomspace(0.05, 100.0, args.points)
    candidates = np.array([(a, b) for a in grid for b in grid])
    table, paper = READ_GAIN_TABLES[args.controller]
    print(f"{args.controller.upper()}: {args.points} x {args.points} grid in [0.05, 100] per gain; "
          f"paper ({table}, GA row) beside each loop")
    for loop in ("roll", "yaw", "altitude"):
        problem = TuningProblem.for_loop(load_gains(f"{args.controller}-ga"), loop, airframe,
                                         load_model(), Weights(0.0))
        error_part = evaluate_batch(problem, candidates).objective
        heavy = dataclasses.replace(problem, weights=Weights(1.0))
        effort_part = evaluate_batch(heavy, candidates).objective - error_part
        print(f"\n{loop} (paper {paper['ga'][loop][0]:g}, {paper['ga'][loop][1]:g}):")
        print(f"  {'w':>7} {'gain 1':>8} {'gain 2':>8} {'J':>11} {'int t|e|':>11} {'int U^2':>11}")
        for w in WEIGHTS:
            j = np.where(error_part < 1e9, error_part + w * effort_part, np.inf)
            i = int(np.argmin(j))
            print(f"  {w:7.0e} {candidates[i, 0]:8.2f} {candidates[i, 1]:8.2f} {j[i]:11.4g} "
                  f"{error_part[i]:11.4g} {effort_part[i]:11.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
