"""Errors raised on bad input; command-line modules turn them into one line and exit code 2."""


class InputError(ValueError):
    """Malformed or inconsistent input. ``field`` names the offending field (may be empty)."""

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}" if field else message)
