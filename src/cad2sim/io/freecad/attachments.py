"""An Assembly4 assembly as a tree of attachments: what ``import-freecad`` drafts from it.

Every App::Link is a link.  An attachment (the child's ``AttachedBy`` LCS on the parent's
``AttachedTo`` LCS, the ``AttachmentOffset`` between) is a two-frame joint pair: ``F_i_j_i`` is
the parent's LCS times the offset, ``F_i_j_j`` the child's LCS, so the pair coincides at the
saved pose.  A link placing an Assembly4 assembly that an expression of ``Variables`` drives
(on an AttachmentOffset inside it) is a moving sub-assembly: its parts are links of their own,
attached as inside it, recursively.  A sub-assembly nothing drives is rigid: one link with all
its solids.

What moves an attachment is, in this order: read from the expression driving its offset
(``AttachmentOffset.Rotation.Angle`` turns about the offset's axis, ``.Base.x`` slides along
x); proposed from the master sketch its parent LCS sits on (a vertex: a pin about the sketch's
normal) or from the geometry (the one axis that pins or holes of both parts share through the
attachment's origin); else guessed fixed (a moving joint needs evidence), the axis it would
turn about in the comment.  Each says which.
"""

from __future__ import annotations

import re
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import shown
from cad2sim.ground.transforms import Array, z_onto
from cad2sim.io.cad.occ import axes_through, ocp_available
from cad2sim.io.freecad.document import PARENT_ASSEMBLY, FcObject
from cad2sim.io.freecad.links import FcAssembly
from cad2sim.io.freecad.shapes import link_shapes

DRIVE = re.compile(r"AttachmentOffset\.(Rotation\.Angle|Rotation\.Yaw|Base\.[xyz])")
AXES = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}
SKETCH = "Sketcher::SketchObject"
MAX_DEPTH = 16  # sub-assemblies inside sub-assemblies (real ones nest 2-3 deep)


@dataclass
class Attachment:
    """One App::Link of the assembly or of a moving sub-assembly, as a link of the draft."""

    key: str  # the link path from the top assembly: "Crank", "Arm/Wrist"
    labels: tuple[str, ...]  # the FreeCAD labels along that path
    scope: FcAssembly  # the assembly holding the link, placed where it sits
    link: FcObject
    parent: str  # the parent attachment's key; "" is the top assembly (link 1)
    expanded: FcAssembly | None  # the moving sub-assembly it places, whose parts follow
    frames: tuple[Array, Array] | None  # (on the parent, on the child), mm; None: see remark
    sources: tuple[str, str]  # the LCS the frames come from, as "key#LCS"
    remark: str  # what the attachment is, or why it has no frames


@dataclass(frozen=True)
class Motion:
    """How an attachment moves: the joint type, the turn that puts the axis on z (applied to
    both frames), what it was read or guessed from, and whether it is a guess."""

    type: str
    turn: Array
    said: str
    guessed: bool


def read_attachments(assembly: FcAssembly) -> list[Attachment]:
    """Every link, breadth-first from the assembly along the attachments (T-compatible).

    Raises:
        ModelError: moving sub-assemblies place each other in a circle, or nest deeper than
            MAX_DEPTH.
    """
    found = _attachments(assembly, "", (), ((assembly.path.resolve(), None),))
    children: dict[str, list[Attachment]] = {}
    for a in found:
        children.setdefault(a.parent, []).append(a)
    order: list[Attachment] = []
    queue = deque([""])
    while queue:
        for child in children.get(queue.popleft(), []):
            order.append(child)
            queue.append(child.key)
    return order


def _attachments(
    scope: FcAssembly,
    owner: str,
    labels: tuple[str, ...],
    inside: tuple[tuple[Path, str | None], ...],
) -> list[Attachment]:
    prefix = f"{owner}/" if owner else ""
    siblings = {link.name for link in scope.links}
    out = []
    for link in scope.links:
        key = prefix + link.name
        parent_name = (link.attached_to or "").partition("#")[0]
        parent = prefix + parent_name if parent_name in siblings else owner
        inner = None
        if scope.is_assembly(link):
            sub = scope.sub(link)
            inner = sub if _driven(sub) else None
        if inner is not None:
            here = (inner.path.resolve(), inner.root)
            if here in inside or len(inside) > MAX_DEPTH:
                chain = " -> ".join(f"{path.name}#{root or ''}" for path, root in (*inside, here))
                raise ModelError(
                    [
                        Problem(
                            scope.path.name,
                            f"object {link.name}",
                            f"sub-assemblies place each other in a circle or nest deeper than "
                            f"{MAX_DEPTH}: {shown(chain)}",
                        )
                    ]
                )
        frames, sources, remark = _frames(scope, link, owner, prefix)
        path = (*labels, link.label)
        out.append(Attachment(key, path, scope, link, parent, inner, frames, sources, remark))
        if inner is not None:
            out += _attachments(inner, key, path, (*inside, (inner.path.resolve(), inner.root)))
    return out


