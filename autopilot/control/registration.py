"""What a law module registers: its controller record and the gain fields of its loop class.

A law module (``pd``, ``smc``, ``bsc``) defines a frozen loop-gains dataclass, a law kernel
with the signature ``(meas, e, de, acc_ref, g, model, out)`` and one ``Controller`` record;
``controllers.REGISTRY`` lists the records. Everything else (controller names and integer
kinds, gain files, packed gains, parameter names, default presets) is derived from them.

A loop class has two tuned gains (the first two fields; the tuner searches them, the packed
vector holds them at ``2 i, 2 i + 1``) and at most one extra setting (packed at ``G_EXTRA + i``;
SMC's boundary-layer width). A field's parameter tag is its name upper-cased unless its
metadata says otherwise (``gain(tag="BND")``). A field's metadata also holds its SI unit per
loop (``GainUnit``) and a short text saying what it multiplies (``doc``): the parameter list
and its exported metadata (``autopilot.gcs.parameters``) are built from them.

``GAIN_MIN``..``GAIN_MAX`` is the paper's search box (Table 3: [0, 100] per gain): the
tuner's search range (``tuning.search.problem``) and the range a ground station may set a gain
parameter to. A gain file may hold more (loading asks only for >= 0); its parameter's maximum
then admits the file's value.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Callable, Mapping

from link.config import limits

# every gain is a non-negative number (the sign conventions live in the laws)
GAIN: Mapping[str, Any] = MappingProxyType(limits(ge=0))
# the paper's search box per gain (Table 3), the tuner's range and the parameters' bounds
GAIN_MIN = 0.0
GAIN_MAX = 100.0
MAX_EXTRA = 1
# the loops whose inputs U2, U3 the ``attitude_input`` option reads as torques or as forces
TILT_LOOPS = ("roll", "pitch")
_NAME = re.compile(r"[a-z][a-z0-9]*\Z")


@dataclass(frozen=True)
class GainUnit:
    """The SI unit of one gain field, per loop.

    ``unit``: in the roll, pitch and yaw loops (errors in rad) and in the position loops x, y
    (m); ``altitude``: in the altitude loop (error in m) when it differs; ``force_times_arm``:
    in the roll and pitch loops when the ``attitude_input`` option reads U2, U3 as rotor force
    differences (N) rather than torques (N m), when that changes it.
    """

    unit: str
    altitude: str | None = None
    force_times_arm: str | None = None

    def of(self, loop: str, attitude_input: str = "torque") -> str:
        """The unit in ``loop`` (``altitude``, ``roll``, ..., ``x``) under ``attitude_input``."""
        if loop == "altitude" and self.altitude is not None:
            return self.altitude
        if (loop in TILT_LOOPS and attitude_input == "force_times_arm"
                and self.force_times_arm is not None):
            return self.force_times_arm
        return self.unit


def gain(*, tag: str | None = None, default: float | None = None, unit: str = "",
         altitude_unit: str | None = None, force_times_arm_unit: str | None = None,
         doc: str = "") -> Any:
    """A non-negative gain field with its parameter tag, default, SI unit and meaning.

    ``tag`` (e.g. ``"BND"``) replaces the upper-cased field name in parameter names. ``unit``,
    ``altitude_unit`` and ``force_times_arm_unit`` are those of ``GainUnit``; ``doc`` says what
    the gain multiplies (it becomes part of the parameter's description).
    """
    metadata = {**GAIN, "unit": GainUnit(unit, altitude_unit, force_times_arm_unit), "doc": doc}
    if tag is not None:
        metadata["tag"] = tag
    if default is None:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def gain_unit(f: dataclasses.Field) -> GainUnit:
    """The unit record of gain field ``f`` (an empty unit when its metadata has none)."""
    return f.metadata.get("unit") or GainUnit("")


def gain_doc(f: dataclasses.Field) -> str:
    """What gain field ``f`` multiplies, from its metadata (its name when it says nothing)."""
    return f.metadata.get("doc") or f.name


def param_tag(f: dataclasses.Field) -> str:
    """The tag of a gain field in parameter names: its metadata ``tag``, else its upper-cased name."""
    return f.metadata.get("tag") or f.name.upper()


def tuned_fields(loop: type) -> tuple[dataclasses.Field, ...]:
    """The two tuned gains of a loop class (its first two fields)."""
    return dataclasses.fields(loop)[:2]


def extra_field(loop: type) -> dataclasses.Field | None:
    """The loop class's extra setting (its third field), or None."""
    extra = dataclasses.fields(loop)[2:]
    return extra[0] if extra else None


def check_loop_class(loop: type) -> None:
    """Raise ValueError unless ``loop`` is a frozen dataclass of two gains and at most one extra,
    every field with its own parameter tag and a unit."""
    if not (isinstance(loop, type) and dataclasses.is_dataclass(loop)
            and loop.__dataclass_params__.frozen):
        raise ValueError(f"a loop class must be a frozen dataclass, got {loop!r}")
    n = len(dataclasses.fields(loop))
    if not 2 <= n <= 2 + MAX_EXTRA:
        raise ValueError(f"{loop.__name__} must have two gains and at most {MAX_EXTRA} extra "
                         f"setting, got {n} fields")
    tags = [param_tag(f) for f in dataclasses.fields(loop)]
    if len(set(tags)) != len(tags):
        raise ValueError(f"{loop.__name__}: parameter tags must differ, got {tags}")
    # every gain parameter is exported with its unit (a ground station shows it next to the value)
    unitless = [f.name for f in dataclasses.fields(loop) if not gain_unit(f).unit]
    if unitless:
        raise ValueError(f"{loop.__name__}: gain fields need a unit (gain(unit=...)), "
                         f"missing on {', '.join(unitless)}")


@dataclass(frozen=True)
class Controller:
    """One registered inner-loop controller.

    ``name``: lower-case identifier used in gain files (``controller: smc``), on the command
    line and (upper-cased) as the parameter prefix (``SMC_ROLL_K1``). ``title``: a readable name.
    ``loop``: the loop-gains dataclass of its altitude, roll, pitch and yaw loops. ``law``: the
    compiled law ``(meas, e, de, acc_ref, g, model, out)``. ``default_preset``: the gain preset
    it flies when none is given (and its parameter bank while another controller runs): the
    paper's, for the ideal actuator. ``vehicle_preset``: the same for the ESC-driven ST-450 as
    built (the tuned physical-vehicle preset, docs/vehicle-report.md).
    """

    name: str
    title: str
    loop: type
    law: Callable[..., None]
    default_preset: str
    vehicle_preset: str

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise ValueError(f"controller name must be a lower-case identifier, got {self.name!r}")
        check_loop_class(self.loop)

    @property
    def prefix(self) -> str:
        """The prefix of its parameter names (``PD``, ``SMC``, ...)."""
        return self.name.upper()
