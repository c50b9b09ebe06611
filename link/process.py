"""What every long-running process of the project shares: clean stops on SIGINT and SIGTERM,
its parent's death, timeout flags."""

from __future__ import annotations

import argparse
import ctypes
import signal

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


def positive_seconds(text: str) -> float:
    """The argparse type of a timeout flag: seconds > 0 (``inf``: never)."""
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a number of seconds > 0, got {text!r}")
    return value
