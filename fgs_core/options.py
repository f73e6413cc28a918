"""Option domains: every numeric option says, where it is declared, which values mean something.

A config dataclass declares a numeric field with one of the helpers below instead of a bare
default::

    from fgs_core.options import finite, in_range, non_negative, positive

    @dataclass
    class MyScorerConfig:
        _target_: str = "my_plugin.scorer.MyScorer"
        voxel: float = positive(0.005)           # m: > 0
        clearance: float = non_negative(0.01)    # m: >= 0
        weight: float = in_range(1.0, 0.0, 10.0) # [0, 10]
        base_yaw: float = finite(0.0)            # rad: any finite number
        sizes: list[float] = positive(factory=lambda: [0.1, 0.2])  # each element > 0
        eye: list[float] = finite(factory=lambda: [1.0, 0.0, 0.5], length=3)  # x, y, z
        heights: list[float] = non_negative(factory=lambda: [0.1, 0.3], pair=True)  # [low, high]
        near: float = positive(0.05)
        far: float = positive(4.0)
        option_order: ClassVar[tuple[tuple[str, str], ...]] = (("near", "far"),)  # near < far

The domain sits in the field's metadata (``metadata={"domain": Domain(...)}``), so Hydra and
OmegaConf see an ordinary default. NaN and infinity are refused on every numeric field, with or
without a declared domain. A value of a list, tuple or dict field is checked element by element;
``None`` (an ``Optional`` field left unset) is always allowed. A list field may also declare
its ``length`` (a point: 3) or that it is a ``pair`` ([low, high], low <= high), and a dataclass
may declare, in its ``option_order`` class variable, options that must be below others
(``(("near_m", "far_m"),)``: near_m < far_m). ``check_values`` checks a
mapping of options against its dataclass and raises ``ConfigError`` naming the option and the
allowed range in one line; ``fgs_core.config.component_options`` runs it on every component's
options, and the CLI on the whole composed config before anything is built
(``fgs_core.app.commands.validated``). Nothing here imports more than the standard library and
``fgs_core.errors``.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import typing
from dataclasses import MISSING, dataclass
from typing import Any, Callable, Iterator, Mapping

from fgs_core.errors import ConfigError

__all__ = [
    "Domain",
    "at_least",
    "check_instance",
    "check_values",
    "domain_of",
    "finite",
    "in_range",
    "non_negative",
    "numeric_fields",
    "positive",
]

DOMAIN_KEY = "domain"


@dataclass(frozen=True)
class Domain:
    """The values a numeric option may take: finite, and within [lo, hi] (an open end when
    ``lo_open``/``hi_open``; None: unbounded on that side). ``what`` says what the value is,
    for the error message (``"candidates to forecast"``). For a list option, each element; and
    ``length`` elements, or with ``pair`` a [low, high] pair (low <= high)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    what: str = ""
    length: int | None = None  # a list's number of elements (a point: 3); None: any
    pair: bool = False  # a [low, high] list: two elements, low <= high

    def allows(self, value: float) -> bool:
        v = float(value)
        if not math.isfinite(v):
            return False
        if self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo):
            return False
        if self.hi is not None and (v >= self.hi if self.hi_open else v > self.hi):
            return False
        return True

    def describe(self) -> str:
        """``"a finite number"``, ``"greater than 0"``, ``"at least 0"``, ``"in [0, 1]"``."""
        lo, hi = self.lo, self.hi
        if lo is None and hi is None:
            return "a finite number"
        if hi is None:
            return f"greater than {_num(lo)}" if self.lo_open else f"at least {_num(lo)}"
        if lo is None:
            return f"less than {_num(hi)}" if self.hi_open else f"at most {_num(hi)}"
        return f"in {'(' if self.lo_open else '['}{_num(lo)}, {_num(hi)}{')' if self.hi_open else ']'}"


def _num(x: float | None) -> str:
    return str(int(x)) if x is not None and float(x).is_integer() else str(x)


def _field(domain: Domain, default: Any, factory: Callable[[], Any] | None) -> Any:
    metadata = {DOMAIN_KEY: domain}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=metadata)
    if default is MISSING:
        raise TypeError("give the option's default (or factory=...)")
    return dataclasses.field(default=default, metadata=metadata)


