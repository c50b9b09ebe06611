"""The ask/tell protocol every optimizer of the tuner follows (``ga``, ``pso``).

The tuner, the benchmarks and the tests drive an optimizer through these members only::

    while not opt.done:
        opt.tell(evaluate(opt.ask()))
    opt.best_x, opt.best_f, opt.stop_reason, opt.evaluations, opt.iteration

Counters: ``iteration`` is -1 before the first ``tell`` and 0 once the initial population has
been told (a GA generation, a swarm iteration), so at most ``max_iterations + 1`` populations
are evaluated; ``evaluations`` counts objective values told. ``done`` and ``stop_reason`` are
plain attributes: a caller may stop a run itself (the tuner's ``budget``) by setting both.
``state()`` is a snapshot of plain numbers, lists, numpy arrays and dicts (the tuner writes it
as JSON) from which ``from_state`` continues bit for bit.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Optimizer(Protocol):
    """A box-constrained minimizer driven by ``ask()`` / ``tell(values)``.

    ``stop_reason`` is None until ``done``; ``best_x`` may be None before the first ``tell``.
    """

    done: bool
    stop_reason: str | None
    best_x: np.ndarray | None
    best_f: float
    evaluations: int
    iteration: int
    max_iterations: int

    def ask(self) -> np.ndarray:
        """The candidates to evaluate next, shape (population, n_vars), within the bounds."""
        ...

    def tell(self, values: Any) -> None:
        """Take one objective value per candidate of the last ``ask`` (minimized); advance."""
        ...

    def state(self) -> dict:
        """Everything needed to continue identically (numbers, lists, arrays, dicts)."""
        ...

    @classmethod
    def from_state(cls, state: dict) -> "Optimizer":
        """The optimizer of ``state()``, continuing exactly as the original would have."""
        ...


def place_initial(population: np.ndarray, initial, lower: np.ndarray, upper: np.ndarray) -> None:
    """Overwrite the first rows of ``population`` with the ``initial`` rows (None: no change).

    ``initial`` is (k, n_vars) or (n_vars,), finite, within the bounds, with k at most the
    population size; ValueError otherwise. The random rows it replaces are still drawn, so
    the rest of the population is the same as without it.
    """
    if initial is None:
        return
    rows = np.atleast_2d(np.asarray(initial, dtype=float))
    if rows.ndim != 2 or rows.shape[1] != population.shape[1] or rows.shape[0] > population.shape[0]:
        raise ValueError(f"initial must have at most {population.shape[0]} rows of "
                         f"{population.shape[1]} values, got shape {rows.shape}")
    if not np.all(np.isfinite(rows)) or np.any(rows < lower) or np.any(rows > upper):
        raise ValueError(f"initial rows must be finite and within the bounds, got {rows.tolist()}")
    population[:rows.shape[0]] = rows
