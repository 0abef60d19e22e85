"""An assembly across its documents: the files its App::Links name (found case-insensitively,
missing ones kept and warned about, never raised at open), the poses of links and of their
coordinate systems, and sub-assemblies as assemblies of their own (:meth:`FcAssembly.sub`).

An Assembly4 ``App::Link`` places another document's root object (``LinkedObject``, a file path
relative to this one); it is attached by an LCS of its own (``AttachedBy``) to an LCS of its parent
(``AttachedTo``: ``Parent Assembly#LCS_x`` or ``<link>#LCS_y``), and FreeCAD stores the solved
placement ``parent LCS · AttachmentOffset · (child LCS)^-1``.  Poses are 4x4 in mm, in the
assembly's frame.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import shown
from cad2sim.ground.transforms import Array, invert
from cad2sim.io.freecad.document import (
    LINK_TYPE,
    PARENT_ASSEMBLY,
    FcDocument,
    FcObject,
    read_document,
)

MAX_DOCUMENTS = 2000  # documents one assembly may bring in (real ones: tens)


class MissingFileError(ModelError):
    """What was asked for is inside a linked document that is missing."""


class FcAssembly:
    """An Assembly4 assembly: its document, the documents its links bring in, and poses."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.document = read_document(self.path)
        self._documents: dict[Path, FcDocument] = {self.path.resolve(): self.document}
        self.warnings: list[str] = []  # linked files found under another case, or missing
        self.missing: dict[tuple[Path, str], Problem] = {}  # (document, file) -> what is wrong
        self._files_of = {self.path.resolve(): self._linked_files(self.document)}
        # the assembly's scope: the whole document here; a sub-assembly's root and pose in sub()
        self.root: str | None = None
        self.pose = np.eye(4)
        self._scan()

    def _scan(self) -> None:
        """Open every document the links reach, however deep, so that every missing file is
        warned about now, wherever it is in the link tree (a rigid sub-assembly's part in a
        file two documents down), not found silently later while meshing."""
        queue = [self.path.resolve()]
        while queue and len(self._documents) < MAX_DOCUMENTS:
            key = queue.pop()
            for target in self._files_of.get(key, {}).values():
                target = target.resolve()
                if target in self._documents:
                    continue
                try:
                    self._documents[target] = read_document(target)
                except ModelError as error:  # unreadable: said when something needs it
                    self.warnings.append(f"{error.problems[0]}: going on without it")
                    continue
                self._files_of[target] = self._linked_files(self._documents[target])
                queue.append(target)

    def sub(self, link: FcObject) -> FcAssembly:
        """The Assembly4 assembly a link places, as an assembly of its own, placed where the
        link is (it shares this one's documents, warnings and missing files)."""
        document, root = self.linked(link)
        scope = copy.copy(self)
        scope.document, scope.path, scope.root = document, document.path, root
        scope.pose = self.stored(link)
        return scope

    def is_assembly(self, link: FcObject) -> bool:
        """Whether a link places an Assembly4 assembly (parts attached by links)."""
        if self.missing_file(self.document, link) is not None:
            return False
        sub = self.sub(link)
        return any(o.attached_to for o in sub.links)

    def _linked_files(self, document: FcDocument) -> dict[str, Path]:
        """Every file the document's links name -> the file on disk: the exact name, else the
        one name in that folder that differs only in case (with a warning).  Missing files are
        kept in ``missing`` and warned about, all at once: frames do not need them (a link's
        own LCS is where its attachment puts it), so only what does need them fails, naming
        the file."""
        out: dict[str, Path] = {}
        files = {o.linked[0] for o in document.objects.values() if o.linked and o.linked[0]}
        for file in sorted(files):
            target = document.path.parent / file
            if target.is_file():
                out[file] = target
                continue
            folder = target.parent
            others = (
                [p for p in folder.iterdir() if p.name.lower() == target.name.lower()]
                if folder.is_dir()
                else []
            )
            if len(others) == 1 and others[0].is_file():
                out[file] = others[0]
                self.warnings.append(
                    f"{document.path.name} links to {file}, found as {others[0].name} (the "
                    f"case differs)"
                )
                continue
            users = [o.name for o in document.objects.values() if o.linked and o.linked[0] == file]
            problem = Problem(
                document.path.name,
                f"object {', '.join(users)}",
                f"links to {shown(file)}, which is missing (not beside {document.path.name})",
            )
            self.missing[(document.path.resolve(), file)] = problem
            self.warnings.append(f"{problem}: going on without its shapes and coordinate systems")
        return out

    def missing_file(self, document: FcDocument, link: FcObject) -> Problem | None:
        """Why the document a link inside ``document`` places cannot be read, if it cannot."""
        if link.linked is None or not link.linked[0]:
            return None
        key = document.path.resolve()
        if key not in self._files_of:
            self._files_of[key] = self._linked_files(document)
        return self.missing.get((key, link.linked[0]))

    @property
    def links(self) -> list[FcObject]:
        """The App::Links of the assembly (inside its root for a sub-assembly)."""
        return [
            o
            for o in self.document.objects.values()
            if o.type == LINK_TYPE and (self.root is None or self._inside(o.name, self.root))
        ]

    def _containers(self, name: str) -> list[str]:
        """The objects holding ``name``, innermost first."""
        out = []
        while name in self.document.container:
            name = self.document.container[name]
            out.append(name)
        return out

    def _inside(self, name: str, root: str) -> bool:
        while name in self.document.container:
            name = self.document.container[name]
            if name == root:
                return True
        return False

    def linked(self, link: FcObject) -> tuple[FcDocument, str]:
        """The document and root object a link of the assembly places."""
        return self.linked_from(self.document, link)

    def linked_from(self, document: FcDocument, link: FcObject) -> tuple[FcDocument, str]:
        """The document and root object a link inside ``document`` places (paths are relative
        to the document holding the link): through links to links, as FreeCAD shows them (a
        sub-assembly's copy of a link to a part in a third file), up to one whose file is
        missing."""
        document, name = self._linked_once(document, link)
        seen = {(document.path, name)}
        while True:
            obj = document.objects.get(name)
            if obj is None or obj.type != LINK_TYPE or obj.linked is None:
                return document, name
            if self.missing_file(document, obj) is not None:
                return document, name
            document, name = self._linked_once(document, obj)
            if (document.path, name) in seen:
                raise document.error(name, "links to itself through other links")
            seen.add((document.path, name))

    def _linked_once(self, document: FcDocument, link: FcObject) -> tuple[FcDocument, str]:
        if link.linked is None:
            raise document.error(link.name, "is an App::Link without LinkedObject")
        file, name = link.linked
        if not file:
            return document, name
        problem = self.missing_file(document, link)
        if problem is not None:
            raise MissingFileError([problem])
        target = self._files_of[document.path.resolve()][file].resolve()
        if target not in self._documents:
            self._documents[target] = read_document(target)
        return self._documents[target], name

    def stored(self, link: FcObject) -> Array:
        """The link's placement as FreeCAD solved and stored it (in the assembly's frame)."""
        if link.placement is None:
            raise self.document.error(link.name, "has no Placement")
        return self.pose @ self.document.local(link.name, self.root)

    def recomputed(self, link: FcObject) -> Array:
        """The link's placement from its attachment: parent LCS · offset · (own LCS)^-1."""
        if not link.attached_to or not link.attached_by:
            raise self.document.error(link.name, "is not attached (AttachedTo / AttachedBy)")
        parent = self.resolve(link.attached_to)
        document, root = self.linked(link)
        own = link.attached_by.split("#", 1)[-1]
        offset = link.offset if link.offset is not None else np.eye(4)
        return parent @ offset @ invert(document.local(own, root))

    def resolve(self, path: str) -> Array:
        """Pose of ``Parent Assembly#LCS_x`` or ``<link>#LCS_y`` in the assembly's frame, using the
        placements FreeCAD stored; ``<link>/<link inside>#LCS`` reaches into sub-assemblies."""
        owner, _, name = path.partition("#")
        if "/" in owner:
            outer, _, rest = owner.partition("/")
            return self.sub(self._link(outer, path)).resolve(f"{rest}#{name}")
        link = next((o for o in self.links if o.name == owner), None)
        if (
            link is not None
            and link.attached_by
            and link.attached_to
            and name == link.attached_by.split("#")[-1]
            and self.missing_file(self.document, link) is not None
        ):
            # the link's own LCS is where its attachment puts it: no need for its file
            offset = link.offset if link.offset is not None else np.eye(4)
            return self.resolve(link.attached_to) @ offset
        document, root, T_root = self.owner(owner, path)
        if name not in document.objects:
            raise ModelError(
                [
                    Problem(
                        document.path.name,
                        f"object {name}",
                        f"no such LCS (named by {shown(path)} in {self.path.name})",
                    )
                ]
            )
        return T_root @ document.local(name, root)

    def owner(self, owner: str, path: str) -> tuple[FcDocument, str | None, Array]:
        """What ``owner`` in a frame path names: ``Parent Assembly`` (or empty) -> the assembly's
        document; a link -> the document and root object it places, and where (mm)."""
        if owner == PARENT_ASSEMBLY or owner == "":
            return self.document, self.root, self.pose
        if "/" in owner:  # a link inside a sub-assembly
            outer, _, rest = owner.partition("/")
            return self.sub(self._link(outer, path)).owner(rest, path)
        link = self._link(owner, path)
        document, root = self.linked(link)
        return document, root, self.stored(link)

    def _link(self, name: str, path: str) -> FcObject:
        link = next((o for o in self.links if o.name == name), None)
        if link is None:
            raise self.document.error(name, f"is not a link of the assembly (in {shown(path)})")
        return link

    def nested_links(self, depth: int = 8) -> list[tuple[str, FcAssembly, FcObject]]:
        """Every link inside the sub-assemblies this assembly's links place, as
        (``outer/inner`` path, the sub-assembly, the link), ``depth`` levels down at most (so
        documents that place each other end)."""
        out: list[tuple[str, FcAssembly, FcObject]] = []
        if depth <= 0:
            return out
        for link in self.links:
            if not self.is_assembly(link):
                continue
            sub = self.sub(link)
            for inner in sub.links:
                out.append((f"{link.name}/{inner.name}", sub, inner))
            out += [(f"{link.name}/{p}", s, o) for p, s, o in sub.nested_links(depth - 1)]
        return out

    def frames(self) -> dict[str, Array]:
        """Every LCS of the assembly and of its links: ``owner#LCS`` -> pose (mm).  A part
        kept in the assembly's own document that a link places is the link's: its LCSs are
        where the link puts them, not where the source part sits."""
        placed = {
            link.linked[1] for link in self.links if link.linked is not None and not link.linked[0]
        }
        out = {
            f"{PARENT_ASSEMBLY}#{name}": self.pose @ self.document.local(name, self.root)
            for name in self.document.lcs(self.root)
            if not placed & set(self._containers(name))
        }
        for link in self.links:
            if self.missing_file(self.document, link) is not None:
                continue  # its coordinate systems are in the missing file
            document, root = self.linked(link)
            for name in document.lcs(root):
                out[f"{link.name}#{name}"] = self.stored(link) @ document.local(name, root)
        return out
