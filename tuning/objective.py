"""The tuning problem: which gains a loop search varies, what it flies, and J of eq. (56).

Following the paper's procedure the inner loops are tuned one at a time on their step
scenarios (``step-roll``, ``step-pitch``, ``step-yaw``, ``step-altitude``), each candidate
giving that loop's two gains while the others keep the base gains; the outer position loop is
tuned afterwards (``step-position``, four gains: x and y), with the tuned inner gains as base.

J of one loop is eq. (56) restricted to that loop, with the effort weighted::

    J_k = integral( t |e_k(t)| + w U_k(t)^2 ) dt                       (roll, pitch, yaw, altitude)
    J_position = integral( t (|e_x| + |e_y|) + w (U_2^2 + U_3^2) ) dt

in SI units (rad, m, N, N m), ``t`` from the start of the step. The paper says "suitable weights
were chosen" without giving them; ``Weights`` makes them explicit. With ``w = 1`` the effort
dominates and the optimum is a slow loop (roll kp about 2); the default ``w = 1e-4`` puts the
PD roll and altitude optima near Table 10's gains (docs/tuning.md has the scan; the paper's
yaw gains match a heavier weight). U1 enters relative to
hover (``m g``), otherwise the hover thrust alone (about 97 N^2 per second) swamps the error
terms. A candidate that diverges (non-finite state, or more than 50 m off the reference) gets
the finite ``DIVERGED_PENALTY``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import trapezoid

from autopilot.gains import G_ALT, G_PITCH, G_ROLL, G_X, G_Y, G_YAW, Gains, pack_gains
from link.config import limits
from link.frames import euler_from_quats
from plant.airframe import Airframe
from tuning.flight import FlightLog
from tuning.scenarios import Scenario, load_scenario
from tuning.scoring import DIVERGED_ERROR_M

INNER = ("roll", "pitch", "yaw", "altitude")
LOOPS = INNER + ("position",)
LOOP_SCENARIOS = {"roll": "step-roll", "pitch": "step-pitch", "yaw": "step-yaw",
                  "altitude": "step-altitude", "position": "step-position"}
# gain-file sections each loop's candidate sets (two gains per section)
LOOP_SECTIONS = {"roll": ("roll",), "pitch": ("pitch",), "yaw": ("yaw",),
                 "altitude": ("altitude",), "position": ("x", "y")}
SECTION_COLUMN = {"roll": G_ROLL, "pitch": G_PITCH, "yaw": G_YAW, "altitude": G_ALT,
                  "x": G_X, "y": G_Y}
DIVERGED_PENALTY = 1e9


@dataclass(frozen=True)
class Weights:
    """Weight ``effort`` of the squared inputs against the time-weighted errors in J."""

    effort: float = field(default=1e-4, metadata=limits(ge=0))


@dataclass(frozen=True)
class TuningProblem:
    """One loop search: the base gains, the loop whose gains vary, its scenario and weights.

    Bounds are the paper's [0, 100] per gain.
    """

    base: Gains
    loop: str
    scenario: Scenario
    airframe: Airframe
    weights: Weights = Weights()
    lower: float = 0.0
    upper: float = 100.0

    def __post_init__(self) -> None:
        if self.loop not in LOOPS:
            raise ValueError(f"loop must be one of {', '.join(LOOPS)}, got {self.loop!r}")

    @classmethod
    def for_loop(cls, base: Gains, loop: str, airframe: Airframe, weights: Weights = Weights(),
                 scenario: Scenario | None = None) -> "TuningProblem":
        """The problem of ``loop`` on its standard scenario (``LOOP_SCENARIOS``)."""
        if loop not in LOOPS:
            raise ValueError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
        return cls(base, loop, scenario or load_scenario(LOOP_SCENARIOS[loop]), airframe, weights)

    @property
    def sections(self) -> tuple[str, ...]:
        return LOOP_SECTIONS[self.loop]

    @property
    def names(self) -> list[str]:
        """Names of the variables, as ``section.gain`` (``roll.kp``, ``x.kd``, ``yaw.k1``...)."""
        return [f"{section}.{f.name}" for section in self.sections
                for f in dataclasses.fields(getattr(self.base, section))[:2]]

    @property
    def n_vars(self) -> int:
        return 2 * len(self.sections)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.full(self.n_vars, self.lower), np.full(self.n_vars, self.upper)

    def gains(self, x: np.ndarray) -> Gains:
        """The base gains with this loop's gains taken from the candidate ``x``."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_vars,):
            raise ValueError(f"a {self.loop} candidate has {self.n_vars} gains, got shape {x.shape}")
        changes = {}
        for i, section in enumerate(self.sections):
            loop = getattr(self.base, section)
            first, second = [f.name for f in dataclasses.fields(loop)][:2]
            changes[section] = dataclasses.replace(loop, **{first: float(x[2 * i]),
                                                            second: float(x[2 * i + 1])})
        return dataclasses.replace(self.base, **changes)

    def gain_matrix(self, candidates: np.ndarray) -> np.ndarray:
        """Packed gains (P, 16) of a population: the base with the loop's columns replaced."""
        candidates = np.atleast_2d(np.asarray(candidates, dtype=float))
        if candidates.shape[1] != self.n_vars:
            raise ValueError(f"{self.loop} candidates have {self.n_vars} columns, "
                             f"got {candidates.shape[1]}")
        matrix = np.tile(pack_gains(self.base), (candidates.shape[0], 1))
        for i, section in enumerate(self.sections):
            column = SECTION_COLUMN[section]
            matrix[:, column:column + 2] = candidates[:, 2 * i:2 * i + 2]
        return matrix

    def cost(self, log: FlightLog) -> tuple[np.ndarray, np.ndarray]:
        """(J, diverged) of every vehicle of ``log``, both of shape (N,)."""
        t = log.t_s - log.t_s[0]
        odom = log.odometry
        w = self.weights.effort
        with np.errstate(over="ignore", invalid="ignore"):
            if self.loop == "position":
                e = np.abs(log.reference[:, None, 0:2] - odom[:, :, 0:2]).sum(axis=2)
                u2 = (log.u[:, :, 1] ** 2 + log.u[:, :, 2] ** 2)
            elif self.loop == "altitude":
                e = np.abs(log.reference[:, None, 2] - odom[:, :, 2])
                u2 = (log.u[:, :, 0] - log.hover_thrust_n) ** 2
            else:
                axis = ("roll", "pitch", "yaw").index(self.loop)
                e = log.attitude_ref[:, :, axis] - euler_from_quats(odom[:, :, 6:10])[:, :, axis]
                e = np.abs((e + np.pi) % (2 * np.pi) - np.pi)
                u2 = log.u[:, :, 1 + axis] ** 2
            j = trapezoid(t[:, None] * e + w * u2, t, axis=0)
            off = np.abs(odom[:, :, :3] - log.reference[:, None, :3]).max(axis=(0, 2))
        diverged = ~np.isfinite(j) | ~np.isfinite(odom).all(axis=(0, 2)) | (off > DIVERGED_ERROR_M)
        return np.where(diverged, DIVERGED_PENALTY, np.minimum(j, DIVERGED_PENALTY)), diverged
