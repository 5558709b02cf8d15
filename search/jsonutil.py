"""Small helpers to read JSON-like dicts with errors that name the field."""

from __future__ import annotations

import math

from search.errors import InputError

_MISSING = object()


def get(d: dict, key: str, typ, where: str = "", default=_MISSING):
    field = f"{where}.{key}" if where else key
    if not isinstance(d, dict):
        raise InputError(where or key, "expected an object")
    if key not in d:
        if default is _MISSING:
            raise InputError(field, "missing")
        return default
    v = d[key]
    if typ is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise InputError(field, f"expected a number, got {type(v).__name__}")
        if not math.isfinite(v):
            raise InputError(field, "not finite")
        return float(v)
    if typ is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise InputError(field, f"expected an integer, got {type(v).__name__}")
        return v
    if not isinstance(v, typ):
        raise InputError(field, f"expected {typ.__name__}, got {type(v).__name__}")
    return v


def point(p, field: str) -> tuple[float, float]:
    if not isinstance(p, (list, tuple)) or len(p) != 2:
        raise InputError(field, "expected [x, y]")
    out = []
    for v in p:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise InputError(field, "expected numbers")
        if not math.isfinite(v):
            raise InputError(field, "non-finite coordinate")
        out.append(float(v))
    return out[0], out[1]


def ring(r, field: str) -> tuple[tuple[float, float], ...]:
    if not isinstance(r, list) or len(r) < 3:
        raise InputError(field, "a ring needs at least 3 points")
    return tuple(point(p, f"{field}[{i}]") for i, p in enumerate(r))


def int_list(v, field: str, n: int | None = None, upper: int | None = None) -> list[int]:
    if not isinstance(v, list):
        raise InputError(field, "expected a list of integers")
    if n is not None and len(v) != n:
        raise InputError(field, f"expected {n} entries, got {len(v)}")
    for i, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, int):
            raise InputError(f"{field}[{i}]", "expected an integer")
        if x < 0 or (upper is not None and x >= upper):
            raise InputError(f"{field}[{i}]", f"index {x} out of range [0, {upper})")
    return list(v)