def _frames(
    scope: FcAssembly, link: FcObject, owner: str, prefix: str
) -> tuple[tuple[Array, Array] | None, tuple[str, str], str]:
    if not (link.attached_to and link.attached_by):
        return None, ("", ""), "not attached in the CAD (placed by its own Placement)"
    parent_path = link.attached_to if "#" in link.attached_to else f"#{link.attached_to}"
    parent_owner, _, parent_lcs = parent_path.partition("#")
    own = link.attached_by.split("#", 1)[-1]
    offset = link.offset if link.offset is not None else np.eye(4)
    try:
        on_parent = scope.resolve(link.attached_to) @ offset
        on_child = scope.resolve(f"{link.name}#{own}")
    except ModelError as error:
        why = f"its attachment {link.attached_to} cannot be read: {error.problems[0].message}"
        return None, ("", ""), why
    parent_key = owner if parent_owner in ("", PARENT_ASSEMBLY) else prefix + parent_owner
    sources = (f"{parent_key or PARENT_ASSEMBLY}#{parent_lcs}", f"{prefix}{link.name}#{own}")
    return (on_parent, on_child), sources, f"attached by {own} to {link.attached_to}"


def _driven(scope: FcAssembly) -> bool:
    """Whether an expression of Variables moves an attachment of the assembly."""
    return any(drives(link) for link in scope.links)


def drives(link: FcObject) -> list[tuple[str, str]]:
    """The offset fields expressions of Variables drive, and the expressions."""
    out = []
    for path, expression in link.expressions.items():
        match = DRIVE.fullmatch(path)
        if match and "Variables." in expression:
            out.append((match.group(1), expression))
    return out


def motion(attachment: Attachment, parent: Attachment | None) -> Motion:
    """How the attachment moves (see the module's docstring for the order of sources)."""
    link = attachment.link
    assert attachment.frames is not None
    offset = link.offset if link.offset is not None else np.eye(4)
    read = _driven_offset(link, "", np.eye(3))
    lcs = _parent_lcs(attachment)
    if read is None and lcs is not None:  # the parent's LCS itself is driven (as the V4's
        read = _driven_offset(lcs, f"{lcs.name}.", offset[:3, :3].T)  # crankshaft is)
    if read is not None:
        return read
    sketch = _master_sketch(attachment)
    if sketch is not None:
        name, vertex, normal = sketch
        axis = attachment.frames[0][:3, :3].T @ normal
        said = (
            f"PROPOSED revolute about the sketch's normal: {attachment.link.attached_to} sits "
            f"on {vertex} of the master sketch {name}"
        )  # a pin of the drawn linkage, most often; a fixed or sliding part may sit there too
        return Motion("revolute", z_onto(axis), said, True)
    shared = _shared_axes(attachment, parent)
    if len(shared) == 1:
        axis = attachment.frames[0][:3, :3].T @ shared[0]  # in the frame's own axes
        name = next((n for n, a in AXES.items() if abs(axis @ a) > 1 - 1e-9), None)
        where = f"the LCS {name} axis" if name else "an axis off the LCS axes"
        said = f"PROPOSED revolute about {where}: the pins and holes both parts share there"
        return Motion("revolute", z_onto(axis), said, True)
    if parent is None:  # on the assembly's own LCS, and nothing moves it
        said = "GUESSED fixed: on an LCS of the assembly itself that nothing drives"
        return Motion("fixed", np.eye(3), said, True)
    # no evidence of motion: a moving joint needs some (bolts, weights and covers sit on LCSs
    # too), so it is fixed, with the axis it would have in the comment
    why = (
        f"the parts share {len(shared)} axes there (a bolt pattern?)"
        if len(shared) > 1
        else "no expression drives it and no pin shows in the geometry"
        if ocp_available()
        else "no expression drives it (no OpenCASCADE to look at the geometry)"
    )
    said = f"GUESSED fixed: {why}; if it turns, make it revolute about the LCS z axis"
    return Motion("fixed", np.eye(3), said, True)


