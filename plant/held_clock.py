"""The plant's clock held by its parent: simulated time passes only as far as it is granted.

A parent (the flight-test plugin) that starts ``python -m plant --clock-fd IN,OUT`` owns the
simulated clock, as a debugger owns a stopped program: the plant flies its lockstep ticks while
its time is before the grant and holds at the first tick that reaches it, before sending that
tick's sample. Whatever the parent tells the vehicle meanwhile (a command, a parameter) takes
effect at that tick, whatever the wall clock did: the same seed flies the same flight at any
speed.

The pipes carry one JSON object per line.

* IN (parent to plant): ``{"until_us": T}`` grants simulated time up to ``T`` us (a grant at
  or before the clock holds it where it is); ``{"until_us": null}`` lets it run free. The first
  grant is 0: the plant holds at tick 0 until told. End of file (the parent is gone) stops the
  plant.
* OUT (plant to parent), each time it holds, and again for each grant that keeps it held:
  ``{"t_us": t, "tick": k, "state": [...]}``, the true state at ``t`` in ``plant.state``'s
  layout (21 floats, exact: JSON's floats round-trip). So every grant is answered by one
  report, but for the free-running one. Running free, the plant reads IN every 50 ticks
  (0.1 s at 500 Hz): a grant then holds it within that.
* IN may also carry a test's fault, taken at the tick the plant holds at:
  ``{"battery_pct": P}`` puts the pack at charge P (0..100 %; ``plant.battery_link``).

Anything else on IN is refused with a line on stderr and changes nothing.
"""

from __future__ import annotations

import json
import os
import select
import sys

import numpy as np


class HeldClock:
    """The plant's side of the two pipes (file descriptors ``in_fd``, ``out_fd``)."""

    def __init__(self, in_fd: int, out_fd: int) -> None:
        self.in_fd, self.out_fd = in_fd, out_fd
        self.until_us: int | None = 0
        self.grants = 0  # valid grants received
        self.closed = False
        self.faults: list[dict] = []  # the tests' faults not yet taken (``take_faults``)
        self._buffer = b""

    def holds_at(self, t_us: int) -> bool:
        """Whether the plant must hold at simulated time ``t_us``."""
        return self.until_us is not None and t_us >= self.until_us

    def report(self, t_us: int, tick: int, state: np.ndarray) -> None:
        """Tell the parent the plant holds at ``t_us`` (tick ``tick``) in ``state``."""
        line = json.dumps({"t_us": int(t_us), "tick": int(tick),
                           "state": [float(v) for v in state]}) + "\n"
        data = line.encode()
        try:
            while data:
                data = data[os.write(self.out_fd, data):]
        except BrokenPipeError:  # the parent is gone: the next read sees the end of IN
            pass

    def wait(self, timeout_s: float) -> None:
        """Read the grants that arrive within ``timeout_s`` (``until_us``, ``closed``)."""
        ready, _, _ = select.select([self.in_fd], [], [], timeout_s)
        if not ready:
            return
        chunk = os.read(self.in_fd, 65536)
        if not chunk:
            self.closed = True
            return
        self._buffer += chunk
        *lines, self._buffer = self._buffer.split(b"\n")
        for line in lines:
            self._grant(line)

    def take_faults(self) -> list[dict]:
        """The faults received since the last call, in order."""
        faults, self.faults = self.faults, []
        return faults

    def _grant(self, line: bytes) -> None:
        try:
            message = json.loads(line)
        except ValueError:
            message = None
        if isinstance(message, dict) and set(message) == {"battery_pct"}:
            pct = message["battery_pct"]
            if isinstance(pct, (int, float)) and not isinstance(pct, bool) and 0 <= pct <= 100:
                self.faults.append(message)
            else:
                print(f"plant: fault refused (battery_pct takes 0..100): {line[:100]!r}",
                      file=sys.stderr, flush=True)
            return
        until = message.get("until_us", "missing") if isinstance(message, dict) else "missing"
        valid = until is None or (isinstance(until, int) and not isinstance(until, bool)
                                  and 0 <= until < 2**52)
        if not valid:
            print(f"plant: clock grant refused (want {{\"until_us\": 0 .. 2^52 or null}}): "
                  f"{line[:100]!r}", file=sys.stderr, flush=True)
            return
        self.until_us = until
        self.grants += 1


def clock_fds(text: str) -> tuple[int, int]:
    """``--clock-fd IN,OUT`` as two file descriptors."""
    parts = text.split(",")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ValueError(f"--clock-fd must be IN,OUT (two file descriptors), got {text!r}")
    return int(parts[0]), int(parts[1])