def finite(default: Any = MISSING, *, factory: Callable[[], Any] | None = None, what: str = "", length: int | None = None,
           pair: bool = False) -> Any:
    """A field whose value may be any finite number (an angle, a coordinate, a sentinel)."""
    return _field(Domain(what=what, length=length, pair=pair), default, factory)


def positive(default: Any = MISSING, *, factory: Callable[[], Any] | None = None, what: str = "", length: int | None = None,
             pair: bool = False) -> Any:
    """A field whose value must be greater than 0 (a size, a step, a duration to divide by)."""
    return _field(Domain(lo=0.0, lo_open=True, what=what, length=length, pair=pair), default, factory)


def non_negative(default: Any = MISSING, *, factory: Callable[[], Any] | None = None, what: str = "", length: int | None = None,
                 pair: bool = False) -> Any:
    """A field whose value must be at least 0 (a margin, a weight, a count that may be none)."""
    return _field(Domain(lo=0.0, what=what, length=length, pair=pair), default, factory)


def at_least(default: Any, lo: float, *, factory: Callable[[], Any] | None = None, what: str = "") -> Any:
    """A field whose value must be at least ``lo``."""
    return _field(Domain(lo=float(lo), what=what), default, factory)


def in_range(default: Any, lo: float | None, hi: float | None, *, lo_open: bool = False, hi_open: bool = False,
             factory: Callable[[], Any] | None = None, what: str = "", length: int | None = None, pair: bool = False) -> Any:
    """A field whose value must lie in [lo, hi] (an end open with ``lo_open``/``hi_open``)."""
    return _field(Domain(lo=None if lo is None else float(lo), hi=None if hi is None else float(hi),
                         lo_open=lo_open, hi_open=hi_open, what=what, length=length, pair=pair), default, factory)


def domain_of(f: dataclasses.Field) -> Domain | None:
    """The domain a field declares, or None."""
    d = f.metadata.get(DOMAIN_KEY) if f.metadata else None
    return d if isinstance(d, Domain) else None


# ----------------------------------------------------------------------------- types

def _hints(cls: type) -> dict[str, Any]:
    try:
        return typing.get_type_hints(cls, vars(sys.modules.get(cls.__module__, object())))
    except Exception:  # an annotation that does not resolve: leave those fields unchecked
        return {}


def _unwrap(tp: Any) -> tuple[str, Any]:
    """('scalar', int|float), ('seq', element type), ('map', value type), ('dataclass', cls)
    or ('other', tp); Optional[...] unwrapped."""
    origin = typing.get_origin(tp)
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if origin is typing.Union or (sys.version_info >= (3, 10) and origin is getattr(__import__("types"), "UnionType", None)):
        return _unwrap(args[0]) if len(args) == 1 else ("other", tp)
    if tp in (int, float):
        return "scalar", tp
    if dataclasses.is_dataclass(tp):
        return "dataclass", tp
    if origin in (list, tuple, typing.List, typing.Tuple, typing.Sequence) or origin is __import__("collections.abc").abc.Sequence:
        elems = [a for a in args if a is not Ellipsis]
        if elems and all(_unwrap(a)[0] == "scalar" for a in elems):
            return "seq", _unwrap(elems[0])[1]
        return "other", tp
    if origin in (dict, typing.Dict, typing.Mapping) or origin is __import__("collections.abc").abc.Mapping:
        if len(args) == 2 and _unwrap(args[1])[0] == "scalar":
            return "map", _unwrap(args[1])[1]
        return "other", tp
    return "other", tp


def numeric_fields(cls: type) -> Iterator[tuple[dataclasses.Field, str, type]]:
    """(field, shape, number type) of every numeric field of the dataclass ``cls``: a number,
    an optional number, or a list/tuple/dict of numbers (``_target_`` and bools excluded)."""
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        shape, t = _unwrap(hints.get(f.name, Any))
        if shape in ("scalar", "seq", "map"):
            yield f, shape, t


def nested_fields(cls: type) -> Iterator[tuple[dataclasses.Field, type]]:
    """(field, dataclass) of every field of ``cls`` that holds another config dataclass."""
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        shape, t = _unwrap(hints.get(f.name, Any))
        if shape == "dataclass":
            yield f, t


