"""Genetic algorithm with the semantics of MATLAB's ``ga`` for bound-constrained problems.

The optimizer is driven through an ask/tell interface so any evaluator (in-process, SITL pairs,
a Dask cluster) can compute the objective values::

    ga = GeneticAlgorithm(lower, upper, GaOptions(), seed=0)
    while not ga.done:
        pop = ga.ask()                  # (population_size, n_vars), always within the bounds
        ga.tell(evaluate(pop))          # objective values, minimized
    ga.best_x, ga.best_f, ga.stop_reason

It follows ``tuning.search.optimizer.Optimizer``: its generation counter is ``iteration``, the
evaluation counter ``evaluations`` and the generation limit ``max_iterations`` (the resolved
``GaOptions.max_generations``).

One generation follows MATLAB's ``stepGA`` for a single population:

1. **Fitness scaling** (``fitscalingrank``): the individuals are sorted by score (stable sort, ties
   keep population order) and the one of rank ``r`` (1 = best) gets expectation ``1/sqrt(r)``,
   normalized to sum to the number of parents needed.
2. **Selection** (``selectionstochunif``): one uniform random start in ``[0, 1/n_parents)`` and
   ``n_parents`` equal steps of ``1/n_parents`` along the cumulative, normalized expectation line.
   The selected parents are then shuffled (``randperm``) as ``stepGA`` does.
3. **Elitism**: the ``elite_count`` best individuals pass unchanged to the next generation.
4. **Crossover** (``crossoverscattered``): ``round(crossover_fraction * (N - elite_count))``
   children, each from two consecutive shuffled parents with a random binary mask (gene from the
   first parent where ``rand > 0.5``, from the second otherwise). A child of two in-bound parents
   is in bounds.
5. **Mutation** (adaptive-feasible style, a documented simplification of
   ``mutationadaptfeasible``): the remaining children are their parent moved by a step of length
   ``sqrt(scale)`` along a random unit (Gaussian) direction in coordinates normalized by
   ``upper - lower`` (the square root as in MATLAB's mesh-adaptive directions, whose poll length
   is the square root of the mesh size; measured here it halves the median Rastrigin 4-D result
   against a step of ``scale``). A
   component that would push a parent sitting on a bound out of the box is zeroed first (a
   projection on the tangent cone of the active bounds, so points on a bound can still slide along
   it, like MATLAB's tangent-cone directions), and if the full step would still leave the box it is
   shortened to the largest feasible step along that direction. MATLAB instead draws its
   directions from a random positive basis plus the tangent cone and shrinks the step until the
   point is feasible. ``scale`` starts at 1 and, as in MATLAB, from generation 3 on is
   multiplied by 4 (capped at 1) when the best value improved in the last generation and divided
   by 4 (floored at ``sqrt(eps)``) otherwise. Children are always within the bounds.

The next population is ``[elites; crossover children; mutation children]`` as in MATLAB.

The initial population is uniform within the bounds (``gacreationuniform``), its first rows
the ``initial`` ones if given (``InitialPopulationMatrix``).

Stopping (checked after every ``tell``; generation 0 is the initial population, so at most
``max_generations + 1`` populations are evaluated, as in MATLAB):

- ``"max generations"``: ``generation >= max_generations``.
- ``"stall generations"``: from generation ``W = max_stall_generations`` on, the best value has
  not changed at all over the last ``W`` generations (MATLAB's exit flag 3, "the value of the
  fitness function did not change in MaxStallGenerations generations").
- ``"function tolerance"``: from generation ``W`` on,
  ``|B[g-W] - B[g]| / (W * max(1, |B[g]|)) <= function_tolerance`` with ``B`` the best value per
  generation: the average relative change over the window, MATLAB's default ``StallTest =
  'totalChange'`` since R2014a (exit flag 1). Checked after the stall rule, so a flat objective
  reports ``"stall generations"``.

Table 3 of the paper lists ``Elite count 2.5``: that is MATLAB's default formula ``0.05 *
PopulationSize`` for 50 individuals, which MATLAB rounds up, so the default here is
``ceil(0.05 * population_size) = 3``. Table 3's migration fraction (0.2) and interval (20) are
MATLAB defaults that only act between subpopulations (``PopulationSize`` given as a vector); with
one population they have no effect, here as in MATLAB. They are accepted and validated only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from tuning.search.optimizer import place_initial

__all__ = ["STOP_REASONS", "GaOptions", "GaResult", "GeneticAlgorithm", "minimize"]

STOP_REASONS = ("max generations", "stall generations", "function tolerance")

_SQRT_EPS = math.sqrt(np.finfo(float).eps)


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _is_real(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


@dataclass(frozen=True)
class GaOptions:
    """Options of :class:`GeneticAlgorithm`; defaults are the paper's Table 3 / MATLAB's.

    - ``population_size`` (50): individuals per generation, integer >= 2.
    - ``max_generations`` (None -> ``100 * n_vars``, MATLAB's default and Table 3's
      ``N_var * 100``): integer >= 1.
    - ``elite_count`` (None -> ``ceil(0.05 * population_size)``, MATLAB's default; Table 3's
      printed 2.5 is ``0.05 * 50`` before rounding up, i.e. 3): integer in
      ``[0, population_size]``.
    - ``crossover_fraction`` (0.8): fraction of the non-elite children made by crossover, in
      ``[0, 1]``.
    - ``function_tolerance`` (1e-6): finite, >= 0; see the module docstring for the rule.
    - ``max_stall_generations`` (50): window ``W`` of the stall and tolerance tests, integer >= 1.
    - ``migration_fraction`` (0.2, in ``[0, 1]``) and ``migration_interval`` (20, integer >= 1):
      no effect with a single population (as in MATLAB); validated and kept for the record.
    """

    population_size: int = 50
    max_generations: int | None = None
    elite_count: int | None = None
    crossover_fraction: float = 0.8
    function_tolerance: float = 1e-6
    max_stall_generations: int = 50
    migration_fraction: float = 0.2
    migration_interval: int = 20

    def __post_init__(self):
        if not _is_int(self.population_size) or self.population_size < 2:
            raise ValueError(
                f"population_size must be an integer >= 2, got {self.population_size!r}"
            )
        if self.max_generations is not None and (
            not _is_int(self.max_generations) or self.max_generations < 1
        ):
            raise ValueError(
                f"max_generations must be None (100 * n_vars) or an integer >= 1, "
                f"got {self.max_generations!r}"
            )
        if self.elite_count is not None and (
            not _is_int(self.elite_count) or not 0 <= self.elite_count <= self.population_size
        ):
            raise ValueError(
                f"elite_count must be None (ceil(0.05 * population_size)) or an integer in "
                f"[0, population_size={self.population_size}], got {self.elite_count!r}"
            )
        if not _is_real(self.crossover_fraction) or not 0.0 <= self.crossover_fraction <= 1.0:
            raise ValueError(
                f"crossover_fraction must be a number in [0, 1], got {self.crossover_fraction!r}"
            )
        if (
            not _is_real(self.function_tolerance)
            or not math.isfinite(self.function_tolerance)
            or self.function_tolerance < 0
        ):
            raise ValueError(
                f"function_tolerance must be a finite number >= 0, got {self.function_tolerance!r}"
            )
        if not _is_int(self.max_stall_generations) or self.max_stall_generations < 1:
            raise ValueError(
                f"max_stall_generations must be an integer >= 1, got {self.max_stall_generations!r}"
            )
        if not _is_real(self.migration_fraction) or not 0.0 <= self.migration_fraction <= 1.0:
            raise ValueError(
                f"migration_fraction must be a number in [0, 1], got {self.migration_fraction!r}"
            )
        if not _is_int(self.migration_interval) or self.migration_interval < 1:
            raise ValueError(
                f"migration_interval must be an integer >= 1, got {self.migration_interval!r}"
            )

    def resolved_max_generations(self, n_vars: int) -> int:
        """``max_generations``, or MATLAB's default ``100 * n_vars`` when it is None."""
        return int(self.max_generations) if self.max_generations is not None else 100 * n_vars

    def resolved_elite_count(self) -> int:
        """``elite_count``, or MATLAB's default ``ceil(0.05 * population_size)`` when None."""
        if self.elite_count is not None:
            return int(self.elite_count)
        return math.ceil(0.05 * self.population_size)

    def counts(self) -> tuple[int, int, int]:
        """``(elite, crossover, mutation)`` children per generation, as MATLAB's ``stepGA``.

        ``crossover = round(crossover_fraction * (N - elite))`` (round half away from zero, like
        MATLAB's ``round``) and ``mutation = N - elite - crossover``.
        """
        n = self.population_size
        elite = self.resolved_elite_count()
        x = self.crossover_fraction * (n - elite)
        n_xover = math.floor(x + 0.5)
        return elite, n_xover, n - elite - n_xover


