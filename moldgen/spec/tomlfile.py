"""Reading a TOML file someone else wrote: every way it can be bad is one SpecError line.

The design file (``--config``), the catalogue file and ``--material`` all read TOML through
:func:`read_toml`, so a missing or unreadable file, a directory, a file that is not UTF-8, a
syntax error, a duplicate key, a huge file or an integer longer than Python converts (4300
digits) each name the option, the file and what is wrong -- never a traceback. Standard library
only.
"""

from __future__ import annotations

import os
import re
from typing import Any

from moldgen.errors import SpecError

#: A design, catalogue or material file is a few hundred bytes; refuse to parse megabytes.
MAX_TOML_BYTES = 1 << 20

_LONG_INT = re.compile(rb"^[ \t]*(?:\"([^\"\n]{1,64})\"|([A-Za-z0-9_.-]{1,64}))[ \t]*=[ \t]*"
                       rb"([+-]?[0-9_]{1000,})", re.M)


def read_toml(path: str | os.PathLike, param: str) -> dict[str, Any]:
    """The parsed file; SpecError naming ``param`` (e.g. ``--config``) if it cannot be."""
    import tomllib

    where = str(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_TOML_BYTES + 1)
    except FileNotFoundError:
        raise SpecError(param, where, "an existing TOML file") from None
    except IsADirectoryError:
        raise SpecError(param, where, "a TOML file (this is a directory)") from None
    except OSError as exc:
        raise SpecError(param, where, "a readable TOML file", exc.strerror or str(exc)) from None
    if len(raw) > MAX_TOML_BYTES:
        raise SpecError(param, where, f"a TOML file of at most {MAX_TOML_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(param, where, "a UTF-8 TOML file",
                        f"byte {exc.start} is not UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(param, where, "valid TOML", _one_line(str(exc))) from None
    except ValueError as exc:  # an integer past Python's str->int digit limit
        m = _LONG_INT.search(raw)
        if m:
            key = (m.group(1) or m.group(2)).decode("utf-8", "replace")
            digits = len(m.group(3).lstrip(b"+-").replace(b"_", b""))
            raise LongValue(key, f"<integer of {digits} digits>", where) from None
        raise SpecError(param, where, "valid TOML", _one_line(str(exc))) from None


class LongValue(SpecError):
    """A TOML key whose integer has too many digits to read; :func:`moldgen.spec.designspec.load_toml`
    re-raises it naming the spec field's option and its range."""

    def __init__(self, key: str, value: str, where: str):
        self.key, self.where = key, where
        super().__init__(key, _Raw(value), "a number of at most 4300 digits", f"in {where}")


class _Raw(str):
    def __repr__(self) -> str:
        return str(self)


def _one_line(text: str) -> str:
    return " ".join(text.split())