def _driven_offset(obj: FcObject, owner: str, into: Array) -> Motion | None:
    """The motion expressions of Variables on ``obj``'s AttachmentOffset make, in the axes of
    the frame ``obj``'s placement gives, turned by ``into`` (3x3) into the joint frame's: one
    field a revolute or prismatic joint, a turn and a slide along its axis a cylindrical one,
    two slides (and a turn about their plane's normal) a planar one; fields that make no one
    joint with the others are said, and the joint left to decide."""
    driven = drives(obj)
    if not driven:
        return None
    said = "read: " + "; ".join(f"{owner}AttachmentOffset.{f} = {e}" for f, e in driven)
    rotation = obj.offset[:3, :3] if obj.offset is not None else np.eye(3)

    def direction(field: str) -> Array:
        if field == "Rotation.Angle":  # about the offset's own axis, which it leaves in place
            return into @ (obj.offset_axis if obj.offset_axis is not None else AXES["z"])
        if field == "Rotation.Yaw":  # about the z axis of the frame it is attached to
            return into @ rotation.T @ AXES["z"]
        return into @ rotation.T @ AXES[field[-1]]  # Base.x: along that frame's x

    turns = [f for f, _ in driven if f.startswith("Rotation")]
    slides = [f for f, _ in driven if f.startswith("Base")]
    parallel = lambda a, b: abs(direction(a) @ direction(b)) > 1 - 1e-9  # noqa: E731
    if len(turns) <= 1 and len(slides) == 1 and (not turns or parallel(turns[0], slides[0])):
        kind = "cylindrical" if turns else "prismatic"
        return Motion(kind, z_onto(direction(slides[0])), said, False)
    if len(turns) == 1 and not slides:
        return Motion("revolute", z_onto(direction(turns[0])), said, False)
    if len(slides) == 2 and len(turns) <= 1:
        normal = np.cross(direction(slides[0]), direction(slides[1]))
        if not turns or abs(direction(turns[0]) @ normal) > 1 - 1e-9:
            return Motion("planar", z_onto(normal), said, False)
    first = (turns or slides)[0]
    rest = ", ".join(f for f, _ in driven if f != first)
    kind = "revolute" if first.startswith("Rotation") else "prismatic"
    said += f" ({rest} also driven: no one joint moves so; a chain of joints? decide)"
    return Motion(kind, z_onto(direction(first)), said, True)


def _parent_lcs(attachment: Attachment) -> FcObject | None:
    """The parent-side LCS object when it is the assembly's own (a part's LCS lives in its
    document, where no expression of this assembly's Variables can reach)."""
    scope, link = attachment.scope, attachment.link
    owner, _, lcs = (link.attached_to or "").partition("#")
    if owner not in ("", PARENT_ASSEMBLY):
        return None
    return scope.document.objects.get(lcs)


def _master_sketch(attachment: Attachment) -> tuple[str, str, Array] | None:
    """The sketch and vertex the parent's LCS is attached to (Assembly4's master sketch: the
    mechanism drawn as a sketch, each pin an LCS on one of its vertices), and the sketch's
    normal (world); None when the LCS is attached to something else."""
    scope, lcs = attachment.scope, _parent_lcs(attachment)
    if lcs is None:
        return None
    for target, element in lcs.support:
        sketch = scope.document.objects.get(target)
        if sketch is not None and sketch.type == SKETCH and element.startswith("Vertex"):
            pose = scope.pose @ scope.document.local(target, scope.root)
            return sketch.label, element, pose[:3, 2]
    return None


def _shared_axes(attachment: Attachment, parent: Attachment | None) -> list[Array]:
    """The axes of pins and holes both parts have through the attachment's origin."""
    if not ocp_available() or parent is None or attachment.frames is None:
        return []
    origin = attachment.frames[0][:3, 3]
    try:
        child = axes_through(link_shapes(attachment.scope, attachment.link), origin)
        if not child:
            return []
        mine = axes_through(link_shapes(parent.scope, parent.link), origin)
    except ModelError:
        return []
    return [a for a in child if any(abs(a @ b) > 1 - 1e-9 for b in mine)]
