"""One exception base for the library; the CLI translates it once (moldgen.cli).

Every message names what was wrong, the value, and what would be accepted, so a user can fix the
input without reading a traceback.
"""

from __future__ import annotations


#: Longest value an error message echoes whole; longer ones are cut (a 5000-digit number, a
#: 300-character name, a megabyte of request body are named, not printed).
SHOWN_CHARS = 80


def shown(value: object, limit: int = SHOWN_CHARS) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters with its full length said.

    An int too long for ``repr`` (Python refuses more than 4300 digits) is described by its
    digit count instead of raising."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 4000:
        digits = int(value.bit_length() * 0.30103) + 1
        return f"<integer of about {digits} digits>"
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # e.g. a nested int past the digit limit
        text = f"<{type(value).__name__}>"
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


class MoldgenError(Exception):
    """Base of every error moldgen raises on purpose."""


class SpecError(MoldgenError, ValueError):
    """An invalid design parameter: names the parameter, the value and the allowed range."""

    def __init__(self, param: str, value: object, allowed: str, hint: str = ""):
        self.param = param
        self.value = value
        self.allowed = allowed
        self.hint = hint
        msg = f"{param} = {shown(value)} is invalid: allowed {allowed}"
        if hint:
            msg += f"; {hint}"
        super().__init__(msg)


class ProfileError(MoldgenError, ValueError):
    """A strain profile (name or CSV table) that cannot be used."""


class GeometryError(MoldgenError):
    """A CSG step or a part check failed: names the part and the check."""

    def __init__(self, part: str, check: str, detail: str = ""):
        self.part = part
        self.check = check
        msg = f"part '{part}' failed check '{check}'"
        if detail:
            msg += f": {detail}"
        super().__init__(msg)


class SlicerError(MoldgenError):
    """The slicer could not be run or its output does not prove the part printable."""
