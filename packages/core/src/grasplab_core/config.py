"""One style for every configuration: frozen dataclasses validated when they are made, and preset registries.

Run configurations (``datagen objects/grasps/label/scenes/render``), model architectures and their
presets (Contact-GraspNet, Collision-GraspNet, GraspNet) and algorithm constants are all
``@dataclass(frozen=True)`` subclasses of :class:`Config`: every field is checked against its
annotation and its bounds in ``__post_init__`` (JSON lists become tuples, ints become floats where
a float is declared, nested configs are built from their dicts), a class adds cross-field rules in
:meth:`Config.check`, and :meth:`Config.from_dict` refuses unknown keys, naming the closest known
one. Errors are :class:`ConfigError` (one line; a usage error on the command line).

Bounds and documentation go in :func:`option`::

    @dataclass(frozen=True, kw_only=True)
    class ScenesConfig(Config):
        scenes: int = option(10000, ge=1, doc="number of scenes")

Presets live in a :class:`Presets` registry: ``PRESETS["cpu-smal"]`` raises ``unknown
Contact-GraspNet preset 'cpu-smal'; did you mean 'cpu-small'? (presets: thesis, cpu-small, cpu)``.
No dependency beyond the standard library (core stays slim).
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import types
import typing
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal, TypeVar, Union

from grasplab_core.errors import OptionError

C = TypeVar("C", bound="Config")


class ConfigError(OptionError, ValueError):
    """A configuration value is unusable: wrong type, out of bounds, an unknown key or preset (also a
    ``ValueError``, as a bad value is)."""


class UnknownPreset(ConfigError, KeyError):
    """A preset name no registry holds (also a ``KeyError``, as a mapping's missing key is)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


def did_you_mean(name: str, known: Any) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``known`` to ``name`` (difflib), or ``""``."""
    close = difflib.get_close_matches(str(name), [str(k) for k in known], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def option(default: Any = dataclasses.MISSING, *, default_factory: Any = dataclasses.MISSING, ge: float | None = None,
           gt: float | None = None, le: float | None = None, lt: float | None = None, doc: str = "",
           compare: bool = True) -> Any:
    """A dataclass field with bounds (checked on numbers, and on every number of a tuple) and its meaning."""
    meta = {k: v for k, v in {"ge": ge, "gt": gt, "le": le, "lt": lt}.items() if v is not None}
    return dataclasses.field(default=default, default_factory=default_factory, compare=compare,
                             metadata={"bounds": meta, "doc": doc})


_BOUNDS = {"ge": (lambda v, b: v >= b, ">="), "gt": (lambda v, b: v > b, ">"),
           "le": (lambda v, b: v <= b, "<="), "lt": (lambda v, b: v < b, "<")}


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """``value`` as type ``tp`` (lists -> tuples, int -> float, dicts -> nested configs), or ConfigError."""
    if tp is Any or tp is object:
        return value
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for a in (a for a in args if a is not type(None)):
            try:
                return _coerce(value, a, where)
            except ConfigError as e:
                errors.append(str(e))
        raise ConfigError(errors[0] if len(errors) == 1 else f"{where}: {value!r} is none of {_type_name(tp)}")
    if origin is Literal:
        if value in args:
            return value
        raise ConfigError(f"{where}: {value!r} is not one of {', '.join(map(repr, args))}{did_you_mean(value, args)}")
    if origin is tuple or tp is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a sequence, got {value!r}")
        if not args:
            return _deep_tuple(value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)} ({list(value)!r})")
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin is dict or tp is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a mapping, got {value!r}")
        kt, vt = args if args else (Any, Any)
        return {_coerce(k, kt, where): _coerce(v, vt, f"{where}[{k!r}]") for k, v in value.items()}
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if isinstance(value, Mapping):
            return tp.from_dict(value, where) if issubclass(tp, Config) else tp(**value)
        raise ConfigError(f"{where}: expected a {tp.__name__} or its dict, got {value!r}")
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(f"{where}: expected true or false, got {value!r}")
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise ConfigError(f"{where}: expected an integer, got {value!r}")
    if tp is float:
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
        raise ConfigError(f"{where}: expected a number, got {value!r}")
    if tp is str:
        if isinstance(value, str):
            return value
        raise ConfigError(f"{where}: expected a string, got {value!r}")
    if isinstance(tp, type):
        if isinstance(value, tp):
            return value
        raise ConfigError(f"{where}: expected {tp.__name__}, got {value!r}")
    return value


def _deep_tuple(x: Any) -> Any:
    return tuple(_deep_tuple(y) for y in x) if isinstance(x, list | tuple) else x


def _numbers(x: Any) -> Iterator[float]:
    if isinstance(x, bool):
        return
    if isinstance(x, int | float):
        yield x
    elif isinstance(x, tuple):
        for y in x:
            yield from _numbers(y)


def _plain(x: Any) -> Any:
    """JSON form: tuples -> lists, nested configs -> dicts."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, list | tuple):
        return [_plain(y) for y in x]
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, Path):
        return str(x)
    return x


