"""Writing FreeCAD documents in tests: the Document.xml parts that the readers look at, as
FreeCAD writes them (placements with their axis, link lists, XLinks, expressions)."""

from __future__ import annotations

import zipfile
from pathlib import Path


def props_xml(props: dict[str, str]) -> str:
    return "".join(f'<Property name="{k}" type="x">{v}</Property>' for k, v in props.items())


def pl(x=0.0, y=0.0, z=0.0, q=(0.0, 0.0, 0.0, 1.0), axis=(0.0, 0.0, 1.0)) -> str:
    """A PropertyPlacement (mm; q = x, y, z, w); ``axis`` is the rotation axis FreeCAD saves
    beside the quaternion (it keeps it at angle 0)."""
    return (
        f'<PropertyPlacement Px="{x}" Py="{y}" Pz="{z}" Q0="{q[0]}" Q1="{q[1]}" Q2="{q[2]}" '
        f'Q3="{q[3]}" A="0" Ox="{axis[0]}" Oy="{axis[1]}" Oz="{axis[2]}"/>'
    )


def links(*names: str) -> str:
    items = "".join(f'<Link value="{n}"/>' for n in names)
    return f'<LinkList count="{len(names)}">{items}</LinkList>'


def write_fcstd(path: Path, objects: dict[str, tuple[str, dict[str, str]]]) -> None:
    types = "".join(f'<Object type="{t}" name="{n}"/>' for n, (t, _) in objects.items())
    data = "".join(
        f'<Object name="{n}"><Properties>{props_xml(p)}</Properties></Object>'
        for n, (_, p) in objects.items()
    )
    xml = (
        f'<Document ProgramVersion="1.0R39109"><Objects>{types}</Objects>'
        f"<ObjectData>{data}</ObjectData></Document>"
    )
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Document.xml", xml)


def lcs(x=0.0, y=0.0, z=0.0, q=(0.0, 0.0, 0.0, 1.0)) -> tuple[str, dict[str, str]]:
    return ("PartDesign::CoordinateSystem", {"Placement": pl(x, y, z, q)})


def group(*names: str) -> tuple[str, dict[str, str]]:
    """An App::Part (Assembly4 Model) holding ``names``."""
    return ("App::Part", {"Placement": pl(), "Group": links(*names)})


def asm4_link(
    file: str,
    attached_to: str,
    attached_by: str,
    placement: str,
    offset: str | None = None,
    expressions: dict[str, str] | None = None,
) -> tuple[str, dict[str, str]]:
    """An Assembly4 App::Link placing ``file``'s Model, attached by ``attached_by`` (its own
    LCS) to ``attached_to``, with the placement FreeCAD solved."""
    props = {
        "LinkedObject": f'<XLink file="{file}" stamp="" name="Model"/>',
        "AttachedTo": f'<String value="{attached_to}"/>',
        "AttachedBy": f'<String value="#{attached_by}"/>',
        "AttachmentOffset": offset or pl(),
        "Placement": placement,
    }
    if expressions:
        items = "".join(
            f'<Expression path="{k}" expression="{v}"/>' for k, v in expressions.items()
        )
        props["ExpressionEngine"] = (
            f'<ExpressionEngine count="{len(expressions)}">{items}</ExpressionEngine>'
        )
    return ("App::Link", props)
