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
