"""ROS 2 messages of a rosbags typestore built from the fields given, the others at their zero value.

rosbags' message classes are dataclasses whose every field is required; a Marker has 19.
:func:`default_message` fills what is not given as ROS 2 does for a message it default-constructs:
numbers 0, strings empty, sequences empty, fixed arrays of zeros, nested messages at their defaults.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["default_message"]


def default_message(store: Any, msgtype: str, values: dict[str, Any]) -> Any:
    """A ``msgtype`` message of the typestore with ``values`` and every other field at zero
    (numbers 0, strings empty, sequences empty, nested messages at their defaults)."""
    cls = store.types[msgtype]
    _, fields = store.fielddefs[msgtype]
    arguments = {}
    for name, (node, detail) in fields:
        if name in values:
            arguments[name] = values[name]
        else:
            arguments[name] = _zero(store, node, detail)
    return cls(**arguments)


_NUMPY_TYPES = {
    "bool": np.bool_,
    "int8": np.int8,
    "uint8": np.uint8,
    "byte": np.uint8,
    "char": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


def _zero(store: Any, node: Any, detail: Any) -> Any:
    """The zero value of a field of a rosbags field definition."""
    kind = getattr(node, "name", str(node))
    if kind == "BASE":
        base = detail[0]
        if base == "string":
            return ""
        if base == "bool":
            return False
        if base in ("float32", "float64"):
            return 0.0
        return 0
    if kind == "NAME":
        return default_message(store, detail, {})
    inner, length = detail
    inner_node, inner_detail = inner
    if getattr(inner_node, "name", "") == "BASE" and inner_detail[0] in _NUMPY_TYPES:
        return np.zeros(length if kind == "ARRAY" else 0, dtype=_NUMPY_TYPES[inner_detail[0]])
    if kind == "ARRAY":
        return [_zero(store, inner_node, inner_detail) for _ in range(length)]
    return []
