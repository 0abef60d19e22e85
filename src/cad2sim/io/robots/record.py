"""The neutral robot record every robot-description reader returns (URDF, MJCF, SDFormat).

A record is the file's robot at its reference pose, in world coordinates and SI: links with
their pose, mass properties and shapes, joints with the frame their axis is given in, frames of
interest (sites, tool frames), joints that close loops, and what the file holds that a model
folder cannot (keyed as the draft's ``draft:`` section keys them).  Readers say what the file
means; :mod:`cad2sim.imports.robot` turns any record into a model folder by one rule.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from cad2sim.ground.transforms import Array

if TYPE_CHECKING:
    import trimesh

MeshMaker = Callable[[], "trimesh.Trimesh | None"]  # one shape, in world coordinates (m)


@dataclass
class RobotLink:
    """A rigid body.  ``pose`` is None for a link the source has no frame of (one of MuJoCo's
    massless links between the joints of one body)."""

    name: str
    pose: Array | None  # world pose at the reference configuration (m)
    mass: float = 0.0  # kg
    com: Array | None = None  # (3,) world, m
    inertia: Array | None = None  # (3, 3) about the COM in world axes, kg m^2
    shapes: list[MeshMaker] = field(default_factory=list)  # visual shapes, world coordinates
    collision_only: bool = False  # collision geometry and no visual one


@dataclass
class RobotJoint:
    """A joint between two links.  ``type`` is cad2sim's (revolute, prismatic, spherical,
    fixed); ``kind`` the source's own word for it (continuous, hinge, weld...).  An empty
    ``name`` is a joint the source does not name (a welded MJCF body)."""

    name: str
    kind: str
    type: str
    parent: str
    child: str
    frame: Array  # world pose at the reference configuration: the anchor, and the axes ...
    axis: Array | None = None  # ... the unit axis is given in; None: the frame as it is
    limits: tuple[float, float] | None = None  # rad or m; None: unlimited
    velocity: float | None = None
    effort: float | None = None
    mimic: tuple[str, float, float] | None = None  # (leader joint, multiplier, offset)


@dataclass
class RobotFrame:
    """A frame of interest fixed to ``link`` (an MJCF site, an SDFormat frame)."""

    name: str
    link: str
    pose: Array  # world


@dataclass
class RobotRecord:
    """A robot description, read.  ``joints`` form a tree from one root link; ``cuts`` close
    loops; ``actuated`` names the joints the file drives (a loop's inputs where they are as many
    as its mobility); ``decide`` holds what a model folder cannot, by ``draft:`` key."""

    format: str  # URDF, MJCF, SDFormat
    label: str  # the file's name, as messages show it
    name: str
    pose: str  # which configuration the record is at, in words
    links: dict[str, RobotLink]
    joints: list[RobotJoint]
    frames: list[RobotFrame] = field(default_factory=list)
    cuts: list[RobotJoint] = field(default_factory=list)
    actuated: frozenset[str] = frozenset()
    decide: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    counts: str = ""  # what the file held, in words, for the import's first note
