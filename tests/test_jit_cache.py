"""Where compiled kernels are cached (``link.jit``): a folder per digest of the sources, so a
changed module recompiles every kernel that inlines it, not only the kernels in its own file."""

import os
import subprocess
import sys
from pathlib import Path

from link import jit


def _tree(root: Path) -> None:
    for package in jit.PACKAGES:
        (root / package).mkdir(parents=True)
        (root / package / "mod.py").write_text(f"X = '{package}'\n")


def test_the_digest_changes_with_any_source_of_the_kernel_packages(tmp_path):
    _tree(tmp_path)
    before = jit.sources_digest(tmp_path)
    assert jit.sources_digest(tmp_path) == before  # the same sources, the same folder
    (tmp_path / "autopilot" / "mod.py").write_text("X = 'changed'\n")
    changed = jit.sources_digest(tmp_path)
    assert changed != before
    (tmp_path / "plant" / "new.py").write_text("")  # a new module counts too
    added = jit.sources_digest(tmp_path)
    assert added not in (before, changed)
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "x.py").write_text("no kernels here")  # outside the packages: ignored
    assert jit.sources_digest(tmp_path) == added


def test_kernels_are_cached_under_the_digest_of_these_sources(tmp_path):
    probe = ("from numba.core import config; from link import jit; "
             "print(config.CACHE_DIR); print(jit.sources_digest())")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}, timeout=60)
    cache_dir, digest = out.stdout.split()
    assert Path(cache_dir) == tmp_path / digest
