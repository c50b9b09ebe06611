"""Controller gains and options, read from YAML gain files (presets or a user's own copy).

A gain file names its controller and gives two gains per loop, with the paper's names:
PD ``kp, kd`` (Table 10), SMC ``k1, k2`` and an optional boundary-layer width (Table 11), BSC
``c1, c2`` (Table 12). The outer position loop is PD for every controller (``x`` and ``y``,
``kp, kd``; the tables call them k_x1, k_x2 or c_x1, c_x2). ``options`` holds loop rates,
limits and the readings of the paper that its print leaves open (see ``Options``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

import numpy as np

from link.config import ConfigError, build, builtin_names, limits, read_yaml, resolve

PRESET_DIR = Path(__file__).parents[1] / "presets"
CONTROLLERS = ("pd", "smc", "bsc")
KIND = {name: i for i, name in enumerate(CONTROLLERS)}
GAIN = limits(ge=0)


@dataclass(frozen=True)
class PdLoop:
    """Proportional gain ``kp`` and derivative gain ``kd`` of one PD loop (Table 10)."""

    kp: float = field(metadata=GAIN)
    kd: float = field(metadata=GAIN)


@dataclass(frozen=True)
class SmcLoop:
    """Sliding surface slope ``k1``, switching gain ``k2``, boundary-layer width ``boundary``.

    ``boundary`` is in the units of the surface S = k1 e + de/dt (rad/s or m/s); 0 is the pure
    sign function of eq. (28).
    """

    k1: float = field(metadata=GAIN)
    k2: float = field(metadata=GAIN)
    boundary: float = field(default=0.0, metadata=GAIN)


@dataclass(frozen=True)
class BscLoop:
    """Backstepping gains ``c1`` (first error) and ``c2`` (second error) of one loop (Table 12)."""

    c1: float = field(metadata=GAIN)
    c2: float = field(metadata=GAIN)


@dataclass(frozen=True)
class Options:
    """Rates, limits and modelling readings of the autopilot.

    ``attitude_input``: ``torque`` - the attitude laws' U2..U4 are body torques (N m);
    ``force_times_arm`` - U2, U3 are rotor force differences (N) that act through the arm, as
    eq. (7) prints. Only PD is affected: SMC and BSC invert their model either way.
    ``saturation``: ``airframe`` - eq. (17)-(18) with limits from the rotor-speed range of the
    running ESC and a mixer that keeps thrust and roll/pitch before yaw; ``thrust`` - only
    0 <= U1 <= ``max_thrust_to_weight`` m g, torques unbounded, and rotor speeds unbounded and
    reversible (only the ideal actuator can fly that). ``thrust`` with a thrust-to-weight of 2
    is the reading that reproduces the paper's step tables (docs/paper-reproduction.md).
    """

    inner_rate_hz: float = field(default=500.0, metadata=limits(gt=0))
    outer_rate_hz: float = field(default=100.0, metadata=limits(gt=0))
    tilt_limit_deg: float = field(default=35.0, metadata=limits(gt=0, lt=90))
    attitude_input: str = field(default="torque", metadata=limits(choices=("torque", "force_times_arm")))
    saturation: str = field(default="airframe", metadata=limits(choices=("airframe", "thrust")))
    max_thrust_to_weight: float = field(default=2.0, metadata=limits(gt=1))


@dataclass(frozen=True, kw_only=True)
class _Gains:
    """What every gain file has besides its inner loops: position gains, name and options."""

    x: PdLoop
    y: PdLoop
    controller: str
    source: str = ""
    options: Options = Options()


@dataclass(frozen=True, kw_only=True)
class PdGains(_Gains):
    """Gains of the PD autopilot: PD inner loops, PD position loop."""

    roll: PdLoop
    pitch: PdLoop
    yaw: PdLoop
    altitude: PdLoop
    controller: str = "pd"


@dataclass(frozen=True, kw_only=True)
class SmcGains(_Gains):
    """Gains of the sliding-mode autopilot: SMC inner loops, PD position loop."""

    roll: SmcLoop
    pitch: SmcLoop
    yaw: SmcLoop
    altitude: SmcLoop
    controller: str = "smc"


@dataclass(frozen=True, kw_only=True)
class BscGains(_Gains):
    """Gains of the backstepping autopilot: BSC inner loops, PD position loop."""

    roll: BscLoop
    pitch: BscLoop
    yaw: BscLoop
    altitude: BscLoop
    controller: str = "bsc"


Gains = Union[PdGains, SmcGains, BscGains]
GAIN_CLASSES = {"pd": PdGains, "smc": SmcGains, "bsc": BscGains}
INNER_LOOPS = ("altitude", "roll", "pitch", "yaw")

# Packed gain vector read by the compiled laws: two gains per loop in the order of INNER_LOOPS
# then x, y; then the SMC boundary widths of the inner loops (same order).
(G_ALT, G_ROLL, G_PITCH, G_YAW, G_X, G_Y) = (0, 2, 4, 6, 8, 10)
G_BOUNDARY = 12
G_COUNT = 16


def preset_names() -> list[str]:
    """Names of the built-in gain presets."""
    return builtin_names(PRESET_DIR)


def gains_from_mapping(data: dict, source: str) -> Gains:
    """Validate a gain mapping (as read from YAML) and build the controller's gain dataclass."""
    kind = data.get("controller")
    if not isinstance(kind, str) or kind not in GAIN_CLASSES:
        raise ConfigError(f"{source}: key 'controller' must be one of {', '.join(CONTROLLERS)}; "
                          f"got {kind!r}")
    return build(GAIN_CLASSES[kind], data, source=source)


def load_gains(name_or_path: str | Path) -> Gains:
    """Load a preset by name (``pd-ga``, ``smc-pso``, ...) or a gain file by path."""
    path = resolve(name_or_path, PRESET_DIR, "gain preset", "presets")
    return gains_from_mapping(read_yaml(path), str(path))


def pack_gains(gains: Gains) -> np.ndarray:
    """Flatten gains into the vector of the compiled laws (layout ``G_*``)."""
    out = np.zeros(G_COUNT)
    for i, name in enumerate(INNER_LOOPS + ("x", "y")):
        loop = getattr(gains, name)
        values = list(vars(loop).values())
        out[2 * i], out[2 * i + 1] = values[0], values[1]
        if isinstance(loop, SmcLoop):
            out[G_BOUNDARY + i] = loop.boundary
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
    import dataclasses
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
