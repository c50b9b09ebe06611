"""The one way the project compiles its hot kernels.

``error_model="numpy"`` lets a division by zero give inf/NaN instead of raising, which removes a
branch from every division in the physics and control laws (NaNs are caught at the edges: the
mixer and the scoring).

Compiled code is cached on disk, under numba's cache directory (``NUMBA_CACHE_DIR``, else
``~/.cache/quadsitl/numba``) in a folder named after a digest of the project's sources. numba
checks only the source file of the kernel it loads, so a kernel that inlines one from another
module (the in-process flight inlines the control laws) would otherwise keep the old compiled
copy after that module changed: a checkout updated in place would fly stale laws. A new digest
compiles everything once (about a minute on two cores).

``inlined_kernel`` is for a small step called per vehicle and tick: numba inlines it into its
caller before compiling, because a compiled call takes a reference on each array argument and
drops it on return (two atomic counts per argument, which LLVM keeps), and for such a step that
costs more than its work (the sensor suite's per-vehicle tick and the filter's input stage:
12 % of a 100-vehicle batch flight on the filter, measured with ``bench/estimation.py``).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from numba import config, njit

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("autopilot", "link", "plant", "tuning")  # every package that holds or calls kernels


def sources_digest(root: Path = ROOT) -> str:
    """A digest of every Python source of ``PACKAGES`` under ``root`` (names and contents)."""
    digest = hashlib.sha256()
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """Where the compiled kernels of these sources are cached."""
    base = os.environ.get("NUMBA_CACHE_DIR") or Path(
        os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "quadsitl" / "numba"
    return Path(base) / sources_digest()


@contextmanager
def compile_lock(part: str) -> Iterator[None]:
    """Hold the lock of ``part`` of the kernels in the cache folder while compiling it: a
    second process that wants the same part meanwhile (a test worker, a Dask worker, the next
    vehicle of ``quadsitl sitl --count``) waits, then loads what the first wrote instead of
    compiling it a second time beside it."""
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / f"{part}.lock", "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


config.CACHE_DIR = str(cache_dir())  # before any kernel is decorated: each takes it then
kernel = njit(cache=True, error_model="numpy")
inlined_kernel = njit(cache=True, error_model="numpy", inline="always")  # see the docstring
