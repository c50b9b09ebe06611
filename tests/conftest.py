from pathlib import Path

import pytest
import yaml

from autopilot.model import load_model
from plant.airframe import load_airframe

pytest_plugins = ("pytester",)  # tests/test_flighttest_plugin.py runs pytest on test files


@pytest.fixture(scope="session")
def airframe():
    return load_airframe()


@pytest.fixture(scope="session")
def vehicle_model():
    """The autopilot's model of the ST-450 (equal in value to ``airframe``)."""
    return load_model()


@pytest.fixture
def short_helix_file(tmp_path) -> Path:
    """A scenario file: the helix cut to 1 s (a trajectory, so every axis has goodness)."""
    path = tmp_path / "helix-1s.yaml"
    helix = Path(__file__).resolve().parents[1] / "tuning" / "scenarios" / "helix.yaml"
    data = yaml.safe_load(helix.read_text())
    path.write_text(yaml.safe_dump({**data, "name": "helix-1s", "duration_s": 1.0}))
    return path


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels(request):
    """Every kernel a plant or autopilot runs, compiled into numba's on-disk cache before the
    first test: on a fresh clone the first processes would otherwise each compile for seconds,
    and tests waiting for their first lines would measure the compiler, not the vehicle.
    Under pytest-xdist each worker starts at another part of the compiling (a cold cache:
    two workers compile half each, then load the other half)."""
    import gc

    from tuning.flights.template import warm_template
    worker = getattr(request.config, "workerinput", {}).get("workerid", "gw0")
    warm_template(first=int(worker[2:]) if worker[2:].isdigit() else 0)
    gc.unfreeze()  # the template freezes its objects for forked children; tests fork no template


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist's ``--dist loadgroup`` (pyproject.toml): the tests of a file that
    share a module- or class-scoped fixture (one vehicle flown by tests in order, a flight
    computed once) run on one worker, in order; every other test goes to whichever worker is
    free, so the long files do not leave the other worker idle at the end of the run."""
    for item in items:
        fixtures = getattr(item, "_fixtureinfo", None)
        if fixtures is None:
            continue
        if any(defs[-1].scope in ("module", "class")
               for defs in fixtures.name2fixturedefs.values() if defs):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


@pytest.fixture(scope="module")
def zygote(tmp_path_factory):
    """A flight-test zygote (``flighttest.zygote``) for the vehicles of one test module."""
    from flighttest.launch import Zygote
    z = Zygote(tmp_path_factory.mktemp("zygote"))
    yield z
    z.close()
