"""Link impairments: delay, jitter and loss of one direction of a link, seeded.

A ``DelayLine`` takes items stamped with the time they were sent and gives them back when their
delivery time has come: ``delay_s`` plus a jitter drawn uniformly from [0, ``jitter_s``], or
never, with probability ``loss``. Deliveries keep their order (a later item is never delivered
before an earlier one), as on a single UDP path. The clock is the caller's: simulated time in
lockstep (so a seed gives the same flight every time), the wall clock in real time.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from link.config import limits


@dataclass(frozen=True)
class Impairment:
    """Delay (s), uniform jitter (s) and loss probability of one link direction."""

    delay_s: float = field(default=0.0, metadata=limits(ge=0))
    jitter_s: float = field(default=0.0, metadata=limits(ge=0))
    loss: float = field(default=0.0, metadata=limits(ge=0, lt=1))

    @property
    def perfect(self) -> bool:
        return self.delay_s == 0.0 and self.jitter_s == 0.0 and self.loss == 0.0


class DelayLine:
    """One direction of an impaired link (see module docstring)."""

    def __init__(self, impairment: Impairment, seed: int) -> None:
        self.impairment = impairment
        self.rng = np.random.default_rng(seed)
        self.queue: deque[tuple[float, Any]] = deque()
        self.last_delivery = -np.inf
        self.sent = 0
        self.lost = 0

    def push(self, t_s: float, item: Any) -> None:
        """Send ``item`` at time ``t_s``."""
        self.sent += 1
        imp = self.impairment
        lost = self.rng.random() < imp.loss if imp.loss else False
        jitter = self.rng.uniform(0.0, imp.jitter_s) if imp.jitter_s else 0.0
        if lost:
            self.lost += 1
            return
        self.last_delivery = max(self.last_delivery, t_s + imp.delay_s + jitter)
        self.queue.append((self.last_delivery, item))

    def pop(self, t_s: float) -> list:
        """Items whose delivery time is at or before ``t_s``, oldest first."""
        out = []
        while self.queue and self.queue[0][0] <= t_s + 1e-12:
            out.append(self.queue.popleft()[1])
        return out

    def next_delivery(self) -> float | None:
        """Delivery time of the oldest item in flight, or None."""
        return self.queue[0][0] if self.queue else None
