"""What a writer tells about its file besides writing it."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Notes:
    """``warnings``: things the user should know.  ``inexpressible``: what the format cannot
    reproduce of cad2sim's kinematics (a loop it cannot close, a relation it cannot state), so
    that verifying the file there is meaningless rather than failed."""

    warnings: list[str] = field(default_factory=list)
    inexpressible: list[str] = field(default_factory=list)
