"""Modified particle swarm (MPSO) with the semantics of MATLAB's ``particleswarm``, ask/tell style.

The paper (§4, Table 3) tunes controller gains in [0, 100] with MATLAB's ``particleswarm``
("MPSO"): swarm size 10 * nvars, 200 * nvars iterations, minimum neighbours fraction 0.25,
initial swarm span 2000, function tolerance 1e-6.  This module re-implements the algorithm as
described on MathWorks' "Particle Swarm Optimization Algorithm" page, behind an ask/tell
interface so that any evaluator (in-process batch, SITL pairs, Dask) can drive it::

    swarm = ParticleSwarm(lower, upper, PsoOptions(), seed=1)
    while not swarm.done:
        x = swarm.ask()              # (swarm_size, n_vars), always inside the bounds
        swarm.tell(objective(x))     # one value per row; NaN/inf count as the worst value
    swarm.best_x, swarm.best_f, swarm.stop_reason

It follows ``tuning.search.optimizer.Optimizer`` (counters ``iteration``, ``evaluations``,
``max_iterations``).

Algorithm (each step says where it follows or differs from MATLAB):

1. *Initial swarm* -- uniform within the bounds for every bounded component (as MATLAB).  For a
   component with an infinite bound MATLAB's ``InitialSwarmSpan`` rule is used: both sides
   infinite -> U(-span/2, span/2); only ``lower`` finite -> U(lower, lower + span); only
   ``upper`` finite -> U(upper - span, upper).  MATLAB accepts a user initial swarm; this module
   does not.
2. *Initial velocities* -- U(-r, r) per component with r = min(upper - lower, span) (MATLAB samples
   "over the smaller of InitialSwarmSpan or ub - lb").  With the paper's bounds [0, 100] and
   span 2000, r = upper - lower = 100, so Table 3's "Initial swarm span 2000" has **no effect**
   on the paper's problem: it only matters for unbounded components (or a span below the range).
3. *Adaptive state* -- neighbourhood size N starts at ``minNeighborhoodSize =
   max(2, floor(swarm_size * min_neighbors_fraction))`` (capped at swarm_size - 1 here so that N
   other particles always exist; MATLAB has no such cap but draws self + N - 1 others, see 4),
   inertia W starts at ``max(inertia_range)``, the stall counter c at 0.
4. *Neighbourhood* -- every iteration, for every particle i, a random subset S of N particles
   other than i is drawn (uniformly, without replacement) and g is the personal best position of
   the member of S with the lowest personal best value (first one on ties).  This follows the
   documented algorithm.  MATLAB's shipped code (``pswcore``, from memory, not verified here)
   builds the neighbourhood as i itself plus N - 1 random others; the two differ by one neighbour.
5. *Velocity* -- u1, u2 ~ U(0, 1)^n per particle, ``v = W v + y1 u1 (p - x) + y2 u2 (g - x)``
   with y1 = self_adjustment_weight, y2 = social_adjustment_weight (as MATLAB).  A particle whose
   new velocity is not finite keeps its old velocity (as MATLAB).
6. *Position and bounds* -- ``x = x + v``; every component outside [lower, upper] is clipped to
   the bound and that velocity component is set to zero (as MATLAB).
7. *Evaluation* -- the user evaluates the positions and calls :meth:`ParticleSwarm.tell`.
   Non-finite values (NaN, +-inf) are replaced by +inf, i.e. they count as the worst value and
   never become a personal best (MATLAB errors on NaN/complex values; a penalty is more useful
   for a tuner whose candidates may crash).
8. *Personal bests* -- ``p_i, f_i`` are replaced where the new value is strictly lower (as MATLAB).
9. *Adaptation* -- if the best personal-best value of the swarm improved strictly (and is finite):
   ``c = max(0, c - 1)``, ``N = minNeighborhoodSize``; otherwise ``c = c + 1``,
   ``N = min(N + minNeighborhoodSize, swarm_size - 1)``.  Then the inertia rule: if c < 2:
   W = 2 W, if c > 5: W = W / 2, W clipped to inertia_range.  *When* the inertia rule runs is
   the option ``inertia_update``:

   - ``"every_iteration"`` (default): after either branch, as MATLAB's shipped ``pswcore`` does
     (from memory of that source, not verified here).  W then halves on every iteration once the
     swarm has stalled for more than 5 iterations, which is what lets the swarm contract.
   - ``"on_improvement"``: only inside the improving branch, as the MathWorks page (and the brief
     of issue 4) literally reads.  W then stays at max(inertia_range) = 1.1 for most of a run
     (c < 2 on every improvement doubles it back), the swarm does not contract, and it converges
     badly: measured over seeds 0-9 with the default options, sphere 4-D in [-5, 5] gives a
     median best of 1.2e-6 and a worst of 1.7, against 3.4e-10 / 2.2e-9 with
     ``"every_iteration"``; sphere 12-D 2.9 / 26 against 1.5e-8 / 3.4e-8.

10. *Stopping* -- after iteration k (the initial swarm is iteration 0):

    - ``"max iterations"`` when k >= max_iterations (checked first);
    - ``"stall iterations"`` when k >= max_stall_iterations and the relative change of the best
      value over the last max_stall_iterations iterations,
      ``|best[k - M] - best[k]| / max(1, |best[k]|)``, is below function_tolerance.

    MATLAB's other criteria (MaxTime, MaxStallTime, ObjectiveLimit, OutputFcn) are not
    implemented; a caller can stop the loop itself.  Hybrid functions are not implemented.

Randomness comes from one ``np.random.default_rng(seed)`` generator, consumed in a fixed order per
iteration (neighbourhood keys, then u1, then u2), so a run is reproducible from its seed and
:meth:`ParticleSwarm.state` / :meth:`ParticleSwarm.from_state` resume it bit for bit.  The
numbers are not those of MATLAB's Mersenne-Twister stream.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from tuning.search.optimizer import place_initial

STOP_MAX_ITERATIONS = "max iterations"
STOP_STALL_ITERATIONS = "stall iterations"

_STATE_VERSION = 1


@dataclass(frozen=True)
class PsoOptions:
    """Options of :class:`ParticleSwarm`, named after MATLAB's ``optimoptions('particleswarm')``.

    Defaults are MATLAB's, which are also the paper's Table 3 except where noted.

    - ``swarm_size`` -- ``SwarmSize``; None -> ``min(100, 10 * n_vars)`` (MATLAB's default).
      Table 3 says ``10 * n_vars``; the two agree up to 10 variables (every loop of the paper has
      at most 4 gains).  Integer >= 2.
    - ``max_iterations`` -- ``MaxIterations``; None -> ``200 * n_vars`` (MATLAB and Table 3).
    - ``min_neighbors_fraction`` -- ``MinNeighborsFraction``, in [0, 1]; 0.25 (Table 3).
    - ``inertia_range`` -- ``InertiaRange``, (low, high) with 0 <= low <= high; (0.1, 1.1).
      MATLAB also accepts an all-negative range; this module does not.
    - ``self_adjustment_weight`` / ``social_adjustment_weight`` -- y1 / y2, finite >= 0; 1.49.
    - ``function_tolerance`` -- ``FunctionTolerance``, >= 0; 1e-6 (Table 3).
    - ``max_stall_iterations`` -- ``MaxStallIterations``, integer >= 1; 20.
    - ``initial_swarm_span`` -- ``InitialSwarmSpan``, > 0; 2000 (Table 3).  Used only for
      components with an infinite bound and as a cap on the initial velocity range; with the
      paper's bounds [0, 100] it has no effect.
    - ``inertia_update`` -- ``"every_iteration"`` (default, MATLAB's code) or ``"on_improvement"``
      (the MathWorks page read literally); when the c < 2 / c > 5 inertia rule is applied, see
      step 9 of the module docstring.  Not a MATLAB option.
    """

    swarm_size: int | None = None
    max_iterations: int | None = None
    min_neighbors_fraction: float = 0.25
    inertia_range: tuple[float, float] = (0.1, 1.1)
    self_adjustment_weight: float = 1.49
    social_adjustment_weight: float = 1.49
    function_tolerance: float = 1e-6
    max_stall_iterations: int = 20
    initial_swarm_span: float = 2000.0
    inertia_update: str = "every_iteration"

    def __post_init__(self):
        def is_int(value):
            return isinstance(value, (int, np.integer)) and not isinstance(value, bool)

        def is_real(value):
            return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)

        if self.swarm_size is not None and not (is_int(self.swarm_size) and self.swarm_size >= 2):
            raise ValueError(f"swarm_size must be an integer >= 2 or None, got {self.swarm_size!r}")
        if self.max_iterations is not None and not (is_int(self.max_iterations) and self.max_iterations >= 1):
            raise ValueError(f"max_iterations must be an integer >= 1 or None, got {self.max_iterations!r}")
        if not (is_real(self.min_neighbors_fraction) and 0.0 <= self.min_neighbors_fraction <= 1.0):
            raise ValueError(
                f"min_neighbors_fraction must be a number in [0, 1], got {self.min_neighbors_fraction!r}")
        try:
            low, high = self.inertia_range
        except (TypeError, ValueError):
            raise ValueError(f"inertia_range must be a pair (low, high), got {self.inertia_range!r}") from None
        if not (is_real(low) and is_real(high) and math.isfinite(low) and math.isfinite(high)
                and 0.0 <= low <= high):
            raise ValueError(f"inertia_range must satisfy 0 <= low <= high (finite), got {self.inertia_range!r}")
        object.__setattr__(self, "inertia_range", (float(low), float(high)))
        for name in ("self_adjustment_weight", "social_adjustment_weight"):
            value = getattr(self, name)
            if not (is_real(value) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not (is_real(self.function_tolerance) and self.function_tolerance >= 0.0
                and not math.isnan(self.function_tolerance)):
            raise ValueError(f"function_tolerance must be a number >= 0, got {self.function_tolerance!r}")
        if not (is_int(self.max_stall_iterations) and self.max_stall_iterations >= 1):
            raise ValueError(
                f"max_stall_iterations must be an integer >= 1, got {self.max_stall_iterations!r}")
        if not (is_real(self.initial_swarm_span) and math.isfinite(self.initial_swarm_span)
                and self.initial_swarm_span > 0.0):
            raise ValueError(f"initial_swarm_span must be a finite number > 0, got {self.initial_swarm_span!r}")
        if self.inertia_update not in ("every_iteration", "on_improvement"):
            raise ValueError("inertia_update must be 'every_iteration' or 'on_improvement', "
                             f"got {self.inertia_update!r}")

    def resolved_swarm_size(self, n_vars: int) -> int:
        """Swarm size for ``n_vars`` variables: the option, or MATLAB's ``min(100, 10 * n_vars)``."""
        return int(self.swarm_size) if self.swarm_size is not None else max(2, min(100, 10 * n_vars))

    def resolved_max_iterations(self, n_vars: int) -> int:
        """Iteration budget for ``n_vars`` variables: the option, or ``200 * n_vars``."""
        return int(self.max_iterations) if self.max_iterations is not None else 200 * n_vars


def _options_to_dict(options: PsoOptions) -> dict:
    out = dataclasses.asdict(options)
    out["inertia_range"] = list(options.inertia_range)
    return out


def _options_from_dict(data: dict) -> PsoOptions:
    data = dict(data)
    data["inertia_range"] = tuple(data["inertia_range"])
    return PsoOptions(**data)


class ParticleSwarm:
    """Ask/tell MPSO with MATLAB ``particleswarm`` semantics (see the module docstring).

    ``lower``/``upper`` are 1-D arrays of equal length with ``lower <= upper`` (infinite bounds are
    allowed and use ``initial_swarm_span``).  ``ask()`` returns the positions to evaluate (a copy,
    the same array until ``tell`` is called); ``tell(values)`` takes one objective value per row
    and advances the swarm by one iteration (the first ``tell`` evaluates the initial swarm,
    iteration 0).

    Attributes: ``done``, ``stop_reason`` (None, ``"max iterations"`` or ``"stall iterations"``),
    ``best_x``, ``best_f`` (best personal best so far; +inf and the first particle before any
    finite value), ``iteration``, ``evaluations`` (MATLAB's ``funccount``), ``max_iterations``,
    ``neighborhood_size``, ``inertia``,
    ``stall_counter`` (c), ``positions``, ``velocities``, ``personal_best_x``,
    ``personal_best_f``, ``history`` (one dict per evaluated iteration).
    """

    def __init__(self, lower, upper, options: PsoOptions | None = None, seed=0, initial=None):
        lower = np.asarray(lower, dtype=float)
        upper = np.asarray(upper, dtype=float)
        if lower.ndim != 1 or upper.shape != lower.shape or lower.size == 0:
            raise ValueError(f"lower and upper must be non-empty 1-D arrays of equal length, "
                             f"got shapes {lower.shape} and {upper.shape}")
        if np.isnan(lower).any() or np.isnan(upper).any():
            raise ValueError("lower and upper must not contain NaN")
        if (lower == np.inf).any() or (upper == -np.inf).any():
            raise ValueError("lower must not be +inf and upper must not be -inf")
        if (lower > upper).any():
            raise ValueError(f"lower must be <= upper componentwise, got lower={lower}, upper={upper}")
        options = PsoOptions() if options is None else options
        if not isinstance(options, PsoOptions):
            raise ValueError(f"options must be a PsoOptions, got {type(options).__name__}")
        self.lower = lower
        self.upper = upper
        self.options = options
        self.n_vars = lower.size
        self.swarm_size = options.resolved_swarm_size(self.n_vars)
        self.max_iterations = options.resolved_max_iterations(self.n_vars)
        self.min_neighborhood_size = min(
            max(2, math.floor(self.swarm_size * options.min_neighbors_fraction)), self.swarm_size - 1)
        self.rng = np.random.default_rng(seed)
        self.positions = self._initial_positions()
        place_initial(self.positions, initial, lower, upper)  # MATLAB's InitialSwarmMatrix
        span = options.initial_swarm_span
        vmax = np.minimum(self.upper - self.lower, span)  # inf - finite -> inf -> span
        self.velocities = -vmax + 2.0 * vmax * self.rng.random((self.swarm_size, self.n_vars))
        self.personal_best_x = self.positions.copy()
        self.personal_best_f = np.full(self.swarm_size, np.inf)
        self.neighborhood_size = self.min_neighborhood_size
        self.inertia = max(options.inertia_range)
        self.stall_counter = 0
        self.iteration = -1  # becomes 0 once the initial swarm is told
        self.evaluations = 0
        self.best_f = np.inf
        self.best_x = self.positions[0].copy()
        self.done = False
        self.stop_reason = None
        self.history: list[dict] = []

    # -- steps -------------------------------------------------------------------------------
    def _initial_positions(self) -> np.ndarray:
        """Step 1: uniform in the bounds; MATLAB's span rule for components with infinite bounds."""
        span = self.options.initial_swarm_span
        lo = self.lower.copy()
        hi = self.upper.copy()
        lo_inf, hi_inf = np.isinf(lo), np.isinf(hi)
        both = lo_inf & hi_inf
        lo[both], hi[both] = -span / 2.0, span / 2.0
        only_lo = ~lo_inf & hi_inf
        hi[only_lo] = lo[only_lo] + span
        only_hi = lo_inf & ~hi_inf
        lo[only_hi] = hi[only_hi] - span
        return lo + (hi - lo) * self.rng.random((self.swarm_size, self.n_vars))

    def _best_neighbors(self) -> np.ndarray:
        """Step 4: index of the best personal best among N random other particles, per particle."""
        s, n = self.swarm_size, self.neighborhood_size
        # A random permutation of the s - 1 others per row (argsort of uniform keys), first n kept.
        keys = self.rng.random((s, s - 1))
        picks = np.argsort(keys, axis=1, kind="stable")[:, :n]
        picks = picks + (picks >= np.arange(s)[:, None])  # skip the particle itself
        best_col = np.argmin(self.personal_best_f[picks], axis=1)
        return picks[np.arange(s), best_col]

    def _move(self) -> None:
        """Steps 4-6: neighbourhood best, velocity update, position update with clipping."""
        g_index = self._best_neighbors()
        u1 = self.rng.random((self.swarm_size, self.n_vars))
        u2 = self.rng.random((self.swarm_size, self.n_vars))
        x = self.positions
        new_v = (self.inertia * self.velocities
                 + self.options.self_adjustment_weight * u1 * (self.personal_best_x - x)
                 + self.options.social_adjustment_weight * u2 * (self.personal_best_x[g_index] - x))
        bad = ~np.all(np.isfinite(new_v), axis=1)
        new_v[bad] = self.velocities[bad]
        new_x = x + new_v
        outside = (new_x < self.lower) | (new_x > self.upper)
        new_x = np.clip(new_x, self.lower, self.upper)
        new_v[outside] = 0.0
        self.positions = new_x
        self.velocities = new_v

    def _adapt(self, improved: bool) -> None:
        """Step 9: the neighbourhood / counter update, then the inertia rule (see ``inertia_update``)."""
        if improved:
            self.stall_counter = max(0, self.stall_counter - 1)
            self.neighborhood_size = self.min_neighborhood_size
        else:
            self.stall_counter += 1
            self.neighborhood_size = min(self.neighborhood_size + self.min_neighborhood_size,
                                         self.swarm_size - 1)
        if improved or self.options.inertia_update == "every_iteration":
            if self.stall_counter < 2:
                self.inertia = 2.0 * self.inertia
            elif self.stall_counter > 5:
                self.inertia = self.inertia / 2.0
            low, high = self.options.inertia_range
            self.inertia = float(min(high, max(low, self.inertia)))

    def _check_stop(self) -> None:
        """Step 10: max iterations, then stall iterations (relative to max(1, |best|))."""
        k = self.iteration
        m = self.options.max_stall_iterations
        if k >= self.max_iterations:
            self.done, self.stop_reason = True, STOP_MAX_ITERATIONS
            return
        if k >= m:
            old, new = self.history[k - m]["best_f"], self.history[k]["best_f"]
            with np.errstate(invalid="ignore"):
                change = abs(old - new) / max(1.0, abs(new))
            if change < self.options.function_tolerance:
                self.done, self.stop_reason = True, STOP_STALL_ITERATIONS

    # -- ask / tell --------------------------------------------------------------------------
    def ask(self) -> np.ndarray:
        """The positions to evaluate, shape (swarm_size, n_vars), inside the bounds (a copy)."""
        if self.done:
            raise RuntimeError(f"the swarm has stopped ({self.stop_reason}); nothing to ask")
        return self.positions.copy()

    def tell(self, values) -> None:
        """Record the objective values of the last :meth:`ask` and advance one iteration.

        Step 7-10: non-finite values become +inf, personal bests are updated, the adaptive state
        and the stopping tests are applied, and if not done the next positions are computed
        (steps 4-6), so :meth:`ask` and :meth:`state` never consume randomness.
        """
        if self.done:
            raise RuntimeError(f"the swarm has stopped ({self.stop_reason}); nothing to tell")
        f = np.asarray(values, dtype=float).reshape(-1)
        if f.shape != (self.swarm_size,):
            raise ValueError(f"expected {self.swarm_size} objective values, got shape {np.shape(values)}")
        f = np.where(np.isfinite(f), f, np.inf)
        self.iteration += 1
        self.evaluations += self.swarm_size
        better = f < self.personal_best_f
        self.personal_best_f[better] = f[better]
        self.personal_best_x[better] = self.positions[better]
        i_best = int(np.argmin(self.personal_best_f))
        new_best = float(self.personal_best_f[i_best])
        if self.iteration == 0:
            # MATLAB: the initial swarm sets the reference best; no adaptation on iteration 0.
            self.best_f = new_best
            self.best_x = self.personal_best_x[i_best].copy()
        else:
            improved = math.isfinite(new_best) and new_best < self.best_f
            if improved:
                self.best_f = new_best
                self.best_x = self.personal_best_x[i_best].copy()
            self._adapt(improved)
        finite = f[np.isfinite(f)]
        self.history.append({
            "iteration": self.iteration,
            "func_count": self.evaluations,
            "best_f": self.best_f,
            "mean_f": float(finite.mean()) if finite.size else math.inf,
            "n_nonfinite": int(self.swarm_size - finite.size),
            "neighborhood_size": self.neighborhood_size,
            "inertia": self.inertia,
            "stall_counter": self.stall_counter,
        })
        self._check_stop()
        if not self.done:
            self._move()

    # -- checkpointing -----------------------------------------------------------------------
    def state(self) -> dict:
        """A JSON-serialisable snapshot (plain lists/ints/floats, including the RNG state).

        ``ParticleSwarm.from_state(swarm.state())`` continues bit for bit like the original
        (floats survive ``json`` round trips exactly; +inf is written as ``Infinity``).
        """
        return {
            "version": _STATE_VERSION,
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "options": _options_to_dict(self.options),
            "rng": self.rng.bit_generator.state,
            "bit_generator": type(self.rng.bit_generator).__name__,
            "positions": self.positions.tolist(),
            "velocities": self.velocities.tolist(),
            "personal_best_x": self.personal_best_x.tolist(),
            "personal_best_f": self.personal_best_f.tolist(),
            "neighborhood_size": self.neighborhood_size,
            "inertia": self.inertia,
            "stall_counter": self.stall_counter,
            "iteration": self.iteration,
            "func_count": self.evaluations,  # checkpoint key predates the protocol's name
            "best_f": self.best_f,
            "best_x": self.best_x.tolist(),
            "done": self.done,
            "stop_reason": self.stop_reason,
            "history": [dict(h) for h in self.history],
        }

    @classmethod
    def from_state(cls, state: dict) -> "ParticleSwarm":
        """Rebuild a swarm from :meth:`state` (also after a JSON round trip)."""
        if state.get("version") != _STATE_VERSION:
            raise ValueError(f"unsupported ParticleSwarm state version {state.get('version')!r}")
        swarm = cls(state["lower"], state["upper"], _options_from_dict(state["options"]), seed=0)
        bit_generator = getattr(np.random, state.get("bit_generator", "PCG64"))()
        bit_generator.state = state["rng"]
        swarm.rng = np.random.Generator(bit_generator)
        swarm.positions = np.array(state["positions"], dtype=float)
        swarm.velocities = np.array(state["velocities"], dtype=float)
        swarm.personal_best_x = np.array(state["personal_best_x"], dtype=float)
        swarm.personal_best_f = np.array(state["personal_best_f"], dtype=float)
        swarm.neighborhood_size = int(state["neighborhood_size"])
        swarm.inertia = float(state["inertia"])
        swarm.stall_counter = int(state["stall_counter"])
        swarm.iteration = int(state["iteration"])
        swarm.evaluations = int(state["func_count"])
        swarm.best_f = float(state["best_f"])
        swarm.best_x = np.array(state["best_x"], dtype=float)
        swarm.done = bool(state["done"])
        swarm.stop_reason = state["stop_reason"]
        swarm.history = [dict(h) for h in state["history"]]
        return swarm


@dataclass
class PsoResult:
    """Outcome of :func:`minimize`: best point and value, counts, stop reason and history."""

    x: np.ndarray
    fun: float
    iterations: int
    func_count: int
    stop_reason: str
    history: list


def minimize(fun, lower, upper, options: PsoOptions | None = None, seed=0) -> PsoResult:
    """Minimise ``fun`` over the box [lower, upper] with :class:`ParticleSwarm`.

    ``fun`` is vectorised: it takes an array (swarm_size, n_vars) and returns swarm_size values
    (MATLAB's ``UseVectorized = true``).
    """
    swarm = ParticleSwarm(lower, upper, options, seed)
    while not swarm.done:
        swarm.tell(fun(swarm.ask()))
    return PsoResult(x=swarm.best_x.copy(), fun=swarm.best_f, iterations=swarm.iteration,
                     func_count=swarm.evaluations, stop_reason=swarm.stop_reason,
                     history=swarm.history)
