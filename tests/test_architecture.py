"""The import rules of the layout, read from every module's imports with ``ast``.

    link  <-  plant, autopilot  <-  tuning.scenarios  <-  tuning.flights
          <-  tuning.analysis  <-  tuning.search  <-  tuning.cli
    link  <-  flighttest (the pytest plugin: a client of the vehicle, over MAVLink and the
              plant's clock pipe; only its zygote, which forks the vehicle's processes, imports
              their entry points)

An arrow points from what is imported to who imports it. The plant and the autopilot meet only
through MAVLink, so neither imports the other; ``link`` imports neither; nothing below
``tuning`` imports it. Inside the autopilot the flight core does not know the commander, and
the commander does not know the ground-station face. Imports inside functions count too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("link", "plant", "autopilot", "tuning", "flighttest")
MAX_LINES = 500

# A module whose name starts with the key may import nothing that starts with a listed prefix.
FORBIDDEN = {
    "link": ("plant", "autopilot", "tuning", "flighttest"),
    "plant": ("autopilot", "tuning", "flighttest"),
    "autopilot": ("plant", "tuning", "flighttest"),
    "tuning": ("flighttest",),
    "flighttest": ("plant", "autopilot", "tuning"),
    # the pack's physics and data: pure, no process, no socket, no other concern of the plant
    "plant.power": ("plant.sitl", "plant.lockstep", "plant.held_clock", "plant.__main__",
                    "plant.sensors", "plant.vehicle", "plant.replay", "link.mavlink",
                    "link.csocket"),
    "autopilot.model": ("autopilot.control", "autopilot.commander", "autopilot.gcs",
                        "autopilot.sitl", "autopilot.__main__"),
    "autopilot.control": ("autopilot.commander", "autopilot.gcs", "autopilot.sitl",
                          "autopilot.__main__"),
    "autopilot.estimation": ("autopilot.control", "autopilot.commander", "autopilot.gcs",
                             "autopilot.sitl", "autopilot.__main__", "autopilot.failures"),
    "autopilot.failures": ("autopilot.control", "autopilot.commander", "autopilot.gcs",
                           "autopilot.sitl", "autopilot.__main__"),
    "autopilot.sensing": ("autopilot.control", "autopilot.commander", "autopilot.gcs",
                          "autopilot.sitl", "autopilot.__main__"),
    "autopilot.commander": ("autopilot.gcs", "autopilot.sitl", "autopilot.__main__"),
    "autopilot.gcs": ("autopilot.sitl", "autopilot.__main__"),
    "tuning.scenarios": ("tuning.flights", "tuning.analysis", "tuning.search", "tuning.cli"),
    "tuning.flights": ("tuning.analysis", "tuning.search", "tuning.cli"),
    "tuning.analysis": ("tuning.search", "tuning.cli"),
    "tuning.search": ("tuning.cli",),
}


def module_files() -> dict[str, Path]:
    """{dotted module name: file} of every module of the packages."""
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


MODULES = module_files()


def imported(path: Path, module: str) -> set[str]:
    """Every module name ``path`` imports (absolute; relative imports resolved)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names.add(base)
            # "from tuning.cli import fly" imports the module tuning.cli.fly
            names.update(f"{base}.{alias.name}" for alias in node.names
                         if f"{base}.{alias.name}" in MODULES)
    return names


# Exceptions to FORBIDDEN: the modules a module may import although its package may not.
ALLOWED = {
    # the zygote forks the vehicle's processes: it runs their mains, warmed by the template
    "flighttest.zygote": ("plant.__main__", "autopilot.__main__", "tuning.flights.template"),
}


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def violations(module: str, names: set[str]) -> list[str]:
    out = []
    allowed = ALLOWED.get(module, ())
    for owner, banned in FORBIDDEN.items():
        if _under(module, owner):
            out += [f"{module} imports {name}" for name in sorted(names)
                    for prefix in banned if _under(name, prefix)
                    and not any(_under(name, ok) for ok in allowed)]
    return out


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_run_one_way(module):
    assert violations(module, imported(MODULES[module], module)) == []


@pytest.mark.parametrize(("module", "names", "expected"), [
    ("link.config", {"plant.airframe"}, ["link.config imports plant.airframe"]),
    ("autopilot.control.mixer", {"autopilot.gcs.parameters"},
     ["autopilot.control.mixer imports autopilot.gcs.parameters"]),
    ("tuning.flights.pairs", {"tuning.analysis.scoring", "plant.sitl"},
     ["tuning.flights.pairs imports tuning.analysis.scoring"]),
    ("tuning.search.tuner", {"tuning.analysis.objective", "tuning.flights.setup"}, []),
    ("autopilot.sitl", {"plant", "link.mavlink"}, ["autopilot.sitl imports plant"]),
    ("plant.power.supply", {"plant.airframe", "plant.sitl"},
     ["plant.power.supply imports plant.sitl"]),
    ("flighttest.vehicle", {"autopilot.commander.modes", "link.geo"},
     ["flighttest.vehicle imports autopilot.commander.modes"]),
    ("flighttest.zygote", {"plant.__main__", "tuning.flights.template", "plant.sitl"},
     ["flighttest.zygote imports plant.sitl"]),
    ("tuning.cli.sitl", {"flighttest.plugin"}, ["tuning.cli.sitl imports flighttest.plugin"]),
])
def test_the_rules_catch_what_they_forbid(module, names, expected):
    assert violations(module, names) == expected


def test_relative_and_submodule_imports_are_resolved(tmp_path):
    path = tmp_path / "x.py"
    path.write_text("from . import scoring\nfrom ..flights import setup\n"
                    "from tuning.cli import fly\n\ndef f():\n    import plant.sitl\n")
    names = imported(path, "tuning.analysis.x")
    assert {"tuning.analysis", "tuning.flights", "tuning.cli.fly", "plant.sitl"} <= names


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_module_is_over_500_lines(module):
    lines = len(MODULES[module].read_text().splitlines())
    assert lines <= MAX_LINES, f"{MODULES[module].relative_to(ROOT)} has {lines} lines"


def test_every_test_module_has_its_own_name():
    """The suite's folders have no __init__.py: pytest imports each test module by its base
    name, so two of one name make the collection fail (an "import file mismatch")."""
    names = [p.name for folder in ("tests", "examples/flight_tests")
             for p in (ROOT / folder).glob("test_*.py")]
    assert sorted(n for n in set(names) if names.count(n) > 1) == []
