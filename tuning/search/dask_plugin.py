"""The Dask worker plugin that makes every worker of a cluster a warm template."""

from __future__ import annotations

import ctypes
import ctypes.util

from distributed import WorkerPlugin

# glibc's mallopt parameters (malloc.h)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
TRIM_THRESHOLD_BYTES = 512 << 20
MMAP_THRESHOLD_BYTES = 32 << 20  # glibc's largest


def keep_freed_memory() -> bool:
    """Let glibc's allocator keep and reuse freed memory in this process; False where the C
    library has no ``mallopt`` (not glibc).

    Dask's nanny starts every worker with ``MALLOC_TRIM_THRESHOLD_=65536``
    (``distributed.nanny.pre-spawn-environ``), to hand freed memory back to the system. Setting
    it also fixes glibc's mmap threshold at 128 kB, so every array of a batch flight's log
    (megabytes) is a fresh mapping whose pages fault in again: an evaluation took 0.52 s
    against 0.39 s without it, and 0.37 s with these settings (15 candidates of the vehicle
    study's roll stage, ``MALLOC_TRIM_THRESHOLD_=65536`` set by hand on one process)."""
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
                and mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES))


class WarmTemplatePlugin(WorkerPlugin):
    """Warm each worker once (imports and compiled kernels) as it joins the cluster, with the
    allocator that batch flights need (``keep_freed_memory``)."""

    name = "quadsitl-warm-template"

    def setup(self, worker) -> None:
        from tuning.flights.template import warm_template
        keep_freed_memory()
        warm_template()
