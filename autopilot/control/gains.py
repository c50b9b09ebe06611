"""Controller gains and options, read from YAML gain files (presets or a user's own copy).

A gain file names its controller (one of ``controllers.REGISTRY``) and gives each of its
altitude, roll, pitch and yaw loops the fields of that controller's loop class, with the
paper's names: PD ``kp, kd`` (Table 10), SMC ``k1, k2`` and an optional boundary-layer width
(Table 11), BSC ``c1, c2`` (Table 12). The outer position loop is the same for every
controller (``x`` and ``y``: ``kp, kd``, the tables' k_x1, k_x2 or c_x1, c_x2, and an optional
integral gain ``ki``, 0 in the paper). ``options``
holds loop rates, limits and the readings of the paper that its print leaves open (see
``Options``). Names, kinds and loop classes of the controllers all come from the registry.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from autopilot.control.controllers import REGISTRY
from autopilot.control.layout import (G_ALT, G_BOUNDARY, G_COUNT, G_EXTRA, G_PITCH, G_ROLL,  # noqa: F401
                                      G_X, G_Y, G_YAW)
from autopilot.control.options import Options
from autopilot.control.outer import PositionLoop
from autopilot.control.registration import Controller, extra_field, tuned_fields
from link.config import ConfigError, build, builtin_names, read_yaml, resolve

PRESET_DIR = Path(__file__).parents[1] / "presets"
CONTROLLERS: tuple[str, ...] = tuple(c.name for c in REGISTRY)
KIND: Mapping[str, int] = MappingProxyType({c.name: i for i, c in enumerate(REGISTRY)})
LOOP_CLASSES: Mapping[str, type] = MappingProxyType({c.name: c.loop for c in REGISTRY})
# packing order of the inner loops (the laws' loop order) and of the outer position loop
INNER_LOOPS = ("altitude", "roll", "pitch", "yaw")
POSITION_LOOPS = ("x", "y")


def controller_spec(name: str) -> Controller:
    """The registered controller called ``name`` (ValueError if there is none)."""
    if name not in KIND:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}; got {name!r}")
    return REGISTRY[KIND[name]]


def with_acceleration_feedforward(gains: Gains, weight: float = 1.0) -> Gains:
    """``gains`` flying with the reference's acceleration fed forward (the
    ``acceleration_feedforward`` option, ``AP_ACC_FF``): what a jerk-limited reference whose
    acceleration is known (the ground-station vehicle's navigator) is flown with, as PX4 does."""
    return dataclasses.replace(gains, options=dataclasses.replace(
        gains.options, acceleration_feedforward=weight))


def with_derived_laws(gains: Gains) -> Gains:
    """``gains`` flown with the project's derived SMC and BSC laws and the exact model inversion
    (the ``input_factors``, ``smc_rate_term`` and ``bsc_second_error`` options at their defaults).

    The paper presets fly the paper's reading of its laws, whose printed b factors and SMC rate
    term make the attitude loops fast and fragile under link delay (docs/paper-reproduction.md);
    this is the same gains on the laws this project derives.
    """
    default = Options()
    return dataclasses.replace(gains, options=dataclasses.replace(
        gains.options, input_factors=default.input_factors, smc_rate_term=default.smc_rate_term,
        bsc_second_error=default.bsc_second_error))


ACTUATORS = ("esc", "ideal")  # the plant's actuators, named as ``python -m plant`` names them


def default_preset(controller: str | None = None, actuator: str = "ideal") -> str:
    """The gain preset ``controller`` flies by default (the first registered one's for None):
    the paper's for the ``ideal`` actuator, the tuned physical-vehicle preset for ``esc``."""
    spec = controller_spec(controller or CONTROLLERS[0])
    if actuator not in ACTUATORS:
        raise ValueError(f"actuator must be one of {', '.join(ACTUATORS)}, got {actuator!r}")
    return spec.vehicle_preset if actuator == "esc" else spec.default_preset


@dataclass(frozen=True, kw_only=True)
class _Shared:
    """What every gain file has besides its inner loops: position gains, name and options."""

    x: PositionLoop
    y: PositionLoop
    controller: str
    source: str = ""
    options: Options = Options()


@dataclass(frozen=True, kw_only=True)
class Gains(_Shared):
    """Gains of one controller: its inner loops, the PD position loop (``x``, ``y``), options.

    ``roll``, ``pitch``, ``yaw`` and ``altitude`` are instances of the registered loop class of
    ``controller`` (``Controller.loop``); checked on construction (and by ``dataclasses.replace``).
    """

    roll: Any
    pitch: Any
    yaw: Any
    altitude: Any

    def __post_init__(self) -> None:
        loop_class = controller_spec(self.controller).loop
        for name in INNER_LOOPS:
            if not isinstance(getattr(self, name), loop_class):
                raise ValueError(f"{name} of {self.controller} gains must be a "
                                 f"{loop_class.__name__}, got {getattr(self, name)!r}")
        for name in POSITION_LOOPS:
            if not isinstance(getattr(self, name), PositionLoop):
                raise ValueError(f"{name} must be a PositionLoop, got {getattr(self, name)!r}")


_SHARED = tuple(f.name for f in dataclasses.fields(_Shared))
_SECTIONS = tuple(f.name for f in dataclasses.fields(Gains))  # in the order they are checked

def preset_names() -> list[str]:
    """Names of the built-in gain presets."""
    return builtin_names(PRESET_DIR)


def gains_from_mapping(data: dict, source: str) -> Gains:
    """Validate a gain mapping (as read from YAML) and build its ``Gains``.

    The checks and their messages are those of ``link.config.build`` on a dataclass whose inner
    loops have the controller's loop class: the controller first, then unknown keys, then each
    section in the order of ``Gains``' fields (position loops and options, then inner loops).
    """
    name = data.get("controller")
    if not isinstance(name, str) or name not in KIND:
        raise ConfigError(f"{source}: key 'controller' must be one of {', '.join(CONTROLLERS)}; "
                          f"got {name!r}")
    unknown = sorted(set(data) - set(_SECTIONS), key=str)  # YAML keys may be ints or bools too
    if unknown:
        raise ConfigError(f"{source}: unknown key '{unknown[0]}' "
                          f"(accepted keys: {', '.join(sorted(_SECTIONS))})")
    shared = build(_Shared, {k: v for k, v in data.items() if k in _SHARED}, source=source)
    loop_class = controller_spec(name).loop
    loops = {}
    for loop in _SECTIONS[len(_SHARED):]:
        if loop not in data:
            raise ConfigError(f"{source}: missing key '{loop}'")
        loops[loop] = build(loop_class, data[loop], source=source, prefix=f"{loop}.")
    return Gains(**{k: getattr(shared, k) for k in _SHARED}, **loops)


def load_gains(name_or_path: str | Path) -> Gains:
    """Load a preset by name (``pd-ga``, ``smc-pso``, ...) or a gain file by path."""
    path = resolve(name_or_path, PRESET_DIR, "gain preset", "presets")
    return gains_from_mapping(read_yaml(path), str(path))


def pack_gains(gains: Gains) -> np.ndarray:
    """Flatten gains into the vector of the compiled laws (layout ``G_*``).

    Per loop (``INNER_LOOPS`` then ``POSITION_LOOPS``) its two tuned gains; per loop its extra
    setting, if its loop class has one, at ``G_EXTRA + i``.
    """
    out = np.zeros(G_COUNT)
    for i, name in enumerate(INNER_LOOPS + POSITION_LOOPS):
        loop = getattr(gains, name)
        first, second = tuned_fields(type(loop))
        out[2 * i], out[2 * i + 1] = getattr(loop, first.name), getattr(loop, second.name)
        extra = extra_field(type(loop))
        if extra is not None:
            out[G_EXTRA + i] = getattr(loop, extra.name)
    return out


def rate_divisors(options: Options, physics_rate_hz: float) -> tuple[int, int]:
    """(physics steps per inner tick, inner ticks per outer tick); both rates must divide exactly."""
    def ratio(fast: float, slow: float, what: str) -> int:
        n = round(fast / slow)
        if n < 1 or not math.isclose(n * slow, fast, rel_tol=1e-9):
            raise ConfigError(f"{what}: {slow:g} Hz must be an integer divisor of {fast:g} Hz")
        return n
    sub = ratio(physics_rate_hz, options.inner_rate_hz, "options.inner_rate_hz")
    outer = ratio(options.inner_rate_hz, options.outer_rate_hz, "options.outer_rate_hz")
    return sub, outer


def gains_mapping(gains: Gains) -> dict:
    """The gain file's mapping of ``gains`` (the inverse of ``gains_from_mapping``)."""
    data = dataclasses.asdict(gains)
    order = ("controller", "source", "roll", "pitch", "yaw", "altitude", "x", "y", "options")
    return {key: data[key] for key in order}


def write_gains(gains: Gains, path: str | Path, header: str = "") -> Path:
    """Write ``gains`` as a gain file that ``load_gains`` (and ``--gains``) reads back."""
    import yaml
    path = Path(path)
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    path.write_text(comment + yaml.safe_dump(gains_mapping(gains), sort_keys=False))
    return path
