"""Tuning quality at an equal evaluation budget: our GA and MPSO against two peers.

    python bench/bench_tuning_quality.py [--loops roll,position] [--budget 1000] [--seeds 10]
                                         [--population 50] [--json FILE]

Every optimizer minimizes the same objective, J of eq. (56) for one loop
(``TuningProblem.for_loop`` on the ``pd-ga`` gains, bounds [0, 100]), evaluated with
``evaluate_batch`` (one generation or swarm flies as one vectorized in-process flight), for
seeds 0..n-1 and at most ``--budget`` objective evaluations per run:

* ours GA (``tuning.search.ga``, population ``--population``);
* ours MPSO (``tuning.search.pso``, the default swarm of 10 * n_vars particles);
* scipy's ``differential_evolution`` (``polish=False``, population about ``--population``);
* pymoo's GA (population ``--population``, terminated after ``--budget`` evaluations).

The stopping tolerances are switched off, so each run spends its whole budget (DE only up to
the largest whole number of generations). Evaluations are counted as the objective's rows, for
every optimizer alike (scipy's ``nfev`` counts calls when ``vectorized=True``).

Figures printed, per loop and optimizer: the median, min and max of the best J of the runs,
the mean evaluations per run, the median wall time of a run, and the median against the best
peer median (the better of DE and pymoo's GA) in percent; then, for our two optimizers,
whether the median is within 1 % of that peer or better (the goal).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from tuning.search.problem import TuningProblem

OURS = ("ours GA", "ours MPSO")
PEERS = ("scipy DE", "pymoo GA")
GOAL = 0.01  # median best J within 1 % of the best peer median, or better


class CountedObjective:
    """J of a population ``(P, n_vars)`` by ``evaluate_batch``, counting the rows evaluated."""

    def __init__(self, problem: TuningProblem) -> None:
        self.problem = problem
        self.n_evaluations = 0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        from tuning.search.evaluators import evaluate_batch

        self.n_evaluations += x.shape[0]
        return evaluate_batch(self.problem, x).objective


def run_ours_ga(f: CountedObjective, budget: int, population: int, seed: int) -> float:
    from tuning.search import ga

    options = ga.GaOptions(population_size=population, max_generations=budget // population - 1,
                           function_tolerance=0.0, max_stall_generations=10**9)
    return ga.minimize(f, *f.problem.bounds, options, seed=seed).fun


def run_ours_mpso(f: CountedObjective, budget: int, population: int, seed: int) -> float:
    from tuning.search import pso

    swarm = pso.PsoOptions().resolved_swarm_size(f.problem.n_vars)  # the default, 10 * n_vars
    options = pso.PsoOptions(swarm_size=swarm, max_iterations=budget // swarm - 1,
                             function_tolerance=0.0, max_stall_iterations=10**9)
    return pso.minimize(f, *f.problem.bounds, options, seed=seed).fun


def run_scipy_de(f: CountedObjective, budget: int, population: int, seed: int) -> float:
    from scipy.optimize import differential_evolution

    lower, upper = f.problem.bounds
    popsize = max(1, population // f.problem.n_vars)  # DE's population is popsize * n_vars
    size = popsize * f.problem.n_vars
    result = differential_evolution(lambda x: f(x.T), list(zip(lower, upper)), popsize=popsize,
                                    maxiter=budget // size - 1, polish=False, rng=seed,
                                    vectorized=True, updating="deferred", tol=0, atol=0)
    return float(result.fun)


def run_pymoo_ga(f: CountedObjective, budget: int, population: int, seed: int) -> float:
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    class LoopProblem(Problem):
        def __init__(self) -> None:
            lower, upper = f.problem.bounds
            super().__init__(n_var=f.problem.n_vars, n_obj=1, xl=lower, xu=upper)

        def _evaluate(self, x, out, *args, **kwargs) -> None:
            out["F"] = f(x)[:, None]

    result = minimize(LoopProblem(), GA(pop_size=population), ("n_eval", budget), seed=seed,
                      verbose=False)
    return float(result.F[0])


OPTIMIZERS: dict[str, Callable[[CountedObjective, int, int, int], float]] = {
    "ours GA": run_ours_ga,
    "ours MPSO": run_ours_mpso,
    "scipy DE": run_scipy_de,
    "pymoo GA": run_pymoo_ga,
}


def loop_problem(loop: str) -> TuningProblem:
    """The tuning problem of ``loop`` on the ``pd-ga`` gains and the ST-450 airframe."""
    from autopilot.control.gains import load_gains
    from autopilot.model import load_model
    from plant.airframe import load_airframe
    from tuning.search.problem import TuningProblem

    return TuningProblem.for_loop(load_gains("pd-ga"), loop, load_airframe(), load_model())


def bench_loop(problem: TuningProblem, budget: int, seeds: int,
               population: int) -> dict[str, list[dict]]:
    """Per optimizer, one record per seed: best J, evaluations and wall time of the run."""
    lower, upper = problem.bounds
    CountedObjective(problem)(np.array([(lower + upper) / 2]))  # load compiled kernels
    runs: dict[str, list[dict]] = {}
    for name, run in OPTIMIZERS.items():
        runs[name] = []
        for seed in range(seeds):
            f = CountedObjective(problem)
            t0 = time.perf_counter()
            best = run(f, budget, population, seed)
            runs[name].append({"seed": seed, "best_j": best, "evaluations": f.n_evaluations,
                               "wall_s": time.perf_counter() - t0})
    return runs


def summarize(runs: dict[str, list[dict]]) -> dict[str, dict]:
    """Median/min/max best J, mean evaluations, median wall and the gap to the best peer."""
    stats = {}
    for name, records in runs.items():
        best = np.array([r["best_j"] for r in records])
        stats[name] = {"median": float(np.median(best)), "min": float(best.min()),
                       "max": float(best.max()),
                       "evaluations": float(np.mean([r["evaluations"] for r in records])),
                       "wall_s": float(np.median([r["wall_s"] for r in records]))}
    peer = min(stats[name]["median"] for name in PEERS)
    for entry in stats.values():
        entry["vs_peer"] = entry["median"] / peer - 1.0
    return stats


def print_loop(problem: TuningProblem, stats: dict[str, dict]) -> None:
    print(f"\n{problem.loop} ({', '.join(problem.names)}; scenario {problem.scenario.name})")
    print(f"  {'optimizer':<10} {'median J':>12} {'min J':>12} {'max J':>12} "
          f"{'evals':>7} {'wall s':>7} {'vs peer':>9}")
    for name, s in stats.items():
        print(f"  {name:<10} {s['median']:12.6g} {s['min']:12.6g} {s['max']:12.6g} "
              f"{s['evaluations']:7.0f} {s['wall_s']:7.2f} {s['vs_peer'] * 100:+8.3f}%")
    for name in OURS:
        verdict = "yes" if stats[name]["vs_peer"] <= GOAL else "no"
        print(f"  {name}: within 1 % of best peer: {verdict}")


def machine() -> str:
    import pymoo
    import scipy

    return (f"{os.cpu_count()} cpus, python {platform.python_version()}, numpy {np.__version__}, "
            f"scipy {scipy.__version__}, pymoo {pymoo.__version__}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loops", default="roll,position",
                        help="comma-separated loops: roll, pitch, yaw, altitude, position")
    parser.add_argument("--budget", type=int, default=1000, help="evaluations per run")
    parser.add_argument("--seeds", type=int, default=10, help="runs 0..n-1 per optimizer")
    parser.add_argument("--population", type=int, default=50,
                        help="population of both GAs, and DE's target")
    parser.add_argument("--json", metavar="FILE", help="also write the raw results here")
    args = parser.parse_args()
    loops = [loop.strip() for loop in args.loops.split(",") if loop.strip()]

    print(f"tuning quality at equal budget: {machine()}")
    print(f"budget {args.budget} evaluations per run, seeds 0..{args.seeds - 1}, "
          f"population {args.population}; vs peer = median / best peer median - 1 "
          f"(best of {' and '.join(PEERS)})")
    results = {}
    for loop in loops:
        problem = loop_problem(loop)
        runs = bench_loop(problem, args.budget, args.seeds, args.population)
        print_loop(problem, summarize(runs))
        results[loop] = runs
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"machine": machine(), "budget": args.budget, "seeds": args.seeds,
                       "population": args.population, "runs": results}, out, indent=1)


if __name__ == "__main__":
    main()
