"""Turn a pydantic ``ValidationError`` into one user-facing line with a field path."""

from __future__ import annotations

import difflib
import math
import types
import typing
from typing import Any

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

__all__ = ["field_path", "show", "validation_message"]


def field_path(loc: tuple[int | str, ...] | list[int | str]) -> str:
    """Format a location as ``robots[1].speed.min``; the empty location is ``scenario``.

    Examples
    --------
    >>> field_path(("robots", 1, "speed", "min"))
    'robots[1].speed.min'
    >>> field_path(())
    'scenario'
    >>> field_path(("points", "my key"))
    "points['my key']"
    """
    out = ""
    for item in loc:
        if isinstance(item, int):
            out += f"[{item}]"
        elif not _plain_key(str(item)):
            out += f"[{str(item)!r}]"
        else:
            out += f".{item}" if out else str(item)
    return out or "scenario"


def _plain_key(key: str) -> bool:
    # Keys that could not be confused with path syntax are shown bare; others quoted.
    return key.replace("_", "a").replace("-", "a").isalnum() and key.isascii()


def show(value: Any, *, limit: int = 60) -> str:
    """Show an input value the way a file writer would recognise it.

    Examples
    --------
    >>> show(-0.5), show(float("nan")), show(True), show(None), show("abc")
    ('-0.5', 'nan', 'true', 'null', "'abc'")
    """
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        text = repr(value)
    elif isinstance(value, dict):
        keys = ", ".join(str(k) if _plain_key(str(k)) else repr(str(k)) for k in value)
        text = f"a mapping with keys {{{keys}}}" if value else "an empty mapping"
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _strip_tags(loc: tuple[int | str, ...]) -> tuple[int | str, ...]:
    # Union members are tagged "<scalar>", "<list>", "<mapping>" in the schema; they are
    # pydantic's bookkeeping, not keys the user wrote.
    return tuple(x for x in loc if not (isinstance(x, str) and x.startswith("<")))


def _members(tp: Any) -> list[Any]:
    """Flatten Annotated / Union wrappers into the concrete member types."""
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return _members(typing.get_args(tp)[0])
    if origin is typing.Union or origin is types.UnionType:
        out: list[Any] = []
        for arg in typing.get_args(tp):
            out.extend(_members(arg))
        return out
    return [tp]


def _model_in(tp: Any) -> type[BaseModel] | None:
    for m in _members(tp):
        if isinstance(m, type) and issubclass(m, BaseModel):
            return m
    return None


def _item_type(tp: Any, index: int) -> Any:
    for m in _members(tp):
        origin = typing.get_origin(m)
        if origin is list:
            return typing.get_args(m)[0]
        if origin is tuple:
            args = typing.get_args(m)
            return args[min(index, len(args) - 1)]
    return None


def _field(model: type[BaseModel], key: str) -> tuple[str, FieldInfo] | None:
    for name, info in model.model_fields.items():
        if (info.alias or name) == key:
            return name, info
    return None


def _keys(model: type[BaseModel]) -> list[str]:
    return [info.alias or name for name, info in model.model_fields.items()]


def _unit_in(tp: Any, info: FieldInfo | None) -> str:
    extras: list[Any] = []
    if info is not None:
        extras.append(info.json_schema_extra)
    stack = [tp]
    while stack:
        t = stack.pop()
        if typing.get_origin(t) is typing.Annotated:
            args = typing.get_args(t)
            extras.extend(getattr(a, "json_schema_extra", None) for a in args[1:])
            stack.append(args[0])
        elif typing.get_origin(t) in (typing.Union, types.UnionType):
            stack.extend(typing.get_args(t))
    for extra in extras:
        if isinstance(extra, dict) and "unit" in extra:
            return f" {extra['unit']}"
    return ""


def _resolve(root: type[BaseModel], loc: tuple[int | str, ...]) -> tuple[Any, FieldInfo | None]:
    """Follow ``loc`` through the schema; return the type found there and its field info."""
    tp: Any = root
    info: FieldInfo | None = None
    for item in loc:
        if tp is None:
            return None, None
        if isinstance(item, int):
            tp, info = _item_type(tp, item), None
            continue
        model = _model_in(tp)
        found = _field(model, item) if model is not None else None
        if found is None:
            return None, None
        tp, info = found[1].annotation, found[1]
        # The metadata of Annotated[...] fields lives on FieldInfo, not the annotation.
        if found[1].metadata:
            tp = typing.Annotated[(tp, *found[1].metadata)]
    return tp, info


