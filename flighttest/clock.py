"""This process's side of a plant's held clock (``plant.held_clock``): grant time, await holds."""

from __future__ import annotations

import json
import os
import select
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Hold:
    """The plant holding: its simulated time (us), tick and true state (``plant.state``)."""

    t_us: int
    tick: int
    state: np.ndarray


class ClockTimeout(AssertionError):
    """The plant did not reach a grant within the wall-clock guard."""


class HeldClockClient:
    """Grants on ``grant_fd``, holds read from ``hold_fd``."""

    def __init__(self, grant_fd: int, hold_fd: int) -> None:
        self.grant_fd, self.hold_fd = grant_fd, hold_fd
        self._buffer = b""

    def grant(self, until_us: int | None) -> None:
        """Let the plant run until ``until_us`` (None: free)."""
        data = (json.dumps({"until_us": None if until_us is None else int(until_us)})
                + "\n").encode()
        while data:
            data = data[os.write(self.grant_fd, data):]

    def fault(self, **fault: float) -> None:
        """Send a test's fault to the plant (``plant.held_clock``: ``battery_pct``), taken at
        the tick it holds at."""
        data = (json.dumps(fault) + "\n").encode()
        while data:
            data = data[os.write(self.grant_fd, data):]

    def wait_hold(self, wall_timeout_s: float, check_alive: Callable[[], None]) -> Hold:
        """The next hold; ``check_alive()`` runs every 0.25 s of waiting (it raises when the
        vehicle died); ``ClockTimeout`` after ``wall_timeout_s``."""
        deadline = time.monotonic() + wall_timeout_s
        while b"\n" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                check_alive()
                raise ClockTimeout(f"the plant did not reach its grant within {wall_timeout_s:g} "
                                   "s of wall time")
            ready, _, _ = select.select([self.hold_fd], [], [], min(0.25, left))
            if not ready:
                check_alive()
                continue
            chunk = os.read(self.hold_fd, 65536)
            if not chunk:
                check_alive()
                raise ClockTimeout("the plant closed its clock pipe")
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        message = json.loads(line)
        return Hold(message["t_us"], message["tick"], np.array(message["state"]))
