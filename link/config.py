"""Typed loading of YAML configuration files into frozen dataclasses.

Airframe, gain and scenario files share one loader so that every bad file gets the same kind of
message: the file, the dotted key, and what is accepted. A field declares its accepted range in
its metadata: ``field(metadata=limits(gt=0))``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, Mapping, TypeVar

import yaml

# libyaml's loader when pyyaml was built with it (10x faster: forked pairs read YAML at start)
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration file or mapping is malformed; the message names the file and the key."""


def limits(*, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, le: float | None = None,
           choices: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Field metadata declaring the accepted range (numbers) or choices (strings)."""
    return {"gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices}


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML file whose top level is a mapping."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read file ({exc.strerror})") from exc
    try:
        data = yaml.load(text, Loader=SAFE_LOADER)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping of keys to values")
    return data


def builtin_names(directory: Path) -> list[str]:
    """Names of the built-in YAML files of a directory (file stems, sorted)."""
    return sorted(p.stem for p in directory.glob("*.yaml"))


def resolve(name_or_path: str | Path, directory: Path, what: str, plural: str) -> Path:
    """The file of a built-in ``what`` called ``name_or_path`` in ``directory``, or the path itself.

    A name without a suffix that is not an existing file is looked up in ``directory``.
    """
    path = Path(name_or_path)
    if path.suffix or path.exists():
        return path
    builtin = directory / f"{name_or_path}.yaml"
    if not builtin.exists():
        raise ConfigError(f"unknown {what} {str(name_or_path)!r} "
                          f"({plural}: {', '.join(builtin_names(directory))}; or give a file path)")
    return builtin


def load(cls: type[T], path: str | Path) -> T:
    """Read ``path`` and build the dataclass ``cls`` from it, validating every key."""
    return build(cls, read_yaml(path), source=str(path))


def dump(obj: Any, path: str | Path, header: str = "") -> Path:
    """Write the dataclass ``obj`` as a YAML file that ``load`` reads back to an equal object.

    ``header`` becomes leading comment lines. Floats are written with ``repr``, so they read
    back bit for bit.
    """
    def plain(value: Any) -> Any:
        if isinstance(value, Mapping):
            return {k: plain(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [plain(v) for v in value]
        return value
    path = Path(path)
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    path.write_text(comment + yaml.safe_dump(plain(dataclasses.asdict(obj)), sort_keys=False))
    return path


def build(cls: type[T], data: Mapping[str, Any], *, source: str, prefix: str = "") -> T:
    """Build dataclass ``cls`` from a mapping: no unknown, missing or mistyped keys, values in range.

    Fields with a default may be omitted. ``source`` (a file name) and ``prefix`` (the dotted path
    of this mapping inside the file) only serve the error messages.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: key '{prefix.rstrip('.') or '<top>'}' must be a mapping")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields), key=str)  # YAML keys may be ints or bools too
    if unknown:
        raise ConfigError(f"{source}: unknown key '{prefix}{unknown[0]}' "
                          f"(accepted keys: {', '.join(sorted(fields))})")
    values = {}
    for name, f in fields.items():
        key = prefix + name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{source}: missing key '{key}'")
            continue
        values[name] = _convert(hints[name], data[name], source, key)
        _check_limits(f.metadata, values[name], source, key)
    try:
        return cls(**values)
    except ValueError as exc:  # cross-field checks in __post_init__
        raise ConfigError(f"{source}: {prefix.rstrip('.') or 'file'}: {exc}") from exc


def build_tagged(union: Any, data: Any, *, source: str, key: str = "") -> Any:
    """Build one of the dataclasses of ``union``, chosen by the ``kind`` key of ``data``."""
    return _convert_tagged(typing.get_args(union), data, source, key)


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(tp: Any, value: Any, source: str, key: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return build(tp, value, source=source, prefix=key + ".")
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(tp)
        if value is None and type(None) in options:
            return None
        if all(dataclasses.is_dataclass(o) for o in options):
            return _convert_tagged(options, value, source, key)
        (inner,) = [o for o in options if o is not type(None)]
        return _convert(inner, value, source, key)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{source}: key '{key}' must be a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, source, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{source}: key '{key}' must be a list of {len(args)} values, "
                              f"got {len(value)}")
        return tuple(_convert(a, v, source, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{source}: key '{key}' must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{source}: key '{key}' must be finite, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{source}: key '{key}' must be an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: key '{key}' must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{source}: key '{key}' must be a string, got {value!r}")
        return value
    raise TypeError(f"unsupported field type {_type_name(tp)} for key '{key}'")


def _convert_tagged(options: tuple, value: Any, source: str, key: str) -> Any:
    """A union of dataclasses, told apart by the default of their ``kind`` field."""
    tags = {o.__dataclass_fields__["kind"].default: o for o in options}
    kind = value.get("kind") if isinstance(value, Mapping) else None
    if not isinstance(kind, str) or kind not in tags:  # a list or mapping is not hashable
        where = f"{key}.kind" if key else "kind"
        raise ConfigError(f"{source}: key '{where}' must be one of {', '.join(tags)}; got {kind!r}")
    return build(tags[kind], value, source=source, prefix=key + "." if key else "")


def _check_limits(meta: Mapping[str, Any], value: Any, source: str, key: str) -> None:
    if not meta:
        return
    items = value if isinstance(value, tuple) else (value,)
    choices = meta.get("choices")
    bounds = [("gt", ">", lambda a, b: a > b), ("ge", ">=", lambda a, b: a >= b),
              ("lt", "<", lambda a, b: a < b), ("le", "<=", lambda a, b: a <= b)]
    # the whole accepted range, e.g. "> 0 and < 90", whichever bound is broken
    accepted = " and ".join(f"{sym} {meta[name]:g}" for name, sym, _ in bounds
                            if meta.get(name) is not None)
    for v in items:
        if v is None:  # an optional key left unset has no range
            continue
        if choices is not None and v not in choices:
            raise ConfigError(f"{source}: key '{key}' must be one of {', '.join(choices)}; got {v!r}")
        for name, sym, ok in bounds:
            bound = meta.get(name)
            if bound is not None and isinstance(v, (int, float)) and not ok(v, bound):
                raise ConfigError(f"{source}: key '{key}' must be {accepted}, got {v!r}")
