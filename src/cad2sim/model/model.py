"""The validated mechanism as plain immutable data, in SI units.

The validation layer makes a :class:`Model` once; kinematics and exporters only read it.  Everything
inside is immutable — frozen dataclasses, tuples, read-only mappings (``MappingProxyType``) and
read-only arrays — so that nobody can change a model behind the kinematics' back (the FK caches
its constants when it is built).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from cad2sim.ground.transforms import Array
from cad2sim.ground.units import Units
from cad2sim.model.joints import JOINT_TYPES, JointType, JointTypeName, Motion, Quantity
from cad2sim.model.naming import JointKey, joint_frame, joint_label, variable_name


def frozen(array: Array) -> Array:
    """A read-only float64 copy of ``array``."""
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def read_only(mapping: Mapping[Any, Any]) -> Mapping[Any, Any]:
    """A read-only copy of a mapping."""
    return MappingProxyType(dict(mapping))


def _freeze_mappings(instance: object) -> None:
    """Replace every mapping field of a frozen dataclass by a read-only copy."""
    for f in fields(instance):  # type: ignore[arg-type]
        value = getattr(instance, f.name)
        if isinstance(value, Mapping) and not isinstance(value, MappingProxyType):
            object.__setattr__(instance, f.name, read_only(value))


@dataclass(frozen=True)
class Link:
    index: int
    name: str


@dataclass(frozen=True)
class Variable:
    """One joint variable q_i_j[_k]: its joint, position k (0-based) and quantity."""

    name: str
    joint: JointKey
    k: int
    quantity: Quantity  # "angle" (rad) or "length" (m)


@dataclass(frozen=True)
class Joint:
    """Joint J_ij between links i < j; limits, velocity and effort per variable, SI, or None."""

    key: JointKey
    type: JointTypeName
    name: str
    parameters: Mapping[str, float] = field(default_factory=dict)
    limits: tuple[tuple[float, float] | None, ...] = ()
    velocity: tuple[float | None, ...] = ()
    effort: tuple[float | None, ...] = ()

    def __post_init__(self) -> None:
        _freeze_mappings(self)

    @property
    def kind(self) -> JointType:
        return JOINT_TYPES[self.type]

    @property
    def label(self) -> str:
        return joint_label(self.key)

    @property
    def motions(self) -> tuple[Motion, ...]:
        return self.kind.motions(self.parameters)

    @property
    def variables(self) -> tuple[Variable, ...]:
        dof = self.kind.dof
        return tuple(
            Variable(variable_name(self.key, k + 1, dof), self.key, k, quantity)
            for k, quantity in enumerate(self.kind.quantities)
        )

    def frame(self, link: int) -> str:
        """Name of this joint's frame on ``link`` (one of its two links)."""
        return joint_frame(self.key, link)


@dataclass(frozen=True, slots=True)  # slots: a model may hold a million of them
class Frame:
    """A frame fixed to ``link`` with its pose ``T_world_frame`` at the zero configuration."""

    name: str
    link: int
    pose: Array  # (4, 4), meters


@dataclass(frozen=True)
class Inertial:
    """Mass properties of a link at the zero configuration, in CAD (world) axes, SI."""

    mass: float
    com: Array  # (3,)
    inertia: Array  # (3, 3) about the COM


@dataclass(frozen=True)
class Substructure:
    """A parallel substructure: joints forming closed loops, solved as one complex joint.

    Attributes:
        name: As in the spec.
        joints: Every joint of its loops, cut joints included, sorted.
        cut_joints: Its joints outside the spanning tree (one per independent loop).
        inputs: Its actuated variables (tree-joint variables), in the spec's order.
        passive: Its other variables, cut joints' included, lexicographic.
        idle: Variables held at zero: idle motions the inputs do not determine, such as the spin
            of an RSSR coupler about its own axis.
        solver: As the spec gives it: ``"auto"``, a built-in solver's name, ``"module:Class"``,
            an entry point's name, or a solver class.
        root: The link all its loops hang from in the tree (their common ancestor).
        solver_class: The class ``solver`` names, resolved (and tried) by the validation layer.
    """

    name: str
    joints: tuple[JointKey, ...]
    cut_joints: tuple[JointKey, ...]
    inputs: tuple[str, ...]
    passive: tuple[str, ...]
    solver: object
    root: int
    idle: tuple[str, ...] = ()
    solver_class: type | None = None

    @property
    def solver_label(self) -> str:
        """The solver as written in the spec (a class's name for a Python class)."""
        return (
            self.solver
            if isinstance(self.solver, str)
            else str(getattr(self.solver, "__name__", self.solver))
        )