@dataclasses.dataclass(frozen=True)
class Config:
    """Base of every configuration: validated on construction (and on :meth:`replace`), JSON round-trip."""

    _hints: ClassVar[dict[type, dict[str, Any]]] = {}

    @classmethod
    def _types(cls) -> dict[str, Any]:
        if cls not in Config._hints:
            Config._hints[cls] = typing.get_type_hints(cls)
        return Config._hints[cls]

    def __post_init__(self) -> None:
        hints = self._types()
        name = type(self).__name__
        for f in dataclasses.fields(self):
            where = f"{name}.{f.name}"
            value = _coerce(getattr(self, f.name), hints.get(f.name, Any), where)
            for key, bound in (f.metadata.get("bounds") or {}).items():
                ok, sign = _BOUNDS[key]
                for v in _numbers(value):
                    if not ok(v, bound):
                        raise ConfigError(f"{where}: {value!r} must be {sign} {bound}")
            object.__setattr__(self, f.name, value)
        self.check()

    def check(self) -> None:
        """Rules across fields (raise :class:`ConfigError`); none by default."""

    @classmethod
    def from_dict(cls: type[C], d: Mapping[str, Any], where: str = "") -> C:
        """A config from its dict (e.g. a saved ``config.json``): unknown keys refused, naming the closest.

        Raises:
            ConfigError: an unknown or missing key, or a value :meth:`__post_init__` refuses.
        """
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where or cls.__name__}: expected a mapping of {cls.__name__} fields, got {d!r}")
        names = [f.name for f in dataclasses.fields(cls) if f.init]
        unknown = [k for k in d if k not in names]
        if unknown:
            raise ConfigError(f"{where or cls.__name__}: unknown key {unknown[0]!r}{did_you_mean(unknown[0], names)} "
                              f"(keys: {', '.join(names)})")
        missing = [f.name for f in dataclasses.fields(cls) if f.init and f.name not in d
                   and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
        if missing:
            raise ConfigError(f"{where or cls.__name__}: missing {', '.join(missing)}")
        return cls(**dict(d))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (lists for tuples, dicts for nested configs): :meth:`from_dict` reads it back."""
        return _plain(self)

    def replace(self: C, **changes: Any) -> C:
        """A copy with ``changes`` (validated again)."""
        return dataclasses.replace(self, **changes)

    def digest(self) -> str:
        """Short hash of the configuration (what a resumed run must match)."""
        blob = json.dumps(self.to_dict(), separators=(",", ":"), ensure_ascii=False)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def save(self, path: str | Path) -> Path:
        """Write as JSON (atomically)."""
        from grasplab_core.files import atomic_write_text

        return atomic_write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")


V = TypeVar("V")


class Presets(Mapping[str, V]):
    """Named configurations of one thing (a model's presets, the camera presets), in definition order.

    Args:
        what: what they configure, named in the error (``"Contact-GraspNet"``).
        items: name -> configuration.

    Raises (on lookup):
        UnknownPreset: an unknown name, with the closest known one and the list.
    """

    def __init__(self, what: str, items: Mapping[str, V] | None = None) -> None:
        self.what = what
        self._items: dict[str, V] = dict(items or {})

    def add(self, name: str, value: V) -> V:
        """Register ``value`` as ``name`` (a name is defined once)."""
        if name in self._items:
            raise ValueError(f"{self.what} preset {name!r} is defined twice")
        self._items[name] = value
        return value

    def did_you_mean(self, name: str) -> str:
        """``"; did you mean 'x'?"`` for the closest preset name, or ``""``."""
        return did_you_mean(name, self._items)

    def __getitem__(self, name: str) -> V:
        try:
            return self._items[name]
        except KeyError:
            raise UnknownPreset(f"unknown {self.what} preset {name!r}{did_you_mean(name, self._items)} "
                                f"(presets: {', '.join(self._items)})") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return f"Presets({self.what!r}, {list(self._items)})"
