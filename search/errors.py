"""Errors raised on bad input; command-line modules turn them into one line and exit code 2."""


class InputError(ValueError):
    """Malformed or inconsistent input. ``field`` names the offending field (may be empty)."""

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}" if field else message)


def check_number(value, field: str, lo: float | None = None, allow_inf: bool = True, what: str = "") -> float:
    """``value`` as a float if it is a real number (not a bool, not a string; not NaN), at least
    ``lo``; else InputError naming ``field``."""
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(field, f"must be a number{what}, not {type(value).__name__} {value!r}")
    v = float(value)
    if v != v or (not allow_inf and v == float("inf")) or (lo is not None and not v >= lo):
        raise InputError(field, f"must be a number{what}, got {value!r}")
    return v


def check_int(value, field: str, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int if it is a whole number (a Python or NumPy integer, not a bool, not a
    float) in [lo, hi]; else InputError naming ``field``."""
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(field, f"must be a whole number, not {type(value).__name__} {value!r}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        span = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise InputError(field, f"must be {span}, got {v}")
    return v
