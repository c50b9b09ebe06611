"""The installed package carries every data file the sources read: the tests run from the source
tree, where a file missing from ``pyproject.toml``'s package data is still found, but a user's
``pip install .`` would lack it (the estimator tunings once were: ``quadsitl fly`` refused to
start on a fresh install). CI installs the package as a user does (``pip install '.[test]'``),
so there the installed distribution's file list is checked against the tracked data files."""

from __future__ import annotations

import importlib.metadata
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("plant", "autopilot", "link", "tuning", "flighttest")
DATA_SUFFIXES = (".yaml", ".yml", ".json", ".csv", ".txt")


def test_the_installed_package_holds_every_data_file_of_the_sources():
    tracked = subprocess.run(["git", "ls-files", *PACKAGES], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.split()
    data = {path for path in tracked if path.endswith(DATA_SUFFIXES)}
    assert "autopilot/estimation/tunings/sitl.yaml" in data  # the test sees what it guards
    installed = {str(f) for f in importlib.metadata.files("quadsitl") or ()}
    if not any(path.startswith("autopilot/") for path in installed):
        pytest.skip("an editable install: the source tree is the package")
    assert sorted(data - installed) == []