def rank_scaling(scores: np.ndarray, n_parents: int) -> np.ndarray:
    """MATLAB's ``fitscalingrank``: expectation ``1/sqrt(rank)`` summing to ``n_parents``.

    ``scores`` are minimized; ranks come from a stable sort (ties keep population order).
    Returns the expectation of each individual in population order.
    """
    scores = np.asarray(scores, dtype=float)
    order = np.argsort(scores, kind="stable")
    expectation = np.empty(scores.size)
    expectation[order] = 1.0 / np.sqrt(np.arange(1, scores.size + 1))
    return n_parents * expectation / expectation.sum()


def stochastic_uniform(expectation: np.ndarray, n_parents: int, rng: np.random.Generator) -> np.ndarray:
    """MATLAB's ``selectionstochunif``: indices of ``n_parents`` parents.

    Lays the individuals on a line with lengths proportional to their expectation, draws one
    uniform start in ``[0, 1/n_parents)`` and takes ``n_parents`` equal steps of ``1/n_parents``;
    each step selects the individual whose section it falls into. Indices come out in population
    order (callers shuffle them).
    """
    wheel = np.cumsum(expectation) / np.sum(expectation)
    step = 1.0 / n_parents
    positions = rng.random() * step + step * np.arange(n_parents)
    idx = np.searchsorted(wheel, positions, side="right")
    return np.minimum(idx, expectation.size - 1)


