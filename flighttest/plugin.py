"""The pytest plugin (entry point ``pytest11``: installed with the package, no conftest needed).

Fixtures: ``sitl_vehicle`` (one vehicle), ``sitl_vehicles`` (``count`` of them, default 2) and
``sitl``, the factory behind both: ``sitl(count=1, speed=, seed=, controller=, gains=,
sensors=, estimator=, wind=, params=, home=, link=, actuator=, battery=, battery_start_pct=)``
returns a vehicle (a list for ``count`` > 1). ``@pytest.mark.sitl(...)`` takes the same
settings for a test's fixtures.
Options: ``--sitl-speed`` (factor of real time or ``max``), ``--sitl-seed``,
``--sitl-artifacts DIR``, ``--sitl-keep failed|all|none``.

Every vehicle of a test starts fresh and is stopped after it. For a failed test (or every test
with ``--sitl-keep all``) its tlog, a CSV of truth and estimate, a plot of the track, the
processes' output and a one-line repro are kept under ``--sitl-artifacts`` and named in the
failure report.
"""

from __future__ import annotations

import re
import shutil
import tempfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pytest

from flighttest import artifacts
from flighttest.launch import VehicleConfig, Zygote
from flighttest.vehicle import Fleet, SitlVehicle

DEFAULT_SPEED = "20"
SETTINGS = ("count", "speed", "seed", "controller", "gains", "sensors", "estimator", "wind",
            "params", "home", "link", "actuator", "battery", "battery_start_pct")
VEHICLES = pytest.StashKey[list]()


def _speed(text: str) -> float | None:
    if text == "max":
        return None
    value = float(text)
    if not value > 0:
        raise ValueError(f"--sitl-speed must be a factor > 0 or 'max', got {text!r}")
    return value


def pytest_addoption(parser) -> None:
    group = parser.getgroup("sitl", "quadsitl SITL flight tests")
    group.addoption("--sitl-speed", default=DEFAULT_SPEED, metavar="FACTOR|max",
                    help=f"simulated time at most FACTOR times real time, or max (default "
                         f"{DEFAULT_SPEED}); the plugin's API flies the same at any speed")
    group.addoption("--sitl-seed", type=int, default=0, metavar="SEED",
                    help="seed of the sensor noise, wind and link (vehicle i of a test: SEED + i)")
    group.addoption("--sitl-artifacts", default="sitl-artifacts", metavar="DIR",
                    help="where the artifacts of kept tests go (default ./sitl-artifacts)")
    group.addoption("--sitl-keep", choices=("failed", "all", "none"), default="failed",
                    help="whose artifacts to keep: failed tests (default), all or none")


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", "sitl(**settings): settings of the test's SITL vehicles "
                            f"(the sitl factory's keywords: {', '.join(SETTINGS)})")
    _speed(config.getoption("--sitl-speed"))  # a bad value stops the run here, named


def pytest_report_header(config) -> str:
    try:
        package = version("quadsitl")
    except PackageNotFoundError:
        package = "(not installed)"
    return (f"quadsitl {package}: SITL vehicles at speed {config.getoption('--sitl-speed')}, "
            f"seed {config.getoption('--sitl-seed')}; artifacts of "
            f"{config.getoption('--sitl-keep')} tests in {config.getoption('--sitl-artifacts')}")


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    """A failed setup or call (every call with ``--sitl-keep all``) keeps the test's artifacts
    and names them in a section of its report."""
    outcome = yield
    report = outcome.get_result()
    vehicles = item.stash.get(VEHICLES, [])
    if report.when in ("setup", "call") and vehicles:
        keep = item.config.getoption("--sitl-keep")
        if (keep == "all" and report.when == "call") or (keep == "failed" and report.failed):
            report.sections.append(("sitl artifacts", _keep_artifacts(item, vehicles)))


def _keep_artifacts(item, vehicles: list[SitlVehicle]) -> str:
    """Stop the test's vehicles and keep their artifacts; the report's words on them."""
    config = item.config
    root = Path(config.getoption("--sitl-artifacts"))
    if not root.is_absolute():
        root = Path(config.invocation_params.dir) / root
    folder = root / re.sub(r"[^\w.-]+", "_", item.nodeid).strip("_")
    shutil.rmtree(folder, ignore_errors=True)
    repro = (f"pytest '{item.nodeid}' --sitl-seed {config.getoption('--sitl-seed')} "
             f"--sitl-speed {config.getoption('--sitl-speed')}")
    lines = [f"kept in {folder}:"]
    for i, vehicle in enumerate(vehicles):
        vehicle.close()
        title = f"{item.nodeid} vehicle {i} (seed {vehicle.config.seed})"
        written = artifacts.keep(vehicle, folder / f"vehicle-{i}", title, repro)
        lines.append(f"  vehicle-{i}/: " + ", ".join(p.name for p in written))
    lines.append(f"repro: {repro}")
    return "\n".join(lines)


def _settings(request, given: dict) -> dict:
    """The factory's keywords over the test's marker over the command line."""
    unknown = set(given) - set(SETTINGS)
    marker = request.node.get_closest_marker("sitl")
    marked = dict(marker.kwargs) if marker is not None else {}
    unknown |= set(marked) - set(SETTINGS)
    if unknown:
        raise TypeError(f"unknown SITL setting(s) {', '.join(sorted(unknown))}: the accepted "
                        f"ones are {', '.join(SETTINGS)}")
    config = request.config
    return {"speed": _speed(config.getoption("--sitl-speed")),
            "seed": config.getoption("--sitl-seed"), **marked, **given}


@pytest.fixture(scope="session")
def sitl_zygote(tmp_path_factory):
    """The warm process that forks every vehicle of the session (``flighttest.zygote``),
    started at the first vehicle."""
    started: list[Zygote] = []

    def get() -> Zygote:
        if not started:
            started.append(Zygote(tmp_path_factory.mktemp("sitl-zygote")))
        return started[0]

    yield get
    for zygote in started:
        zygote.close()


@pytest.fixture
def sitl(request, sitl_zygote):
    """The factory of SITL vehicles: ``sitl(**settings)`` (see the module docstring)."""
    vehicles: list[SitlVehicle] = []
    request.node.stash[VEHICLES] = vehicles
    fleet = Fleet()
    workdirs = Path(tempfile.mkdtemp(prefix="sitl-"))

    def make(**given):
        s = _settings(request, given)
        count = int(s.pop("count", 1))
        params = s.pop("params", None) or {}
        made = []
        for i in range(count):
            index = len(vehicles)
            config = VehicleConfig(**{**s, "seed": s["seed"] + index, "system_id": 1 + index})
            vehicle = SitlVehicle(config, workdirs / f"vehicle-{index}", sitl_zygote(), fleet)
            vehicles.append(vehicle)
            for name, value in params.items():
                vehicle.gcs.set_param(name, value)
            made.append(vehicle)
        return made[0] if count == 1 and "count" not in given else made

    yield make
    for vehicle in vehicles:
        vehicle.close()
    shutil.rmtree(workdirs, ignore_errors=True)


@pytest.fixture
def sitl_vehicle(sitl) -> SitlVehicle:
    """One SITL vehicle, held at t = 0 (the test's marker gives its settings)."""
    return sitl(count=1)[0]


@pytest.fixture
def sitl_vehicles(sitl, request) -> list[SitlVehicle]:
    """``count`` SITL vehicles (the marker's, default 2) sharing one simulated clock."""
    marker = request.node.get_closest_marker("sitl")
    count = marker.kwargs.get("count", 2) if marker is not None else 2
    return sitl(count=count)
