"""ROS 2 message definition text (``ros2msg``): the schema a recording stores for a type
(``rosbag2_format``) and the Foxglove bridge serves for a channel or a service.

The full definition of a type is its ``.msg`` text followed, for every type it uses
(recursively), by a separator line of 80 ``=``, a line ``MSG: package/Type`` and that type's
text. The ``.msg`` and ``.srv`` files come from the ament index
(``share/<package>/msg/<Type>.msg``). A type's class is ``message_types``.
"""
from __future__ import annotations

import functools
import pathlib
import re

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

__all__ = ["definition_file", "message_text", "full_definition", "definition_with_dependencies",
           "starts_with_stamp", "definition_fields"]

_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string", "wstring"}
_SEPARATOR = "=" * 80


def _normalise(type_name: str) -> str:
    """``pkg/msg/Type`` -> ``pkg/Type``."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return f"{parts[0]}/{parts[2]}"
    if len(parts) != 2:
        raise ValueError(f"not a message type: {type_name!r}")
    return type_name


def definition_file(package: str, kind: str, name: str) -> pathlib.Path:
    """``share/<package>/<kind>/<name>.<kind>`` from the ament index (``kind``: msg, srv)."""
    try:
        share = pathlib.Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise ValueError(f"{kind} package {package!r} is not in the ament index") from None
    path = share / kind / f"{name}.{kind}"
    if not path.is_file():
        raise ValueError(f"no definition {path}")
    return path


@functools.lru_cache(maxsize=None)
def message_text(type_name: str) -> str:
    """The ``.msg`` text of ``pkg/Type`` or ``pkg/msg/Type``."""
    package, name = _normalise(type_name).split("/")
    return definition_file(package, "msg", name).read_text()


def _field_lines(text: str):
    """``(type, name)`` of every field of a ``.msg`` text; constants (``uint8 X=1``) excluded."""
    for line in text.splitlines():
        fields = line.split("#", 1)[0].split()
        if len(fields) >= 2 and "=" not in fields[0] and "=" not in fields[1]:
            yield fields[0], fields[1]


def _field_types(text: str, package: str) -> list[str]:
    """The non-primitive field types of a ``.msg`` text, as ``pkg/Type``, in field order."""
    types = []
    for type_text, _ in _field_lines(text):
        base = re.sub(r"(\[[^\]]*\])$", "", type_text)
        base = re.sub(r"<=\d+$", "", base)
        if base in _PRIMITIVES:
            continue
        if base == "Header":
            base = "std_msgs/Header"
        elif "/" not in base:
            base = f"{package}/{base}"
        types.append(_normalise(base))
    return types


@functools.lru_cache(maxsize=None)
def full_definition(type_name: str) -> str:
    """The rosbag2-style definition text with every dependency appended once."""
    root = _normalise(type_name)
    return definition_with_dependencies(message_text(root), root.split("/")[0], root)


def definition_with_dependencies(text: str, package: str, root: str = "") -> str:
    """``text`` (a ``.msg`` text, or one side of a ``.srv`` of ``package``) with every type it
    uses appended once, after a separator and its ``MSG:`` line."""
    parts = [text.rstrip("\n")]
    seen = {root}
    queue = _field_types(text, package)
    while queue:
        dependency = queue.pop(0)
        if dependency in seen:
            continue
        seen.add(dependency)
        text = message_text(dependency)
        parts.append(f"{_SEPARATOR}\nMSG: {dependency}\n{text.rstrip(chr(10))}")
        queue.extend(_field_types(text, dependency.split("/")[0]))
    return "\n".join(parts) + "\n"


def definition_fields(definition: str) -> dict[str, tuple[tuple[str, str], ...]]:
    """The fields of each type of a full definition text, ``(type, name)`` as written, in
    order, constants excluded: the root type under ``""``, each dependency under the
    ``pkg/Type`` of its ``MSG:`` line."""
    sections = {}
    for i, section in enumerate(definition.split(_SEPARATOR)):
        key = ""
        if i:
            header, _, section = section.lstrip("\n").partition("\n")
            key = header.removeprefix("MSG:").strip()
        sections[key] = tuple(_field_lines(section))
    return sections


@functools.lru_cache(maxsize=None)
def starts_with_stamp(type_name: str) -> bool:
    """Whether the type's first field is a ``std_msgs/Header`` or a ``builtin_interfaces/Time``,
    so that its CDR bytes 4..12 are a time stamp (``int32 sec``, ``uint32 nanosec``)."""
    root = _normalise(type_name)
    first = next(_field_lines(message_text(root)), None)
    if first is None:
        return False
    return _field_types(" ".join(first), root.split("/")[0])[:1] in (
        ["std_msgs/Header"], ["builtin_interfaces/Time"])
