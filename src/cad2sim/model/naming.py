"""The two-frame naming rules: joint frames ``F_i_j_k``, frames of interest ``F_k_<name>``,
joint keys ``i-j`` and variables ``q_i_j`` / ``q_i_j_k``."""

from __future__ import annotations

import re
from dataclasses import dataclass

JointKey = tuple[int, int]

MAX_NAME = 100  # characters of a name: every file an exporter writes for it fits a file system
# ASCII only: \d alone would take other scripts' digits (F_٣_x) as link numbers
_JOINT_FRAME = re.compile(r"F_([0-9]{1,6})_([0-9]{1,6})_([0-9]{1,6})", re.ASCII)
_INTEREST_FRAME = re.compile(rf"F_([0-9]{{1,6}})_([A-Za-z][A-Za-z0-9_]{{0,{MAX_NAME}}})", re.ASCII)
_JOINT_KEY = re.compile(r"\s*([0-9]{1,6})\s*-\s*([0-9]{1,6})\s*", re.ASCII)
IDENTIFIER = re.compile(rf"[A-Za-z0-9_]{{1,{MAX_NAME}}}", re.ASCII)
NAME_RULE = f"letters, digits and _ only (at most {MAX_NAME})"  # what IDENTIFIER accepts, said


@dataclass(frozen=True)
class JointFrameName:
    """``F_i_j_k``: the frame of joint J_ij fixed to link k (k is i or j)."""

    i: int
    j: int
    k: int


@dataclass(frozen=True)
class InterestFrameName:
    """``F_k_<label>``: a frame of interest fixed to link k."""

    link: int
    label: str


def parse_frame_name(name: str) -> JointFrameName | InterestFrameName | None:
    """Classify a frame name by the rules; ``None`` when it follows none of them."""
    if m := _JOINT_FRAME.fullmatch(name):
        return JointFrameName(int(m[1]), int(m[2]), int(m[3]))
    if m := _INTEREST_FRAME.fullmatch(name):
        return InterestFrameName(int(m[1]), m[2])
    return None


def joint_frame(key: JointKey, link: int) -> str:
    """Name of joint ``key``'s frame on ``link``: ``F_i_j_link``."""
    return f"F_{key[0]}_{key[1]}_{link}"


def parse_joint_key(value: object) -> JointKey | None:
    """``"2-3"`` (YAML) or ``(2, 3)`` (Python) as a tuple; ``None`` when it is neither."""
    if isinstance(value, str):
        m = _JOINT_KEY.fullmatch(value)
        return (int(m[1]), int(m[2])) if m else None
    if (
        isinstance(value, tuple | list)
        and len(value) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        return (value[0], value[1])
    return None


def joint_label(key: JointKey) -> str:
    """``(2, 3)`` as written in specs and messages: ``"2-3"``."""
    return f"{key[0]}-{key[1]}"


def variable_name(key: JointKey, k: int, count: int) -> str:
    """``q_i_j`` for a one-variable joint, ``q_i_j_k`` (k = 1..count) otherwise."""
    return f"q_{key[0]}_{key[1]}" if count == 1 else f"q_{key[0]}_{key[1]}_{k}"
