"""Read ``mechanism.yaml`` (and other YAML inputs) safely, with line numbers in every error.

Only plain YAML is accepted: a tag that would construct a Python object or run code is reported
as an error and never executed.  Duplicate keys, which PyYAML silently overwrites, and keys that
are lists or mappings are errors too; merge keys (``<<: *defaults``) are standard and resolved.
Numbers are YAML 1.1's plus exponent forms without a point or a signed exponent (``2e-06``,
``1E3``): ``1_000``, ``.5``, ``-0.``, ``1.5e+3`` and ``.inf``/``.nan`` (refused where a finite
number is meant) as YAML 1.1 reads them.
Inputs are bounded: alias bombs and thousands of nesting levels are refused with a message.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from cad2sim.ground import files
from cad2sim.ground.errors import Problem
from cad2sim.ground.text import shown

MAX_DIGITS = 400  # of an integer: far beyond any float, far below Python's int() limit
MAX_VALUES = 100_000  # values a YAML input may expand to beyond its own size (an alias bomb: 1e9)


class _StrictLoader(yaml.SafeLoader):
    """A SafeLoader that rejects duplicate mapping keys."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # resolved below; the mapping's own keys override what it merges
            if not isinstance(key_node, yaml.ScalarNode):
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    "mapping keys must be plain values (numbers, names, 'i-j'), not lists or "
                    "mappings",
                    key_node.start_mark,
                )
            key = self.construct_object(key_node, deep=True)  # type: ignore[no-untyped-call]
            line = key_node.start_mark.line + 1
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"key {shown(key)} given twice (first on line {seen[key]})",
                    key_node.start_mark,
                )
            seen[key] = line
        self.flatten_mapping(node)  # merge keys (<<: *defaults) are standard YAML
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        """An integer; one of thousands of digits is refused before Python's int() is."""
        digits = sum(c.isdigit() for c in str(node.value))
        if digits > MAX_DIGITS:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"an integer of {digits} digits is too large for a number",
                node.start_mark,
            )
        return super().construct_yaml_int(node)  # type: ignore[no-untyped-call]


# YAML 1.1 (PyYAML) reads a float only with a decimal point and a signed exponent: 2e-06 and 1E3,
# as mass tools and other programs write them, would be strings.  They are numbers here too.
_EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")
_StrictLoader.add_constructor("tag:yaml.org,2002:int", _StrictLoader.construct_yaml_int)
_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789.")
)


def read_yaml(path: Path, label: str) -> tuple[Any, list[Problem]]:
    """Parse a YAML file of a model folder (it must resolve inside its folder); on failure
    return ``None`` and a problem with the line number."""
    try:
        text = files.read_text(path, inside=path.parent)
    except files.UnreadableFileError as error:
        return None, [Problem(label, "", str(error))]
    except (OSError, UnicodeDecodeError) as error:
        return None, [Problem(label, "", f"cannot be read: {error}")]
    try:
        data = yaml.load(text, Loader=_StrictLoader)
    except RecursionError:
        return None, [Problem(label, "", "nested too deeply to read (thousands of levels)")]
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        message = (error.problem or str(error)).strip()
        if "could not determine a constructor" in message:
            message = f"{message}; tags that build Python objects are not allowed"
        return None, [Problem(label, where, f"malformed YAML: {message}")]
    except yaml.YAMLError as error:
        return None, [Problem(label, "", f"malformed YAML: {shown(str(error))}")]
    if data is None:
        return None, [Problem(label, "", "is empty")]
    # the work a reader does, measured against the file's own size: every value takes at least
    # a character of text unless an alias (&/*) repeats it, so a file of 10 000 joints is read
    # and a 1 kB file that aliases itself into 1e9 values is not
    limit = max(MAX_VALUES, len(text))
    if _expands_beyond(data, limit):
        return None, [
            Problem(
                label,
                "",
                f"expands to more than {limit} values through its aliases (&/*), more than its "
                f"{len(text)} characters hold: not a mechanism spec (an alias bomb?)",
            )
        ]
    return data, []


def _expands_beyond(data: object, limit: int) -> bool:
    """Whether ``data`` holds more than ``limit`` values, counting a shared (aliased) value each
    time it occurs, as a reader walking it would; stops as soon as it knows."""
    count, stack = 0, [data]
    while stack:
        value = stack.pop()
        count += 1
        if count > limit:
            return True
        if isinstance(value, dict):
            stack.extend(value.keys())
            stack.extend(value.values())
        elif isinstance(value, list | tuple):
            stack.extend(value)
    return False
