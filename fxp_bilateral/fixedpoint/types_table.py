"""A design as a ``[types]`` table: every node's type (and its modes where they differ from
the table's defaults), independent of the ranges it was derived from."""

from __future__ import annotations

from typing import Any

from ..model.graph import Op
from .design import Design


def explicit_types(d: Design, base: dict[str, Any]) -> dict[str, Any]:
    """A [types] table naming every node's type (modes where they differ from ``base``'s
    defaults): the design as a config, independent of the ranges."""
    default = dict(base.get("default", {}))
    nodes: dict[str, Any] = {}
    for n in d.graph:
        if not d.typed(n.name) or n.op is Op.INPUT or n.io is not None:
            continue
        t = d.types[n.name]
        if n.op in (Op.CONST, Op.TABLE):
            nodes[n.name] = str(t.fx)
            continue
        entry: dict[str, Any] = {"type": str(t.fx)}
        if t.rnd.value != default.get("round", "half-even"):
            entry["round"] = t.rnd.value
        if t.ovf.value != default.get("overflow", "saturate"):
            entry["overflow"] = t.ovf.value
        nodes[n.name] = entry if len(entry) > 1 else entry["type"]
    out: dict[str, Any] = {}
    if default:
        out["default"] = default
    io_modes = {}
    for o in d.graph.outputs:
        t = d.types[o]
        e = {}
        if t.rnd.value != default.get("round", "half-even"):
            e["round"] = t.rnd.value
        if t.ovf.value != default.get("overflow", "saturate"):
            e["overflow"] = t.ovf.value
        if e:
            io_modes[o] = e
    nodes.update(io_modes)
    out["nodes"] = nodes
    return out
