"""Every public module, class and function says what it is (python-control style check)."""

import importlib
import inspect
import pkgutil

import pytest

PACKAGES = ["plant", "autopilot", "link", "tuning"]


def public_modules():
    for package in PACKAGES:
        yield importlib.import_module(package)
        for info in pkgutil.walk_packages(importlib.import_module(package).__path__, f"{package}."):
            yield importlib.import_module(info.name)


MODULES = list(public_modules())


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__)
def test_public_objects_have_docstrings(module):
    assert module.__doc__ and module.__doc__.strip(), f"{module.__name__} has no module docstring"
    missing = []
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj) or inspect.isclass(obj) or hasattr(obj, "py_func"):
            doc = getattr(obj, "__doc__", None) or getattr(getattr(obj, "py_func", None), "__doc__", None)
            # a dataclass without a docstring gets its signature as __doc__: that does not count
            if not (doc and doc.strip()) or doc.startswith(f"{name}("):
                missing.append(name)
    assert not missing, f"{module.__name__}: no docstring on {', '.join(missing)}"


def test_control_law_docstrings_state_their_differences_from_the_print():
    from autopilot.control.bsc import bsc_law
    from autopilot.control.pd import pd_law
    from autopilot.control.smc import smc_law
    for law in (pd_law, smc_law, bsc_law):
        doc = law.py_func.__doc__
        assert "print" in doc and "eq." in doc, law.py_func.__name__
