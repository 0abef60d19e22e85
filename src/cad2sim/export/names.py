"""Names every export format accepts: one deterministic map from the model's link and joint names.

The formats share one namespace in practice — pinocchio makes a frame of every URDF link and
joint, SDFormat names links, joints and frames in one model scope, OpenRAVE matches body names
without case — and each reserves some names: ``world`` is MuJoCo's and SDFormat's world body (and
the fixed world link of URDF tools), SDFormat reserves names that begin and end with ``__``, and an
OpenRAVE mimic equation is text in which a joint name inside a function name (``sin``, ``atan2``)
would be replaced.  Frame names (``F_...``) and the generated ``J_i_j`` are the model's own
identifiers and are kept; a link or user-named joint that is reserved or would clash with any name
the exporters write gets a suffix (``world`` -> ``world_link``), the same in every format.
"""

from __future__ import annotations

from dataclasses import dataclass

from cad2sim.model.model import Model
from cad2sim.model.naming import InterestFrameName, JointKey, parse_frame_name

RESERVED = frozenset({"world", "worldbody"})
# fparser's function names (OpenRAVE mimic equations)
FUNCTIONS = frozenset(
    {"abs", "acos", "acosh", "arg", "asin", "asinh", "atan", "atan2", "atanh", "cbrt", "ceil"}
    | {"conj", "cos", "cosh", "cot", "csc", "eval", "exp", "exp2", "floor", "hypot", "if", "imag"}
    | {"int", "log", "log10", "log2", "max", "min", "polar", "pow", "real", "sec", "sin", "sinh"}
    | {"sqrt", "tan", "tanh", "trunc"}
)
MAX_DERIVED = 3  # a joint becomes at most 3 one-axis joints (<name>_1.._3)


@dataclass(frozen=True)
class ExportNames:
    """The exported name of every link and joint, and what had to change."""

    link: dict[int, str]
    joint: dict[JointKey, str]
    renamed: dict[str, str]  # model name -> exported name, only the changed ones


def export_names(model: Model) -> ExportNames:
    """Map link and joint names to names that no format reserves and that never collide."""
    taken: set[str] = set()  # lower case: OpenRAVE ignores case

    def free(names: list[str]) -> bool:
        return not any(n.lower() in taken or _reserved(n) for n in names)

    for frame in model.frames:
        if isinstance(parse_frame_name(frame.name), InterestFrameName):
            taken.update({frame.name.lower(), f"{frame.name}_fixed".lower()})
    renamed: dict[str, str] = {}
    joints: dict[JointKey, str] = {}
    for joint in model.joints:  # generated J_i_j first: they are the model's identifiers
        name = _first_free(joint.name, "joint", _joint_names, free, is_joint=True)
        joints[joint.key] = name
        taken.update(n.lower() for n in _joint_names(name))
        if name != joint.name:
            renamed[joint.name] = name
    links: dict[int, str] = {}
    for link in model.links:
        name = _first_free(link.name, "link", _link_names, free)
        links[link.index] = name
        taken.update(n.lower() for n in _link_names(name))
        if name != link.name:
            renamed[link.name] = name
    return ExportNames(links, joints, renamed)


def _first_free(name, suffix, derived, free, is_joint: bool = False) -> str:
    for n in range(1, 1000):
        candidate = name if n == 1 else f"{name}_{suffix}" if n == 2 else f"{name}_{suffix}{n - 1}"
        inside_function = is_joint and any(candidate.lower() in f for f in FUNCTIONS)
        if free(derived(candidate)) and not inside_function:
            return candidate
    raise AssertionError(f"no free export name for {name}")  # 1000 clashes cannot happen


def _joint_names(name: str) -> list[str]:
    """The names an exporter may write for one joint: its one-axis pieces, a screw's slide, a
    cut joint's closing joint and constraints."""
    pieces = [f"{name}_{k}" for k in range(1, MAX_DERIVED + 1)]
    return [name, *pieces, f"{name}_slide", f"cut_{name}", f"{name}_weld"]


def _link_names(name: str) -> list[str]:
    """A link's body and the massless bodies of its multi-axis entering joint."""
    return [name, *(f"{name}__{k}" for k in range(1, MAX_DERIVED))]


def _reserved(name: str) -> bool:
    lower = name.lower()
    return lower in RESERVED or (lower.startswith("__") and lower.endswith("__"))