def _tuple_shape(tp: Any) -> str | None:
    for m in _members(tp):
        if typing.get_origin(m) is tuple:
            n = len(typing.get_args(m))
            return {2: "a pair [x, y]", 4: "[xmin, ymin, xmax, ymax]"}.get(n, f"a list of {n}")
    return None


def validation_message(error: ValidationError, root: type[BaseModel]) -> str:
    """One line for the first error in ``error``: ``field.path: expected (got value)``."""
    errors = error.errors(include_url=False)
    # A misspelt key also shows up as a missing required key; the unknown key explains both,
    # so it is reported first.
    unknown = [e for e in errors if e["type"] == "extra_forbidden"]
    first = (unknown or errors)[0]
    loc = _strip_tags(tuple(first["loc"]))
    kind = first["type"]
    ctx = first.get("ctx", {}) or {}
    value = first.get("input")
    got = f" (got {show(value)})"

    if kind == "extra_forbidden":
        parent, key = loc[:-1], str(loc[-1])
        tp, _ = _resolve(root, parent)
        model = _model_in(tp) if tp is not None else None
        allowed = _keys(model) if model is not None else []
        close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
        if close:
            hint = f"did you mean '{close[0]}'?"
        else:
            hint = "expected one of " + ", ".join(allowed) if allowed else "not allowed here"
        return f"{field_path(loc)}: unknown key ({hint})"

    tp, info = _resolve(root, loc)
    unit = _unit_in(tp, info)
    where = field_path(loc)
    shape = _tuple_shape(tp)
    if kind == "missing" and loc and isinstance(loc[-1], int):
        parent_shape = _tuple_shape(_resolve(root, loc[:-1])[0])
        if parent_shape is not None:
            return f"{field_path(loc[:-1])}: must be {parent_shape}{got}"
    if kind == "missing":
        return f"{where}: required key is missing"
    if kind == "value_error":
        return f"{where}: {ctx.get('error', first['msg'])}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op, bound = {
            "greater_than": (">", ctx.get("gt")),
            "greater_than_equal": (">=", ctx.get("ge")),
            "less_than": ("<", ctx.get("lt")),
            "less_than_equal": ("<=", ctx.get("le")),
        }[kind]
        shown = f"{bound:g}" if isinstance(bound, float) else show(bound)
        return f"{where}: must be {op} {shown}{unit}{got}"
    if kind == "finite_number":
        return f"{where}: must be a finite number{got}"
    if kind in ("float_type", "float_parsing"):
        return f"{where}: must be a number{got}"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return f"{where}: must be an integer{got}"
    if kind in ("string_type", "string_too_short"):
        extra = "a non-empty string" if kind == "string_too_short" else "a string"
        return f"{where}: must be {extra}{got}"
    if shape is not None and kind in ("tuple_type", "too_short", "too_long"):
        return f"{where}: must be {shape}{got}"
    if kind in ("list_type", "tuple_type"):
        return f"{where}: must be a list{got}"
    if kind == "too_short":
        return (
            f"{where}: must have at least {ctx.get('min_length')} items "
            f"(got {ctx.get('actual_length')})"
        )
    if kind == "too_long":
        return (
            f"{where}: must have at most {ctx.get('max_length')} items "
            f"(got {ctx.get('actual_length')})"
        )
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        model = _model_in(tp) if tp is not None else None
        keys = f" with keys {', '.join(_keys(model))}" if model is not None else ""
        return f"{where}: must be a mapping{keys}{got}"
    if kind == "union_tag_invalid":
        names = {
            "<scalar>": "a number",
            "<list>": "a list of numbers, one per point",
            "<mapping>": "a mapping {base, bumps}",
        }
        tags = [t.strip(" '") for t in str(ctx.get("expected_tags", "")).split(",")]
        options = [names.get(t, t) for t in tags if t]
        return f"{where}: must be {' or '.join(options)}{got}"
    if kind == "literal_error":
        return f"{where}: must be one of {ctx.get('expected')}{got}"
    return f"{where}: {first['msg']}{got}"
