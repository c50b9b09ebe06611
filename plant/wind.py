"""Wind as noisy forces and moments on the vehicle (paper §5.2).

Each of the six channels (force x, y, z in earth NED, N; moment x, y, z in body FRD, N m) is a
mean plus an Ornstein-Uhlenbeck gust: stationary Gaussian coloured noise with standard
deviation sigma and correlation time tau (autocorrelation sigma^2 exp(-|t|/tau)). Sampled at the
physics step h with the exact discretization
    g[k+1] = g[k] exp(-h / tau) + sigma sqrt(1 - exp(-2 h / tau)) xi[k],   xi ~ N(0, 1),
starting from the stationary distribution. Everything is drawn from one seeded generator, so
the same seed gives the same wind however the samples are requested.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from link.config import limits
from link.jit import kernel


@dataclass(frozen=True)
class WindParams:
    """Mean and gust intensity of the wind disturbance; all zero means calm."""

    mean_force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mean_moment_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_force_std_n: float = field(default=0.0, metadata=limits(ge=0))
    gust_moment_std_nm: float = field(default=0.0, metadata=limits(ge=0))
    correlation_time_s: float = field(default=1.0, metadata=limits(gt=0))

    @property
    def calm(self) -> bool:
        return (self.gust_force_std_n == 0.0 and self.gust_moment_std_nm == 0.0
                and not any(self.mean_force_n) and not any(self.mean_moment_nm))


class Wind:
    """Seeded wind sample stream at a fixed step; ``next(n)`` returns the next n samples (n, 6)."""

    CHUNK = 4096  # samples drawn at a time; the stream does not depend on it

    def __init__(self, params: WindParams, step_s: float, seed: int) -> None:
        self.params = params
        self._mean = np.array(params.mean_force_n + params.mean_moment_nm, dtype=float)
        self._sigma = np.array([params.gust_force_std_n] * 3 + [params.gust_moment_std_nm] * 3)
        self._decay = math.exp(-step_s / params.correlation_time_s)
        self._drive = math.sqrt(1.0 - self._decay ** 2)
        self._rng = np.random.default_rng(seed)
        self._gust = self._sigma * self._rng.standard_normal(6)
        self._ahead = np.empty((0, 6))  # drawn but not yet handed out (draws are chunk-invariant)

    def next(self, n: int) -> np.ndarray:
        """The next ``n`` wind samples, shape (n, 6)."""
        out = self.peek(n)
        if self._sigma.any():
            self._ahead = self._ahead[n:]
        return out

    def peek(self, n: int) -> np.ndarray:
        """The next ``n`` wind samples, (n, 6), without taking them (``next`` hands them out)."""
        if not self._sigma.any():
            return np.tile(self._mean, (n, 1))
        if self._ahead.shape[0] < n:
            self._ahead = np.concatenate([self._ahead, self._draw(max(n, self.CHUNK))])
        return self._ahead[:n]

    def _draw(self, n: int) -> np.ndarray:
        out = np.empty((n, 6))
        drive = self._sigma * self._drive * self._rng.standard_normal((n, 6))
        _recurse(drive, self._decay, self._gust, out)
        self._gust = out[-1].copy()
        return out + self._mean


def warm_up_gusts() -> None:
    """Load the compiled gust recursion (numba's cache) before a flight needs it: the first
    gusty draw would otherwise compile mid-flight, late for a real-time tick."""
    _recurse(np.zeros((1, 6)), 0.5, np.zeros(6), np.empty((1, 6)))


@kernel
def _recurse(drive: np.ndarray, decay: float, start: np.ndarray, out: np.ndarray) -> None:
    """out[k] = decay * out[k - 1] + drive[k], from out[-1] = start (the OU step above)."""
    previous = start.copy()
    for k in range(drive.shape[0]):
        for i in range(drive.shape[1]):
            previous[i] = decay * previous[i] + drive[k, i]
            out[k, i] = previous[i]
