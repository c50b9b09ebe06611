"""What every long-running process of the project shares: clean stops on SIGINT and SIGTERM,
its parent's death, timeout flags."""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import sys
import threading
import time

_LIBC = ctypes.CDLL(None, use_errno=True)  # loaded once: forked children call prctl at start


def install_stop_handlers(process) -> None:
    """SIGINT and SIGTERM call ``process.stop()``: its loop ends, logs are written, sockets closed."""
    signal.signal(signal.SIGINT, process.stop)
    signal.signal(signal.SIGTERM, process.stop)


def die_with_parent(sig: int = signal.SIGKILL) -> None:
    """Ask Linux to send ``sig`` to this process when its parent dies (``PR_SET_PDEATHSIG``).

    Forked pairs and warm templates call it first, so no child outlives a killed tuner. It is a
    no-op where ``prctl`` is not available.
    """
    try:
        _LIBC.prctl(1, int(sig), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except AttributeError:
        pass


PARENT_ENV = "QUADSITL_DIE_WITH_PARENT"


def die_with_launcher() -> None:
    """Die (SIGTERM) with the process that started this one, when it asked for that by setting
    ``QUADSITL_DIE_WITH_PARENT`` to its pid (the flight-test plugin does: a Popen ``preexec_fn``
    is unsafe in its threaded process). A parent already gone ends this process at once."""
    parent = os.environ.pop(PARENT_ENV, None)
    if parent is None or not parent.isdigit():
        return
    die_with_parent(signal.SIGTERM)
    if os.getppid() != int(parent):  # it died before the request was in place
        sys.exit(1)


def exit_unless_stopped_within(grace_s: float, message: str, code: int = 130) -> None:
    """Start a daemon thread that prints ``message`` and ends this process with ``code`` after
    ``grace_s`` seconds.

    A clean stop that finishes first ends the process and the thread with it. Called on the
    first stop signal of a process whose clean stop waits for others it cannot interrupt
    (``quadsitl tune`` joining a worker pool: CPython's ProcessPoolExecutor can wedge in its
    shutdown, seen once under load): the stop then takes at most ``grace_s``. Its children die
    with it (``die_with_parent``). Calling it again does nothing more.
    """
    if any(t.name == "exit-unless-stopped" for t in threading.enumerate()):
        return

    def watch() -> None:
        time.sleep(grace_s)
        print(message, file=sys.stderr, flush=True)
        os._exit(code)

    threading.Thread(target=watch, name="exit-unless-stopped", daemon=True).start()


def positive_seconds(text: str) -> float:
    """The argparse type of a timeout flag: seconds > 0 (``inf``: never)."""
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a number of seconds > 0, got {text!r}")
    return value
