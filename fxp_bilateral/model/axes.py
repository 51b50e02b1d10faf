"""One controller graph for every axis of a device (``[axes] n``): the graphs a controller
builds from each axis's parameters merged into one, where a constant that differs between
the axes becomes a per-axis constant (:attr:`~.graph.Node.axis_values`: a small ROM indexed
by the axis in hardware, an array indexed by the axis in C and HLS C++).

Everything else — the operations, their operands, the tables, the I/O — must be the same on
every axis: one datapath computes them all."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from .graph import Graph, Node, Op


class AxisMismatch(ValueError):
    """The graphs of two axes differ in more than a constant's value (the message names the
    node and what differs)."""


def at_axis(g: Graph, k: int) -> Graph:
    """The graph on axis ``k``: every per-axis constant its value there (no per-axis
    constant left); ``g`` itself when none is per axis."""
    per = g.per_axis
    if not per:
        return g
    n = len(per[0].axis_values or ())
    if not 0 <= k < n:
        raise IndexError(f"axis {k}: the graph's constants have values for axes 0 .. {n - 1}")
    nodes = tuple(x if x.axis_values is None else
                  dataclasses.replace(x, value=x.axis_values[k], axis_values=None) for x in g)
    return Graph(nodes, g.outputs, g.estimates, g.title)


def merge_axes(graphs: Sequence[Graph]) -> Graph:
    """The one graph of the axes' ``graphs`` (axis 0 first): axis 0's, with every constant
    whose value differs carrying the value of every axis. One graph, or graphs equal on every
    axis: axis 0's graph itself."""
    g0 = graphs[0]
    if all(g == g0 for g in graphs[1:]):
        return g0
    for k, g in enumerate(graphs[1:], start=1):
        _same_structure(g0, g, k)
    nodes = []
    for i, n in enumerate(g0.nodes):
        vals = tuple(g.nodes[i].value for g in graphs)
        if n.op is Op.CONST and any(v != vals[0] for v in vals[1:]):
            n = dataclasses.replace(n, axis_values=tuple(float(v or 0.0) for v in vals))
        nodes.append(n)
    return Graph(tuple(nodes), g0.outputs, g0.estimates, g0.title)


def _same_structure(g0: Graph, g: Graph, k: int) -> None:
    if len(g) != len(g0) or [n.name for n in g] != [n.name for n in g0]:
        extra = sorted({n.name for n in g} ^ {n.name for n in g0})
        raise AxisMismatch(f"axis {k}'s controller has other nodes than axis 0's"
                           + (f" ({', '.join(extra[:4])})" if extra else " (their order)"))
    if g.outputs != g0.outputs or g.estimates != g0.estimates:
        raise AxisMismatch(f"axis {k}'s controller has other outputs than axis 0's")
    for a, b in zip(g0, g, strict=True):
        if a == b:
            continue
        if a.op is Op.CONST and dataclasses.replace(b, value=a.value) == a:
            continue  # a per-axis constant
        what = _difference(a, b)
        raise AxisMismatch(f"axis {k}'s controller differs from axis 0's at node {a.name} "
                           f"({what}): only a constant's value may differ between the axes")


def _difference(a: Node, b: Node) -> str:
    for f in dataclasses.fields(Node):
        if getattr(a, f.name) != getattr(b, f.name):
            return ("its table's entries" if f.name == "table" else
                    f"its {f.name}" if f.name != "value" else "its value")
    return "?"