def _max_feasible_step(x: np.ndarray, d: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Largest ``t >= 0`` per row such that ``x + t * d`` stays within the bounds."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t_up = np.where(d > 0, (upper - x) / d, np.inf)
        t_lo = np.where(d < 0, (lower - x) / d, np.inf)
    t = np.minimum(t_up, t_lo).min(axis=1)
    return np.maximum(t, 0.0)


@dataclass
class GaResult:
    """Outcome of :func:`minimize`: best point and value, stop reason, counts and history."""

    x: np.ndarray
    fun: float
    stop_reason: str
    generations: int
    evaluations: int
    history: list


class GeneticAlgorithm:
    """Bound-constrained GA with MATLAB ``ga`` semantics behind ``ask()``/``tell()``.

    See the module docstring for the steps of a generation and the stopping rules. Attributes
    after each ``tell``: ``done``, ``stop_reason`` (None or one of :data:`STOP_REASONS`),
    ``best_x``, ``best_f``, ``iteration`` (the generation: 0 after the initial population),
    ``evaluations``, ``max_iterations`` (the resolved ``GaOptions.max_generations``),
    ``history`` (one dict per generation: ``generation``, ``best_f``, ``mean_f`` over the finite
    values). Only ``np.random.default_rng(seed)`` is used, so a seed fixes the run; ``state()`` /
    ``from_state()`` checkpoint and resume it bit for bit.
    """

    def __init__(self, bounds_lower, bounds_upper, options: GaOptions | None = None, seed=0,
                 initial=None):
        lower = np.atleast_1d(np.asarray(bounds_lower, dtype=float)).copy()
        upper = np.atleast_1d(np.asarray(bounds_upper, dtype=float)).copy()
        if lower.ndim != 1 or lower.shape != upper.shape or lower.size == 0:
            raise ValueError(
                f"bounds_lower and bounds_upper must be 1-D of the same non-zero length, "
                f"got shapes {lower.shape} and {upper.shape}"
            )
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ValueError("bounds_lower and bounds_upper must be finite")
        if np.any(lower > upper):
            raise ValueError("bounds_lower must be <= bounds_upper in every component")
        self.options = options if options is not None else GaOptions()
        if not isinstance(self.options, GaOptions):
            raise TypeError(f"options must be a GaOptions, got {type(self.options).__name__}")
        self.lower, self.upper = lower, upper
        self.n_vars = lower.size
        self.max_iterations = self.options.resolved_max_generations(self.n_vars)
        self.elite_count, self.n_crossover, self.n_mutation = self.options.counts()
        self._rng = np.random.default_rng(seed)
        self.iteration = -1  # the generation; becomes 0 once the initial population is told
        self.evaluations = 0
        self.done = False
        self.stop_reason: str | None = None
        self.best_x: np.ndarray | None = None
        self.best_f = math.inf
        self._best_hist: list[float] = []
        self._mean_hist: list[float] = []
        self._mutation_scale = 1.0
        n = self.options.population_size
        # gacreationuniform: uniform within the bounds; ``initial`` rows first
        # (MATLAB's InitialPopulationMatrix)
        self._population = lower + self._rng.random((n, self.n_vars)) * (upper - lower)
        place_initial(self._population, initial, lower, upper)

    # ----------------------------------------------------------------- ask / tell
    def ask(self) -> np.ndarray:
        """The population to evaluate next, shape ``(population_size, n_vars)`` (a copy)."""
        if self.done:
            raise RuntimeError(f"the GA has stopped ({self.stop_reason}); nothing to ask")
        return self._population.copy()

    def tell(self, fitness) -> None:
        """Take the objective values of the last ``ask()`` population and advance a generation.

        Non-finite values (NaN, +-inf) are treated as +inf: ranked last, never best.
        """
        if self.done:
            raise RuntimeError(f"the GA has stopped ({self.stop_reason}); nothing to tell")
        scores = np.asarray(fitness, dtype=float).reshape(-1)
        if scores.size != self._population.shape[0]:
            raise ValueError(
                f"fitness must have one value per individual ({self._population.shape[0]}), "
                f"got {scores.size}"
            )
        finite = np.isfinite(scores)
        scores = np.where(finite, scores, np.inf)
        self.iteration += 1
        self.evaluations += scores.size
        i_best = int(np.argmin(scores))
        if self.best_x is None or scores[i_best] < self.best_f:
            self.best_f = float(scores[i_best])
            self.best_x = self._population[i_best].copy()
        self._best_hist.append(self.best_f)
        self._mean_hist.append(float(scores[finite].mean()) if finite.any() else math.inf)
        self._check_stop()
        if not self.done:
            self._population = self._next_population(self._population, scores)

    @property
    def history(self) -> list[dict]:
        """Per generation: ``{"generation", "best_f", "mean_f"}`` (mean over finite values)."""
        return [
            {"generation": g, "best_f": b, "mean_f": m}
            for g, (b, m) in enumerate(zip(self._best_hist, self._mean_hist))
        ]

    # ----------------------------------------------------------------- steps
    def _check_stop(self) -> None:
        g = self.iteration
        w = self.options.max_stall_generations
        if g >= self.max_iterations:
            self.done, self.stop_reason = True, "max generations"
            return
        if g >= w:
            b_old, b_new = self._best_hist[g - w], self._best_hist[g]
            if b_old == b_new:
                self.done, self.stop_reason = True, "stall generations"
            elif math.isfinite(b_old) and math.isfinite(b_new):
                change = abs(b_old - b_new) / (w * max(1.0, abs(b_new)))
                if change <= self.options.function_tolerance:
                    self.done, self.stop_reason = True, "function tolerance"

    def _update_mutation_scale(self) -> None:
        """MATLAB's adaptive step: 1 for the first generations, x4 on success, /4 on failure."""
        b = self._best_hist
        if self.iteration < 2:
            self._mutation_scale = 1.0
        elif b[-1] < b[-2]:
            self._mutation_scale = min(1.0, self._mutation_scale * 4.0)
        else:
            self._mutation_scale = max(_SQRT_EPS, self._mutation_scale / 4.0)

    def _next_population(self, population: np.ndarray, scores: np.ndarray) -> np.ndarray:
        rng = self._rng
        n_elite, n_x, n_m = self.elite_count, self.n_crossover, self.n_mutation
        n_parents = 2 * n_x + n_m
        order = np.argsort(scores, kind="stable")
        elites = population[order[:n_elite]]
        parts = [elites]
        if n_parents > 0:
            expectation = rank_scaling(scores, n_parents)
            parents = stochastic_uniform(expectation, n_parents, rng)
            parents = parents[rng.permutation(n_parents)]
            if n_x > 0:
                p1 = population[parents[0 : 2 * n_x : 2]]
                p2 = population[parents[1 : 2 * n_x : 2]]
                mask = rng.random((n_x, self.n_vars)) > 0.5
                parts.append(np.where(mask, p1, p2))
            if n_m > 0:
                parts.append(self._mutate(population[parents[2 * n_x :]]))
        nxt = np.concatenate(parts, axis=0)
        return np.clip(nxt, self.lower, self.upper)

    def _mutate(self, parents: np.ndarray) -> np.ndarray:
        """Adaptive-feasible-style mutation: random direction, adapted step, kept in bounds."""
        self._update_mutation_scale()
        span = self.upper - self.lower
        d = self._rng.standard_normal(parents.shape)
        # tangent-cone projection: no component pointing out of an active bound
        d[(parents <= self.lower) & (d < 0)] = 0.0
        d[(parents >= self.upper) & (d > 0)] = 0.0
        norms = np.linalg.norm(d, axis=1, keepdims=True)
        d = d / np.where(norms > 0, norms, 1.0)
        step = math.sqrt(self._mutation_scale) * d * span  # length sqrt(scale), normalized
        t = np.minimum(1.0, _max_feasible_step(parents, step, self.lower, self.upper))
        return np.clip(parents + t[:, None] * step, self.lower, self.upper)

    # ----------------------------------------------------------------- checkpoint
    def state(self) -> dict:
        """Everything needed to continue identically, as plain numpy arrays, numbers and dicts.

        Includes the RNG state (``rng.bit_generator.state``) and the pending population.
        """
        return {
            "lower": self.lower.copy(),
            "upper": self.upper.copy(),
            "options": asdict(self.options),
            "rng_state": self._rng.bit_generator.state,
            "population": self._population.copy(),
            "generation": int(self.iteration),  # checkpoint keys predate the protocol's names
            "n_evaluations": int(self.evaluations),
            "done": bool(self.done),
            "stop_reason": self.stop_reason,
            "best_x": None if self.best_x is None else self.best_x.copy(),
            "best_f": float(self.best_f),
            "best_hist": np.asarray(self._best_hist, dtype=float),
            "mean_hist": np.asarray(self._mean_hist, dtype=float),
            "mutation_scale": float(self._mutation_scale),
        }

    @classmethod
    def from_state(cls, state: dict) -> GeneticAlgorithm:
        """Rebuild a GA from :meth:`state`; it continues exactly as the original would have."""
        ga = cls(state["lower"], state["upper"], GaOptions(**state["options"]), seed=0)
        rng_state = state["rng_state"]
        bit_gen = getattr(np.random, rng_state["bit_generator"])()
        bit_gen.state = rng_state
        ga._rng = np.random.Generator(bit_gen)
        ga._population = np.array(state["population"], dtype=float)
        ga.iteration = int(state["generation"])
        ga.evaluations = int(state["n_evaluations"])
        ga.done = bool(state["done"])
        ga.stop_reason = state["stop_reason"]
        ga.best_x = None if state["best_x"] is None else np.array(state["best_x"], dtype=float)
        ga.best_f = float(state["best_f"])
        ga._best_hist = [float(v) for v in np.asarray(state["best_hist"]).reshape(-1)]
        ga._mean_hist = [float(v) for v in np.asarray(state["mean_hist"]).reshape(-1)]
        ga._mutation_scale = float(state["mutation_scale"])
        return ga


def minimize(
    fun: Callable[[np.ndarray], np.ndarray],
    lower,
    upper,
    options: GaOptions | None = None,
    seed=0,
) -> GaResult:
    """Minimize a vectorized ``fun(pop) -> values`` (one value per row) within the bounds.

    Loops ``ask`` / ``fun`` / ``tell`` until a stopping rule fires; returns a :class:`GaResult`.
    """
    ga = GeneticAlgorithm(lower, upper, options, seed)
    while not ga.done:
        pop = ga.ask()
        ga.tell(np.asarray(fun(pop), dtype=float))
    return GaResult(
        x=ga.best_x.copy(),
        fun=ga.best_f,
        stop_reason=ga.stop_reason,
        generations=ga.iteration,
        evaluations=ga.evaluations,
        history=ga.history,
    )
