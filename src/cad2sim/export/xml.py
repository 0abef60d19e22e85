"""One number formatter and small element-tree helpers shared by every XML exporter."""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

DIGITS = 12  # significant digits: 1e-12 relative, far below every verification tolerance
ZERO = 1e-12  # relative to the quantity's scale: below it, 0 (no -0, no 1e-17 round-off dust)


def number(value: float, scale: float = 1.0) -> str:
    """A float as written to every file: 12 significant digits, no -0, no round-off dust —
    dust being what is below 1e-12 of ``scale`` (1 for lengths in m and angles; a mass or an
    inertia tensor is its own scale, so a 1 mg link keeps its 1e-13 kg m²)."""
    value = float(value)
    if abs(value) < ZERO * scale or value == 0:
        return "0"
    return f"{value:.{DIGITS}g}"


def numbers(values: Iterable[float], scale: float = 1.0) -> str:
    return " ".join(number(v, scale) for v in values)


def own_scale(values: Iterable[float]) -> float:
    """The scale of a quantity that is its own (a mass, an inertia tensor): its largest
    magnitude."""
    return max((abs(float(v)) for v in values), default=0.0)


def element(
    parent: ET.Element | None, tag: str, text: str | None = None, **attributes: str
) -> ET.Element:
    """A new element (a child of ``parent`` when given) with string attributes and text."""
    node = ET.Element(tag, attributes) if parent is None else ET.SubElement(parent, tag, attributes)
    if text is not None:
        node.text = text
    return node


def write(root: ET.Element, path: Path) -> None:
    """Write indented XML.  ElementTree indents and serializes recursively, one call per level:
    a long chain written as nested bodies (MJCF) is given the room its depth needs."""
    tree = ET.ElementTree(root)
    needed = 4 * _depth(root) + 200
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, needed))
    try:
        ET.indent(tree, space="  ")
        tree.write(path, encoding="utf-8", xml_declaration=True)
    finally:
        sys.setrecursionlimit(limit)


def _depth(root: ET.Element) -> int:
    """How deeply elements nest below ``root``, counted without recursion."""
    deepest, stack = 0, [(root, 1)]
    while stack:
        node, level = stack.pop()
        deepest = max(deepest, level)
        stack.extend((child, level + 1) for child in node)
    return deepest
