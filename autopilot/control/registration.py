"""What a law module registers: its controller record and the gain fields of its loop class.

A law module (``pd``, ``smc``, ``bsc``) defines a frozen loop-gains dataclass, a law kernel
with the signature ``(meas, e, de, acc_ref, g, model, out)`` and one ``Controller`` record;
``controllers.REGISTRY`` lists the records. Everything else (controller names and integer
kinds, gain files, packed gains, parameter names, default presets) is derived from them.

A loop class has two tuned gains (the first two fields; the tuner searches them, the packed
vector holds them at ``2 i, 2 i + 1``) and at most one extra setting (packed at ``G_EXTRA + i``;
SMC's boundary-layer width). A field's parameter tag is its name upper-cased unless its
metadata says otherwise (``gain(tag="BND")``).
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
MAX_EXTRA = 1
_NAME = re.compile(r"[a-z][a-z0-9]*\Z")


def gain(*, tag: str | None = None, default: float | None = None) -> Any:
    """A non-negative gain field, optionally with its parameter tag and a default.

    ``tag`` (e.g. ``"BND"``) replaces the upper-cased field name in parameter names.
    """
    metadata = dict(GAIN) if tag is None else {**GAIN, "tag": tag}
    if default is None:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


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
    """Raise ValueError unless ``loop`` is a frozen dataclass of two gains and at most one extra."""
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


@dataclass(frozen=True)
class Controller:
    """One registered inner-loop controller.

    ``name``: lower-case identifier used in gain files (``controller: smc``), on the command
    line and (upper-cased) as the parameter prefix (``SMC_ROLL_K1``). ``title``: a readable name.
    ``loop``: the loop-gains dataclass of its altitude, roll, pitch and yaw loops. ``law``: the
    compiled law ``(meas, e, de, acc_ref, g, model, out)``. ``default_preset``: the gain preset
    it flies when none is given (and its parameter bank while another controller runs).
    """

    name: str
    title: str
    loop: type
    law: Callable[..., None]
    default_preset: str

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise ValueError(f"controller name must be a lower-case identifier, got {self.name!r}")
        check_loop_class(self.loop)

    @property
    def prefix(self) -> str:
        """The prefix of its parameter names (``PD``, ``SMC``, ...)."""
        return self.name.upper()
