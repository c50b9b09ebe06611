"""Validation flights: each stage's trial picked on other flights than it was tuned on.

The short tuning flights (the trajectory starts) are what make a large search affordable, but
an instability that grows over minutes under 10 ms of delay never shows in them, and gains
tuned on one link realization can fail on the next (docs/tuning.md). So, once a stage's
trials are done, every distinct trial best flies the validation scenarios (e.g. the full
``helix-esc`` and ``triangle-esc``) under the run's link conditions on ``links`` link
realizations, seeds ``seed + VALIDATION_SEED_OFFSET + k`` (never the tuning's ``seed`` nor
the reports' seed 1), combined as the cases are; the perfect link is flown once.

A run may also bound the model error it survives (``--validate-floor``): every validated
candidate flies the first validation scenario under each cell of a grid of believed masses
and inertias, and the validation value ranks by Deb's feasibility rule (``floored``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from link.shaping import Impairment
from tuning.search.problem import DIVERGED_PENALTY, TuningProblem

VALIDATION_SEED_OFFSET = 1000
#: Added to the value of a candidate below the floor: above any that keeps it (their values
#: are NRMSE in % or eq. 56's J, far below), below any that diverges on the nominal model.
FLOOR_PENALTY = 1e6


def validation_values(problem: TuningProblem, candidates: np.ndarray, links: int, seed: int,
                      executor, evaluator: str,
                      timeout_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(value, failed) per candidate of ``problem`` (the validation problem) over ``links``
    link realizations, combined by the problem's ``combine`` (a failure anywhere fails). The
    perfect link has one realization: the later ones fly the impaired conditions only."""
    j, lost = [], []
    impaired = tuple(c for c in problem.conditions if c != Impairment())
    for k in range(links):
        link = dataclasses.replace(problem, link_seed=seed + VALIDATION_SEED_OFFSET + k)
        if k > 0:
            if not impaired:
                break
            link = dataclasses.replace(link, conditions=impaired)
        evaluation = executor.evaluate(link, candidates, evaluator, timeout_s)
        j.append(evaluation.objective)
        lost.append(evaluation.failed)
    return problem.combined(np.array(j), np.array(lost))


def floored(value: np.ndarray, failed: np.ndarray, worst_cell: np.ndarray,
            floor_pct: float) -> np.ndarray:
    """The validation value under a goodness floor, Deb's feasibility rule (Deb 2000, "An
    efficient constraint handling method for genetic algorithms") as one number to minimize:
    a candidate whose ``worst_cell`` (the floor flights' largest NRMSE, %; 100 - goodness)
    keeps within ``100 - floor_pct`` keeps its ``value``; one beyond it gets
    ``FLOOR_PENALTY`` plus ``worst_cell`` (so among those the least violation wins, whatever
    the nominal value); one ``failed`` on the nominal flights stays ``DIVERGED_PENALTY``."""
    worst_cell = np.minimum(np.nan_to_num(worst_cell, nan=DIVERGED_PENALTY), FLOOR_PENALTY)
    below = worst_cell > 100.0 - floor_pct
    return np.where(failed, DIVERGED_PENALTY,
                    np.where(below, FLOOR_PENALTY + worst_cell, value))
