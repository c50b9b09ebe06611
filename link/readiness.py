"""Readiness messages: a process tells its parent it is up, and where it listens, on a pipe.

A parent that starts ``python -m plant`` or ``python -m autopilot`` with ``--ready-fd N``
(the write end of a pipe it keeps the read end of) gets one JSON object on it once the process
serves (its kernels loaded, its sockets bound), and end-of-file right after: the process
closes its end. No log line is scraped, so a process may print what it likes, and a parent
that binds nothing in advance (``--port 0``) learns every port without a race. It is the
notification-fd protocol of s6 and systemd's ``sd_notify`` READY=1, with the addresses in it.
"""

from __future__ import annotations

import json
import os
import select
import time
from typing import Callable


class NotReady(RuntimeError):
    """The process exited, or said nothing within the time given; the message says which."""


def announce(fd: int | None, **fields) -> None:
    """Write ``fields`` as one JSON line to ``fd`` and close it (nothing when ``fd`` is None)."""
    if fd is None:
        return
    data = (json.dumps(fields, sort_keys=True) + "\n").encode()
    try:
        while data:
            data = data[os.write(fd, data):]
    finally:
        os.close(fd)


def wait_ready(fd: int, timeout_s: float, alive: Callable[[], bool] = lambda: True) -> dict:
    """The JSON object a process announced on the read end ``fd`` of its ready pipe.

    Waits at most ``timeout_s`` of wall time, checking ``alive()`` every 0.1 s; raises
    ``NotReady`` when the process closes the pipe unannounced (it exited), stops being alive, or
    the time runs out. Closes ``fd``.
    """
    deadline = time.monotonic() + timeout_s
    data = b""
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise NotReady(f"no readiness message within {timeout_s:g} s")
            ready, _, _ = select.select([fd], [], [], min(0.1, left))
            if not ready:
                if not alive():
                    raise NotReady("the process exited before it was ready")
                continue
            chunk = os.read(fd, 65536)
            if not chunk:
                break
            data += chunk
            if data.endswith(b"\n"):
                break
    finally:
        os.close(fd)
    if not data:
        raise NotReady("the process exited before it was ready")
    try:
        fields = json.loads(data)
    except ValueError:
        raise NotReady(f"its readiness message is not JSON: {data[:200]!r}") from None
    if not isinstance(fields, dict):
        raise NotReady(f"its readiness message is not a JSON object: {data[:200]!r}")
    return fields
