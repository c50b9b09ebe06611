"""What every long-running process of the project shares: clean stops on SIGINT and SIGTERM."""

from __future__ import annotations

import signal


def install_stop_handlers(process) -> None:
    """SIGINT and SIGTERM call ``process.stop()``: its loop ends, logs are written, sockets closed."""
    signal.signal(signal.SIGINT, process.stop)
    signal.signal(signal.SIGTERM, process.stop)
