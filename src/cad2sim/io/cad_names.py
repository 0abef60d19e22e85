"""Model names from CAD labels: what the drafts and the CAD readers call links and joints."""

from __future__ import annotations

import re


def identifier(text: str) -> str:
    """A CAD label as a name the spec accepts (letters, digits, _)."""
    return re.sub(r"[^A-Za-z0-9_]", "_", text).strip("_") or "part"


def unique(names: list[str]) -> list[str]:
    """Names made unique by numbering the repeats."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        if name in seen:
            seen[name] += 1
            name = f"{name}_{seen[name]}"
        else:
            seen[name] = 0
        out.append(name)
    return out