@dataclass(frozen=True)
class Coupling:
    """A gear train, rack and pinion, belt or lead screw: ``follower = ratio · leader + offset``
    (SI: the ratio in follower units per leader unit, m/rad for a rack), so the follower is no
    independent coordinate."""

    follower: str
    leader: str
    ratio: float
    offset: float = 0.0


@dataclass(frozen=True)
class EndEffector:
    """A frame of interest that is a manipulator's tool: its chain starts at ``base``;
    ``direction`` is the approach direction in the frame."""

    frame: str
    base: int
    direction: Array


@dataclass(frozen=True)
class Tolerances:
    """Frame-pair placement tolerances, SI."""

    position: float = 1e-5  # m (0.01 mm)
    angle: float = 1.745329251994e-4  # rad (0.01 deg)


@dataclass(frozen=True)
class Model:
    """A validated mechanism: everything the CAD and the spec say, in SI units."""

    name: str
    units: Units
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]  # sorted by key
    tree: tuple[JointKey, ...]  # the spanning tree's joints, sorted by child link
    frames: tuple[Frame, ...]  # in the order the CAD export listed them
    inertials: Mapping[int, Inertial] = field(default_factory=dict)
    meshes: Mapping[int, Path] = field(default_factory=dict)
    no_mesh: Mapping[int, str] = field(default_factory=dict)  # why a link's CAD parts gave none
    tolerances: Tolerances = field(default_factory=Tolerances)
    sources: tuple[Path, ...] = ()
    digests: tuple[str, ...] = ()  # the SHA-256 of each source as it was read (hex)
    substructures: tuple[Substructure, ...] = ()
    end_effectors: tuple[EndEffector, ...] = ()
    folder: Path | None = None  # the model folder, where plugin solver modules are looked up
    couplings: tuple[Coupling, ...] = ()  # in the order they are evaluated (leaders first)
    draft: tuple[tuple[str, str], ...] = ()  # a draft's open decisions: (spec place, what)

    def __post_init__(self) -> None:
        _freeze_mappings(self)

    def moved(self, old: Path, new: Path) -> Model:
        """The same model after its folder was moved from ``old`` to ``new`` (an import
        validated in its staging folder, then installed): its file paths follow."""

        def follow(path: Path) -> Path:
            return new / path.relative_to(old) if path.is_relative_to(old) else path

        return replace(
            self,
            meshes={link: follow(p) for link, p in self.meshes.items()},
            sources=tuple(follow(p) for p in self.sources),
            folder=None if self.folder is None else follow(self.folder),
        )

    @cached_property
    def link(self) -> Mapping[int, Link]:
        return read_only({link.index: link for link in self.links})

    @cached_property
    def joint(self) -> Mapping[JointKey, Joint]:
        return read_only({j.key: j for j in self.joints})

    @cached_property
    def frame(self) -> Mapping[str, Frame]:
        return read_only({f.name: f for f in self.frames})

    @cached_property
    def parent(self) -> Mapping[int, JointKey]:
        """The tree joint entering each non-base link."""
        return read_only({key[1]: key for key in self.tree})

    @property
    def cut_joints(self) -> tuple[JointKey, ...]:
        tree = set(self.tree)
        return tuple(j.key for j in self.joints if j.key not in tree)

    def cut_joints_variables(self) -> tuple[str, ...]:
        """Names of the cut joints' variables (no engine joint carries them)."""
        return tuple(v.name for key in self.cut_joints for v in self.joint[key].variables)

    @property
    def variables(self) -> tuple[Variable, ...]:
        """All joint variables in lexicographic (i, j, k) order: the configuration vector."""
        return tuple(v for j in self.joints for v in j.variables)

    @property
    def coordinates(self) -> tuple[Variable, ...]:
        """The independent variables: all but the substructures' passive and idle ones and the
        couplings' followers."""
        passive = {name for s in self.substructures for name in (*s.passive, *s.idle)}
        passive.update(c.follower for c in self.couplings)
        return tuple(v for v in self.variables if v.name not in passive)
