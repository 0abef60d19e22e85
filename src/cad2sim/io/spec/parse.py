"""The mechanism spec (from ``mechanism.yaml`` or a ``mechanism.py`` class) as typed model parts.

Both spec formats produce the same plain mapping; this module checks it field by field and
converts every number to SI once.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from cad2sim.ground.errors import Problem
from cad2sim.ground.text import shown, shown_name
from cad2sim.ground.units import DEFAULTS, KINDS, Units
from cad2sim.io.spec.sections import (
    CadSource,
    CouplingSpec,
    SubstructureSpec,
    parse_cad,
    parse_couplings,
    parse_end_effectors,
    parse_substructures,
)
from cad2sim.io.values import Reporter
from cad2sim.model.joints import JOINT_TYPES
from cad2sim.model.model import EndEffector, Joint, Link, Tolerances
from cad2sim.model.naming import IDENTIFIER, NAME_RULE, JointKey, joint_label, parse_joint_key

SPEC_FIELDS = (
    "name",
    "units",
    "links",
    "joints",
    "tree",
    "tolerances",
    "substructures",
    "couplings",
    "end_effectors",
    "cad",
    "frames",
    "draft",
)
JOINT_FIELDS = ("type", "name", "limits", "velocity", "effort", "lead")
MAX_NOTE = 300  # characters of a draft: entry shown (the drafts write about a hundred)


@dataclass(frozen=True)
class Spec:
    """What the spec says, in SI; ``tree`` is None when the spec gives none."""

    name: str
    units: Units
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    tree: tuple[JointKey, ...] | None
    tolerances: Tolerances
    # joints the spec names but that could not be read (already reported); their frames are
    # not "extra" and the tree is not checked against an incomplete joint list
    unreadable_joints: frozenset[JointKey] = frozenset()
    substructures: tuple[SubstructureSpec, ...] = ()
    end_effectors: tuple[EndEffector, ...] = ()
    cad: CadSource | None = None
    couplings: tuple[CouplingSpec, ...] = ()
    # what a draft (import-freecad, import-step) left to decide: (where in the spec, what)
    draft: tuple[tuple[str, str], ...] = ()


def parse_spec(raw: object, file: str) -> tuple[Spec | None, list[Problem]]:
    """Check a raw spec mapping; return every problem found and the spec, which is None only when
    it lacks the links or joints needed to check the other files."""
    r = Reporter(file)
    if not isinstance(raw, Mapping):
        r.add("", f"expected a mapping with fields {', '.join(SPEC_FIELDS)}, found {shown(raw)}")
        return None, r.problems
    r.unknown_keys(dict(raw), SPEC_FIELDS, "top level")
    name = _name(raw.get("name"), r)
    units = _units(raw.get("units", {}), r)
    links = _links(raw.get("links"), r)
    joints, unreadable = _joints(raw.get("joints"), {link.index for link in links}, units, r)
    tree = _tree(raw.get("tree"), r)
    tolerances = _tolerances(raw.get("tolerances", {}), units, r)
    substructures = parse_substructures(raw.get("substructures", []), r)
    end_effectors = parse_end_effectors(raw.get("end_effectors", []), links, r)
    cad = parse_cad(raw.get("cad"), raw.get("frames"), links, units, r)
    couplings = parse_couplings(raw.get("couplings", []), r)
    draft = _draft(raw.get("draft") or {}, r)
    if not links or not (joints or unreadable):
        return None, r.problems
    return Spec(
        name,
        units,
        links,
        joints,
        tree,
        tolerances,
        frozenset(unreadable),
        substructures,
        end_effectors,
        cad,
        couplings,
        draft,
    ), r.problems


def _draft(value: object, r: Reporter) -> tuple[tuple[str, str], ...]:
    """``draft: {where: what to decide}``, as a draft writes it."""
    if not isinstance(value, Mapping):
        r.add("draft", f"expected a mapping of spec places to what to decide, found {shown(value)}")
        return ()
    return tuple(
        (shown_name(str(where)), shown_name(str(what), MAX_NOTE)) for where, what in value.items()
    )


def _name(value: object, r: Reporter) -> str:
    if value is None:
        r.add("name", "missing; expected a model name of letters, digits and _")
    elif not isinstance(value, str) or not IDENTIFIER.fullmatch(value):
        r.add(
            "name",
            f"expected {NAME_RULE}, found {shown(value)}",
        )
    return str(value)


def _units(value: object, r: Reporter) -> Units:
    if not isinstance(value, Mapping):
        r.add(
            "units", f"expected a mapping such as {{length: mm, angle: deg}}, found {shown(value)}"
        )
        return Units()
    r.unknown_keys(dict(value), tuple(KINDS), "units")
    chosen = dict(DEFAULTS)
    for kind, table in KINDS.items():
        unit = value.get(kind, DEFAULTS[kind])
        if unit not in table:
            r.add(f"units.{kind}", f"expected one of {'|'.join(table)}, found {shown(unit)}")
        else:
            chosen[kind] = unit
    return Units(**chosen)


def _links(value: object, r: Reporter) -> tuple[Link, ...]:
    if not isinstance(value, Mapping) or not value:
        r.add(
            "links",
            f"expected a mapping of link number -> name (1: base, ...), found {shown(value)}",
        )
        return ()
    links: list[Link] = []
    names: dict[str, int] = {}
    for number, name in value.items():
        if isinstance(number, bool) or not isinstance(number, int) or number < 1:
            r.add(f"links.{number}", f"link numbers must be integers >= 1, found {shown(number)}")
            continue
        if not isinstance(name, str) or not IDENTIFIER.fullmatch(name):
            r.add(
                f"link {number}",
                f"name must be {NAME_RULE}, found {shown(name)}",
            )
            continue
        if name in names:
            r.add(f"link {number}", f"name {shown(name)} is already used by link {names[name]}")
        names[name] = number
        links.append(Link(number, name))
    numbers = sorted(link.index for link in links)
    expected = list(range(1, len(value) + 1))
    if len(numbers) == len(value) and numbers != expected:
        r.add("links", f"links must be numbered 1..{len(value)} without gaps, found {numbers}")
    return tuple(sorted(links, key=lambda link: link.index))


def _joints(
    value: object, links: set[int], units: Units, r: Reporter
) -> tuple[tuple[Joint, ...], set[JointKey]]:
    if not isinstance(value, Mapping) or not value:
        r.add("joints", f"expected a mapping of 'i-j' -> {{type: ...}}, found {shown(value)}")
        return (), set()
    joints: dict[JointKey, Joint] = {}
    unreadable: set[JointKey] = set()
    for raw_key, body in value.items():
        key = parse_joint_key(raw_key)
        if key is None:
            r.add(f"joints.{raw_key}", "joint keys must be written 'i-j' with link numbers i < j")
            continue
        where = f"joint {joint_label(key)}"
        if key[0] >= key[1]:
            r.add(where, f"write joints with i < j (here '{key[1]}-{key[0]}')")
            continue
        unknown = [k for k in key if k not in links]
        if unknown and links:
            r.add(where, f"refers to unknown link(s) {unknown}; links are {sorted(links)}")
            continue
        if key in joints:
            r.add(where, "is given twice")
            continue
        joint = _joint(key, body, units, r, where)
        if joint is None:
            unreadable.add(key)
        else:
            joints[key] = joint
    return tuple(joints[k] for k in sorted(joints)), unreadable


def _joint(key: JointKey, body: object, units: Units, r: Reporter, where: str) -> Joint | None:
    if not isinstance(body, Mapping):
        r.add(where, f"expected a mapping such as {{type: revolute}}, found {shown(body)}")
        return None
    r.unknown_keys(dict(body), JOINT_FIELDS, where)
    type_name = body.get("type")
    if type_name not in JOINT_TYPES:
        r.add(where, f"type must be one of {', '.join(JOINT_TYPES)}, found {shown(type_name)}")
        return None
    kind = JOINT_TYPES[type_name]
    name = body.get("name", f"J_{key[0]}_{key[1]}")
    if not isinstance(name, str) or not IDENTIFIER.fullmatch(name):
        r.add(where, f"name must be {NAME_RULE}, found {shown(name)}")
    parameters: dict[str, float] = {}
    for parameter in kind.parameters:
        if parameter not in body:
            r.add(where, f"a {type_name} joint needs '{parameter}' (length per turn)")
            continue
        number = r.number(body[parameter], where, parameter)
        if number is not None and number == 0:
            r.add(where, f"'{parameter}' must not be 0 (a screw that does not advance)")
        elif number is not None:
            parameters[parameter] = number * units.to_m
    for parameter in ("lead",):
        if parameter in body and parameter not in kind.parameters:
            r.add(where, f"'{parameter}' applies to screw joints only, not {type_name}")
    factors = [units.factor(q) for q in kind.quantities]
    return Joint(
        key=key,
        type=type_name,
        name=str(name),
        parameters=parameters,
        limits=_limits(body.get("limits"), factors, units, kind.quantities, r, where),
        velocity=_per_variable(body.get("velocity"), factors, r, where, "velocity"),
        effort=_per_variable(body.get("effort"), [1.0] * kind.dof, r, where, "effort"),
    )


def _limits(
    value: object,
    factors: list[float],
    units: Units,
    quantities: tuple[str, ...],
    r: Reporter,
    where: str,
) -> tuple[tuple[float, float] | None, ...]:
    dof = len(factors)
    if value is None:
        return (None,) * dof
    if dof == 0:
        r.add(where, "a fixed joint has no variables, so no limits")
        return ()
    pairs = [value] if dof == 1 else value
    if not isinstance(pairs, list | tuple) or len(pairs) != dof:
        r.add(
            where,
            f"limits must be {dof} pairs [lower, upper] (one per variable), found {shown(value)}",
        )
        return (None,) * dof
    out: list[tuple[float, float] | None] = []
    for k, (pair, factor, quantity) in enumerate(zip(pairs, factors, quantities, strict=True)):
        label = "limits" if dof == 1 else f"limits[{k}]"
        if pair is None:
            out.append(None)
            continue
        numbers = r.vector(pair, 2, where, label)
        if numbers is None:
            out.append(None)
            continue
        lower, upper = numbers
        if lower > upper:
            unit = units.symbol(quantity)
            r.add(where, f"{label}: lower {lower:g} {unit} is above upper {upper:g} {unit}")
        out.append((lower * factor, upper * factor))
    return tuple(out)


def _per_variable(
    value: object, factors: list[float], r: Reporter, where: str, what: str
) -> tuple[float | None, ...]:
    dof = len(factors)
    if value is None:
        return (None,) * dof
    if dof == 0:
        r.add(where, f"a fixed joint has no variables, so no {what}")
        return ()
    values = value if isinstance(value, list | tuple) else [value] * dof
    if len(values) != dof:
        r.add(where, f"{what} must be one number or {dof} (one per variable), found {shown(value)}")
        return (None,) * dof
    out: list[float | None] = []
    for v, factor in zip(values, factors, strict=True):
        number = r.number(v, where, what)
        if number is not None and number <= 0:
            r.add(where, f"{what} must be positive, found {number:g}")
        out.append(None if number is None else number * factor)
    return tuple(out)


def _tree(value: object, r: Reporter) -> tuple[JointKey, ...] | None:
    if value is None:
        return None
    if not isinstance(value, list | tuple):
        r.add("tree", f"expected a list of joints such as [1-2, 2-3], found {shown(value)}")
        return None
    keys: list[JointKey] = []
    for item in value:
        key = parse_joint_key(item)
        if key is None:
            r.add("tree", f"entries must be joints written 'i-j', found {shown(item)}")
        else:
            keys.append(key)
    return tuple(keys)


def _tolerances(value: object, units: Units, r: Reporter) -> Tolerances:
    if not isinstance(value, Mapping):
        r.add("tolerances", f"expected {{position: ..., angle: ...}}, found {shown(value)}")
        return Tolerances()
    r.unknown_keys(dict(value), ("position", "angle"), "tolerances")
    default = Tolerances()
    out = {"position": default.position, "angle": default.angle}
    for field, factor in (("position", units.to_m), ("angle", units.to_rad)):
        if field in value:
            number = r.number(value[field], f"tolerances.{field}", field)
            if number is not None and number <= 0:
                r.add(f"tolerances.{field}", f"must be positive, found {number:g}")
            elif number is not None:
                out[field] = number * factor
    return Tolerances(**out)
