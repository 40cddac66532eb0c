"""Typed configuration: TOML tables parsed into frozen dataclasses.

A table is a frozen dataclass; each field's annotation is its type and
:func:`setting` declares its default and allowed values::

    @dataclass(frozen=True)
    class Gains:
        gamma: float = setting(10.0, gt=0.0)
        backend: str = setting("proxqp", choices=("proxqp", "daqp"))
        qp: QpGains = setting(default_factory=QpGains)   # [gains.qp]

    gains = parse(Gains, {"gamma": 12}, source="my.toml", table="gains")

Types: ``bool`` (only true/false), ``int`` (not floats, not bools),
``float`` (ints accepted, bools not; always finite), ``str``,
``tuple[T, T]``, ``tuple[T, ...]`` and ``list[T]`` (TOML arrays), nested
dataclasses (sub-tables), ``dict[str, Any]`` (a table kept as is, checked
by its consumer), ``T | None`` and, for Python-only fields, any class
(``isinstance``). Unknown keys and tables are rejected with the allowed
ones. Every error is an :class:`~wbc.exceptions.InvalidConfig` naming the
file, the table, the key, what was expected and what was given.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import inspect
import math
import numbers
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from .exceptions import InvalidConfig

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib  # type: ignore[no-redef]

__all__ = ["check_fields", "declared_default", "field_from_text",
           "load_toml", "parse", "setting", "tomllib"]

T = TypeVar("T")
_KEY = "wbc.schema"
_NONE = type(None)


@dataclasses.dataclass(frozen=True)
class _Rule:
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple[Any, ...] | None = None
    length: int | None = None
    check: tuple[Callable[[Any], bool], str] | None = None

    def bounds(self) -> str:
        parts = [f"{op} {v:g}" for op, v in (
            (">", self.gt), (">=", self.ge), ("<", self.lt), ("<=", self.le))
            if v is not None]
        return " and ".join(parts)

    def in_range(self, v: Any) -> bool:
        return ((self.gt is None or v > self.gt)
                and (self.ge is None or v >= self.ge)
                and (self.lt is None or v < self.lt)
                and (self.le is None or v <= self.le))


def setting(default: Any = dataclasses.MISSING, *,
            default_factory: Any = dataclasses.MISSING,
            gt: float | None = None, ge: float | None = None,
            lt: float | None = None, le: float | None = None,
            choices: tuple[Any, ...] | None = None,
            length: int | None = None,
            check: tuple[Callable[[Any], bool], str] | None = None,
            ) -> Any:
    """A dataclass field with its allowed values.

    Args:
        default: Default value (none: the key is required).
        default_factory: Default factory (e.g. a nested dataclass).
        gt: Numbers (and array items) must be > gt.
        ge: Numbers must be >= ge.
        lt: Numbers must be < lt.
        le: Numbers must be <= le.
        choices: Allowed values (e.g. strings).
        length: Exact length of an array.
        check: ``(predicate, description)``: a last check on the typed
            value, e.g. ``(lambda r: r[0] < r[1], "[min, max] with min
            < max")``.

    Returns:
        A :func:`dataclasses.field`.
    """
    rule = _Rule(gt, ge, lt, le, None if choices is None else tuple(
        choices), length, check)
    return dataclasses.field(  # type: ignore[call-overload]
        default=default, default_factory=default_factory,
        metadata={_KEY: rule})


def _rule(f: dataclasses.Field) -> _Rule:
    return f.metadata.get(_KEY, _Rule())


def _hints(cls: Any) -> dict[str, Any]:
    return _cached_hints(cls)


@functools.lru_cache(maxsize=None)
def _cached_hints(cls: Any) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _show(value: Any) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})"


def _prefix(source: str, table: str, key: str = "") -> str:
    parts = [p for p in (source, f"[{table}]" if table else "", key) if p]
    return " ".join(parts)


def _sub(table: str, key: str) -> str:
    return f"{table}.{key}" if table else key


def _error(error: type[InvalidConfig], source: str, table: str, key: str,
           text: str) -> InvalidConfig:
    return error(f"{_prefix(source, table, key)}: {text}", file=source,
                 table=table, key=key)


def _is_dataclass(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _is_table_type(tp: Any) -> bool:
    tp = _strip_optional(tp)
    return (_is_dataclass(tp) or tp is dict
            or typing.get_origin(tp) is dict)


def _strip_optional(tp: Any) -> Any:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not _NONE]
        if len(args) == 1:
            return args[0]
    return tp


def _expected(tp: Any, rule: _Rule, table: str) -> str:
    """What a value of type ``tp`` under ``rule`` must be, in words."""
    if rule.choices is not None:
        return "one of " + ", ".join(repr(c) for c in rule.choices)
    tp = _strip_optional(tp)  # None is for Python only: TOML has no null
    bounds = rule.bounds()
    if tp is bool:
        text = "true or false"
    elif tp is int:
        text = "an integer" + (f" {bounds}" if bounds else "")
    elif tp is float:
        text = "a finite number" + (f" {bounds}" if bounds else "")
    elif tp is str:
        text = "a string"
    elif typing.get_origin(tp) in (tuple, list):
        args = typing.get_args(tp)
        item = args[0] if args else Any
        n = rule.length
        if typing.get_origin(tp) is tuple and args and args[-1] is not \
                Ellipsis:
            n = len(args)
        words = {bool: "booleans", int: "integers", float: "finite numbers",
                 str: "strings"}.get(item, "values")
        if bounds and item in (int, float):
            words += f" {bounds}"
        text = f"a list of {n if n is not None else ''} {words}".replace(
            "  ", " ")
    elif _is_dataclass(tp):
        text = f"a table [{table}]"
    elif tp is dict or typing.get_origin(tp) is dict:
        text = "a table"
    elif isinstance(tp, type):
        text = f"a {tp.__name__}"
    else:
        text = str(tp)
    return text


def _convert(tp: Any, value: Any, rule: _Rule, ctx: tuple) -> Any:
    """Check ``value`` against ``tp`` and ``rule``; return it typed."""
    error, source, table, key = ctx
    sub = _sub(table, key)

    def fail() -> InvalidConfig:
        return _error(error, source, table, key,
                      f"expected {_expected(tp, rule, sub)}, got "
                      f"{_show(value)}")

    if value is None and _strip_optional(tp) is not tp:
        return None
    base: Any = _strip_optional(tp)
    origin = typing.get_origin(base)
    if base is Any:
        out = value
    elif base is bool:
        if not isinstance(value, bool):
            raise fail()
        out = value
    elif base is int:
        if isinstance(value, bool) or not isinstance(
                value, numbers.Integral) or not rule.in_range(value):
            raise fail()
        out = int(value)
    elif base is float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real) \
                or not math.isfinite(value) or not rule.in_range(value):
            raise fail()
        out = float(value)
    elif base is str:
        if not isinstance(value, str):
            raise fail()
        out = value
    elif origin in (tuple, list):
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(
                value, (list, tuple)):
            raise fail()
        args = typing.get_args(base)
        if origin is tuple and args and args[-1] is not Ellipsis:
            items = list(args)
        else:
            items = [args[0] if args else Any] * len(value)
        n = rule.length if rule.length is not None else len(items)
        if len(value) != n or len(items) != n:
            raise fail()
        item_rule = dataclasses.replace(rule, choices=None, length=None,
                                        check=None)
        try:
            typed = [_convert(t, v, item_rule, ctx)
                     for t, v in zip(items, value)]
        except InvalidConfig:
            raise fail() from None
        out = tuple(typed) if origin is tuple else typed
    elif _is_dataclass(base):
        if isinstance(value, base):
            out = value
        elif isinstance(value, Mapping):
            out = parse(base, value, source=source, table=sub, error=error)
        else:
            raise fail()
    elif base is dict or origin is dict:
        if not isinstance(value, Mapping):
            raise fail()
        out = dict(value)
    elif isinstance(base, type):
        if not isinstance(value, base):
            raise fail()
        out = value
    else:  # pragma: no cover - a declaration error, not a user's
        raise TypeError(f"wbc.schema: unsupported type {tp!r} for {sub}")
    if rule.choices is not None and out not in rule.choices:
        raise fail()
    if rule.check is not None and not rule.check[0](out):
        raise _error(error, source, table, key,
                     f"expected {rule.check[1]}, got {_show(value)}")
    return out


def _allowed(cls: type, table: str) -> list[str]:
    hints = _hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    keys = sorted(n for n in names if not _is_table_type(hints[n]))
    tables = sorted(f"[{_sub(table, n)}]" for n in names
                    if _is_table_type(hints[n]))
    return keys + tables


def _unknown(cls: type, key: str, value: Any, ctx: tuple) -> InvalidConfig:
    error, source, table, _ = ctx
    allowed = _allowed(cls, table)
    names = [a[1:-1].rsplit(".", 1)[-1] if a.startswith("[") else a
             for a in allowed]
    close = difflib.get_close_matches(key, names, n=1, cutoff=0.6)
    if isinstance(value, Mapping):
        what, where = "unknown table", _prefix(source, _sub(table, key))
        hint = f" (did you mean [{_sub(table, close[0])}]?)" if close else ""
    else:
        what, where = "unknown key", _prefix(source, table, key)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
    return error(f"{where}: {what}{hint}; allowed: "
                 f"{', '.join(allowed) if allowed else 'nothing'}",
                 file=source, table=table, key=key)


def parse(cls: type[T], values: Mapping[str, Any], *, source: str = "",
          table: str = "", base: T | None = None,
          error: type[InvalidConfig] = InvalidConfig) -> T:
    """Parse a TOML table into the dataclass ``cls``.

    Args:
        cls: A dataclass declared with :func:`setting` fields.
        values: The parsed TOML table (a mapping).
        source: File (or origin) named in error messages.
        table: Dotted table name, e.g. ``"controller.qp"``; empty
            for a file's top level.
        base: Instance whose values the table updates (nested tables
            merged key by key); None: start from the defaults.
        error: Exception class raised (a subclass of InvalidConfig).

    Returns:
        The typed instance.

    Raises:
        InvalidConfig: Unknown key or table (the message lists the
            allowed ones), missing key, wrong type or value out of range.
    """
    table_name = table
    ctx = (error, source, table_name, "")
    if not isinstance(values, Mapping):
        raise error(f"{_prefix(source, table_name) or cls.__name__}: "
                    f"expected a table, got {_show(values)}", file=source,
                    table=table_name)
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore
    for key, value in values.items():
        if key not in fields:
            raise _unknown(cls, key, value, ctx)
    out: dict[str, Any] = {}
    for name, f in fields.items():
        kctx = (error, source, table_name, name)
        if name in values:
            value = values[name]
            tp: Any = _strip_optional(hints[name])
            if base is not None and _is_dataclass(tp) and \
                    isinstance(value, Mapping):
                out[name] = parse(
                    tp, value, source=source,
                    table=_sub(table_name, name),
                    base=getattr(base, name), error=error)
            else:
                out[name] = _convert(hints[name], value, _rule(f), kctx)
        elif base is None and f.default is dataclasses.MISSING and \
                f.default_factory is dataclasses.MISSING:
            tp = hints[name]
            what = (f"missing table [{_sub(table_name, name)}]"
                    if _is_table_type(tp) else
                    f"missing key '{name}' (expected "
                    f"{_expected(tp, _rule(f), _sub(table_name, name))})")
            raise error(f"{_prefix(source, table_name) or cls.__name__}: "
                        f"{what}", file=source, table=table_name, key=name)
    if base is not None:
        return dataclasses.replace(base, **out)  # type: ignore
    return cls(**out)


def check_fields(obj: Any, *, source: str = "", table: str = "",
                 error: type[InvalidConfig] = InvalidConfig) -> None:
    """Check and normalise a dataclass instance's fields in place.

    For ``__post_init__``: the Python API gets the same checks (and
    messages) as a parsed table; ints given to float fields become floats,
    lists given to tuple fields become tuples (also on frozen classes).

    Args:
        obj: A dataclass instance declared with :func:`setting` fields.
        source: Origin named in error messages (default: the class name).
        table: Table name in error messages.
        error: Exception class raised.

    Raises:
        InvalidConfig: Wrong type or value out of range.
    """
    cls = type(obj)
    hints = _hints(cls)
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        typed = _convert(hints[f.name], value, _rule(f),
                         (error, source or cls.__name__, table, f.name))
        if typed is not value:
            object.__setattr__(obj, f.name, typed)


def field_from_text(cls: type, name: str, text: str) -> Any:
    """Convert a command-line string for field ``name`` of ``cls``.

    Args:
        cls: The dataclass.
        name: Field name.
        text: The string given, e.g. ``"0.001"``.

    Returns:
        The typed, checked value.

    Raises:
        InvalidConfig: Not of the field's type or out of its range (the
            message is the expectation, without location).
    """
    f = {f.name: f for f in dataclasses.fields(cls)}[name]
    tp = _strip_optional(_hints(cls)[name])
    rule = _rule(f)
    value: Any = text
    try:
        if tp is int:
            value = int(text)
        elif tp is float:
            value = float(text)
    except ValueError:
        pass
    try:
        return _convert(tp, value, rule, (InvalidConfig, "", "", ""))
    except InvalidConfig:
        raise InvalidConfig(
            f"expected {_expected(tp, rule, name)}, got {text!r}") from None


def declared_default(owner: Any, name: str) -> Any:
    """The default that a dataclass field or a function parameter declares.

    One source for a default written once (e.g. a command-line option's
    default read from the configuration it fills).

    Args:
        owner: A dataclass or a function.
        name: The field or parameter name.

    Returns:
        The declared default (a factory's product for a field declared
        with ``default_factory``).

    Raises:
        TypeError: ``owner`` has no such field or parameter, or it
            declares no default (a declaration error, not a user's).
    """
    if _is_dataclass(owner):
        fields = {f.name: f for f in dataclasses.fields(owner)}
        if name in fields:
            f = fields[name]
            if f.default is not dataclasses.MISSING:
                return f.default
            if f.default_factory is not dataclasses.MISSING:
                return f.default_factory()
        raise TypeError(f"wbc.schema: {owner.__name__} has no field "
                        f"{name!r} with a default")
    param = inspect.signature(owner).parameters.get(name)
    if param is None or param.default is inspect.Parameter.empty:
        raise TypeError(f"wbc.schema: {owner.__qualname__} has no "
                        f"parameter {name!r} with a default")
    return param.default


def load_toml(path: str | Path,
              error: type[InvalidConfig] = InvalidConfig) -> dict[str, Any]:
    """Read a TOML file.

    Raises:
        InvalidConfig: Missing or unreadable file, or invalid TOML (the
            message names the file and the position).
    """
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise error(f"{path}: no such file", file=str(path)) from None
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}",
                    file=str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}",
                    file=str(path)) from None
