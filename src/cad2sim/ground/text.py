"""Text from strangers' files made safe to show: control characters escaped, values bounded.

Names and values from model folders reach terminals and messages; an escape sequence in a link
label could clear the screen, retitle the window or fake an "ok" line, and a YAML alias bomb
repr()s to gigabytes.  Every user-supplied string shown goes through :func:`inert`; every value
quoted in a message through :func:`shown`.
"""

from __future__ import annotations

import reprlib

MAX_SHOWN = 80  # characters of a value quoted in a message

_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxlist = _REPR.maxtuple = _REPR.maxset = _REPR.maxdict = 6
_REPR.maxstring = _REPR.maxother = MAX_SHOWN


def inert(text: str, keep_newlines: bool = False) -> str:
    """``text`` with every control character (escape, bell, carriage return, ...) written as
    its escape (``\\x1b``), so that a terminal shows it instead of obeying it."""
    return "".join(
        c if c.isprintable() or (keep_newlines and c == "\n") else repr(c)[1:-1] for c in text
    )


def shown(value: object) -> str:
    """A value as quoted in a message: its repr, bounded in work and length, inert."""
    text = inert(_REPR.repr(value))
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 3] + "..."


def shown_name(name: str, limit: int = MAX_SHOWN) -> str:
    """A name from a file as shown in a message: unquoted, inert, at most ``limit`` long."""
    text = inert(name)
    return text if len(text) <= limit else text[: limit - 3] + "..."