# ----------------------------------------------------------------------------- checks

def _bad(value: Any, number: type, domain: Domain) -> bool:
    if value is None:
        return False
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            value = float(value)
        except (TypeError, ValueError):
            return False  # not a number at all: the type check (OmegaConf) says so
    if number is int and isinstance(value, float) and math.isfinite(value) and not value.is_integer():
        return True
    return not domain.allows(value)


def _show(value: Any) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return repr(value) if isinstance(value, str) else str(value)


def _refusal(key: str, value: Any, number: type, domain: Domain) -> str:
    what = f"{domain.what} " if domain.what else ""
    integral = number is int and isinstance(value, float) and math.isfinite(value) and not value.is_integer()
    if domain.lo is None and domain.hi is None or integral:
        rule = "a finite integer" if number is int else "a finite number"
        rule += "" if domain.lo is None and domain.hi is None else f" {domain.describe()}"
    else:
        rule = domain.describe()
    return f"{key}={_show(value)}: {what}must be {rule}"


def check_values(cls: type, values: Mapping[str, Any] | None, prefix: str = "") -> None:
    """Raise ``ConfigError`` for the first value of ``values`` (options of the dataclass
    ``cls``, by name) outside its field's domain, in one line naming the option (``prefix``
    then the field's name: ``planner.collision_margin=-0.01: must be at least 0``). Fields
    without a declared domain must still be finite. Nested config dataclasses are checked with
    their own fields; names ``cls`` does not declare are left to the schema's own check."""
    if not dataclasses.is_dataclass(cls) or not isinstance(values, Mapping):
        return
    for f, shape, number in numeric_fields(cls):
        if f.name not in values:
            continue
        value, key = values[f.name], f"{prefix}{f.name}"
        domain = domain_of(f) or Domain()
        if shape == "scalar":
            if _bad(value, number, domain):
                raise ConfigError(_refusal(key, value, number, domain))
        elif shape == "seq" and isinstance(value, (list, tuple)):
            for i, v in enumerate(value):
                if _bad(v, number, domain):
                    raise ConfigError(_refusal(f"{key}[{i}]", v, number, domain))
            _check_shape(key, list(value), domain)
        elif shape == "map" and isinstance(value, Mapping):
            for k, v in value.items():
                if _bad(v, number, domain):
                    raise ConfigError(_refusal(f"{key}.{k}", v, number, domain))
    for below, above in getattr(cls, "option_order", ()):
        a, b = values.get(below), values.get(above)
        if _is_num(a) and _is_num(b) and not float(a) < float(b):
            raise ConfigError(f"{prefix}{below}={_show(a)} must be below {prefix}{above}={_show(b)}: set {prefix}{below} lower or {prefix}{above} higher")
    for f, sub in nested_fields(cls):
        if isinstance(values.get(f.name), Mapping):
            check_values(sub, values[f.name], f"{prefix}{f.name}.")


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_shape(key: str, value: list, domain: Domain) -> None:
    """A list option's declared ``length``, or its [low, high] order (``pair``)."""
    shown = "[" + ", ".join(_show(v) for v in value) + "]"
    if domain.length is not None and len(value) != domain.length:
        raise ConfigError(f"{key}={shown}: must be {domain.length} numbers, got {len(value)}")
    if domain.pair:
        if len(value) != 2:
            raise ConfigError(f"{key}={shown}: must be a [low, high] pair, got {len(value)} numbers")
        if _is_num(value[0]) and _is_num(value[1]) and float(value[0]) > float(value[1]):
            raise ConfigError(f"{key}={shown}: must be a [low, high] pair with low <= high")


def as_mapping(obj: Any) -> Mapping[str, Any]:
    """The fields of a dataclass instance by name (nested ones as mappings), not copied deeply."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = as_mapping(v) if dataclasses.is_dataclass(v) and not isinstance(v, type) else v
    return out


def check_instance(obj: Any, prefix: str = "") -> None:
    """``check_values`` on the fields of a config dataclass instance."""
    check_values(type(obj), as_mapping(obj), prefix)
