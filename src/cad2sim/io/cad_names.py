"""Model names from CAD labels: what the drafts and the CAD readers call links and joints.

One rule everywhere: a label becomes letters, digits and ``_``, at most :data:`LABEL_NAME`
characters (a longer one keeps its start and gets a hash of the whole label, so two long labels
that differ at the end stay apart), and repeats are numbered; the result always passes the
spec's name rule, numbers included.
"""

from __future__ import annotations

import hashlib
import re

from cad2sim.model.naming import MAX_NAME

LABEL_NAME = 60  # characters of a name made from a label, leaving room for "_12" and prefixes
_HASH = 8  # hex digits of the label's hash a shortened name ends with


def identifier(text: str) -> str:
    """A CAD label as a name the spec accepts (letters, digits, _; at most LABEL_NAME)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", text).strip("_") or "part"
    if len(name) <= LABEL_NAME:
        return name
    digest = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:_HASH]
    return f"{name[: LABEL_NAME - _HASH - 1].rstrip('_')}_{digest}"


def frame_suffix(text: str, prefix: str = "lcs") -> str:
    """A CAD label as the ``<name>`` of a frame of interest ``F_k_<name>``, which starts with a
    letter (``lcs_2`` for a label ``2``)."""
    name = identifier(text)
    return name if name[0].isalpha() else f"{prefix}_{name}"


def unique(names: list[str]) -> list[str]:
    """Names made unique by numbering the repeats (never past the spec's MAX_NAME)."""
    seen: dict[str, int] = {}
    taken = set(names)
    out = []
    for name in names:
        if name in seen:
            while True:
                seen[name] += 1
                candidate = f"{name[: MAX_NAME - len(str(seen[name])) - 1]}_{seen[name]}"
                if candidate not in taken:
                    break
            taken.add(candidate)
            name = candidate
        else:
            seen[name] = 0
        out.append(name)
    return out
