"""Where the fixed-point controller and the float reference part, node by node.

Both controllers are fed the same ADC codes — the fixed-point closed loop's — each from its
own reset (open loop, as the force comparison): at every step every node of the one is
compared with the same node of the other (:func:`~fxp_bilateral.engines.sim.diff_nodes`).

* a **split** is the first step at which a decision differs: a Boolean node (a comparison,
  AND/OR/NOT, or a register of one: a dead zone, a contact flag or a switching condition
  decided the other way) or the segment a table on breakpoints chose; it is named with the
  node's operands on both sides;
* the **node table** gives every number node's largest difference in its own LSB over the
  run (and as a share of the largest magnitude the float node reaches), worst first.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..fixedpoint.design import Design
from ..model.graph import COMPARE, Graph
from .sim import FloatController, RunResult, diff_nodes, real_values, record_nodes

#: node rows the text gives (every node is in the JSON)
TEXT_ROWS = 10


@dataclass(frozen=True)
class Operand:
    """One operand of a split node at the split step: its real value on both sides."""

    name: str
    fixed: float
    float: float


@dataclass(frozen=True)
class Split:
    """The first step of a run at which a Boolean node differs between fixed and float."""

    scenario: str
    axis: int
    node: str
    op: str  #: the node's operation (lt, ge, and, …)
    step: int  #: the control period k (0 = the first)
    t: float  #: k·Ts [s]
    fixed: bool | int  #: the node's value in the fixed-point controller (a segment: its index)
    float: bool | int  #: … and in the float reference
    operands: tuple[Operand, ...]
    steps: int  #: how many steps of the run the node differs in

    def line(self, several_axes: bool = False) -> str:
        where = self.scenario + (f" axis {self.axis}" if several_axes else "")
        names = [o.name for o in self.operands]
        expr = (f" {_SYMBOL[self.op]} ".join(names) if self.op in _SYMBOL
                else f"{self.op}({', '.join(names)})")

        def side(v: bool | int, attr: str) -> str:
            vals = ", ".join(f"{o.name} = {getattr(o, attr):.9g}" for o in self.operands)
            return f"{str(v).lower() if isinstance(v, bool) else v} in {attr} ({vals})"
        return (f"fixed and float first part at {where} step {self.step} "
                f"(t = {self.t * 1e3:.3f} ms): {self.node} = {expr} is "
                f"{side(self.fixed, 'fixed')}, {side(self.float, 'float')}; they differ in "
                f"{self.steps} steps")

    def to_json(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "axis": self.axis, "node": self.node,
                "op": self.op, "step": self.step, "t_s": round(self.t, 9),
                "fixed": self.fixed, "float": self.float, "steps_differing": self.steps,
                "operands": [{"name": o.name, "fixed": o.fixed, "float": o.float}
                             for o in self.operands]}


_SYMBOL = {"lt": "<", "le": "<=", "gt": ">", "ge": ">=", "eq": "==", "ne": "!="}


@dataclass(frozen=True)
class NodeRow:
    """A number node's largest fixed-vs-float difference over the runs."""

    node: str
    lsb: float  #: the node's LSB in the design
    diff_max_lsb: float  #: the largest |fixed − float| in that LSB
    share: float  #: … over the largest |float value| of the node (0 when it is 0)
    scenario: str  #: where it occurs
    axis: int
    step: int

    def to_json(self) -> dict[str, Any]:
        return {"node": self.node, "lsb": self.lsb, "diff_max_lsb": round(self.diff_max_lsb, 6),
                "of_range": round(self.share, 9), "scenario": self.scenario,
                "axis": self.axis, "step": self.step}


@dataclass(frozen=True)
class Divergence:
    """The fixed-point runs of a design against the float reference node by node."""

    splits: tuple[Split, ...]  #: per run with a split, in run order
    nodes: tuple[NodeRow, ...]  #: every number node, worst first
    several_axes: bool = False
    decisions: int = 0  #: the controller's decision nodes (Booleans, table segments)

    @property
    def first(self) -> Split | None:
        """The earliest split over the runs (by time; ties: run order)."""
        return min(self.splits, key=lambda s: s.step) if self.splits else None

    def lines(self, rows: int = TEXT_ROWS) -> list[str]:
        """The first split (or that no decision differs, or that there is none) and the
        worst ``rows`` nodes."""
        from ..textable import table

        f = self.first
        out = [f.line(self.several_axes) if f is not None else
               "fixed and float never part: every decision (Boolean node, table segment) "
               "agrees at every step" if self.decisions else
               "fixed and float: the controller makes no decision (no Boolean node, no table "
               "on breakpoints) to part on"]
        body = [("node", "max diff", "of range", "at"), ("", "[its LSB]", "", "")]
        for r in self.nodes[:rows]:
            where = r.scenario + (f" axis {r.axis}" if self.several_axes else "")
            body.append((r.node, f"{r.diff_max_lsb:.4g}", f"{r.share:.2e}",
                         f"{where} step {r.step}"))
        if len(body) > 2:
            out.append(f"largest node differences, fixed vs float on the same ADC codes "
                       f"(worst {min(rows, len(self.nodes))} of {len(self.nodes)}):")
            out += table(body, "lrrl")
        return out

    def to_json(self) -> dict[str, Any]:
        f = self.first
        return {"first_split": None if f is None else f.to_json(),
                "splits": [s.to_json() for s in self.splits],
                "nodes": [r.to_json() for r in self.nodes]}


def divergence(design: Design, float_model: FloatController, runs: Sequence[RunResult]
               ) -> Divergence:
    """Compare the design's closed-loop runs (recorded) with the float reference fed the
    same ADC codes."""
    g = design.graph
    codes = [r.codes for r in runs]
    assert all(c is not None for c in codes)
    d = diff_nodes(design, float_model, codes,  # type: ignore[arg-type]
                   axes=[r.axis for r in runs])
    splits = [s for b, r in enumerate(runs)
              if (s := _split(design, float_model, g, r, d.first_split[b], d.split_steps[b]))]
    rows = []
    for j, n in enumerate(g):
        if d.diff_at[:, j].max() < 0:
            continue
        b = int(np.argmax(d.diff_max_lsb[:, j]))
        lsb = float(design.fx(n.name).lsb)
        dm = float(d.diff_max_lsb[b, j])
        peak = float(d.float_peak[:, j].max())
        rows.append(NodeRow(n.name, lsb, dm, dm * lsb / peak if peak > 0 else 0.0,
                            runs[b].name, runs[b].axis, int(d.diff_at[b, j])))
    rows.sort(key=lambda r: (-r.diff_max_lsb, r.node))
    return Divergence(tuple(splits), tuple(rows), len({r.axis for r in runs}) > 1,
                      sum(g.is_decision(n.name) for n in g))


def _split(design: Design, float_model: FloatController, g: Graph, r: RunResult,
           first: np.ndarray, counts: np.ndarray) -> Split | None:
    """The run's earliest differing Boolean (ties: a comparison, then graph order), with its
    operands at that step replayed on both sides."""
    hit = [(int(first[j]), n.op not in COMPARE, j) for j, n in enumerate(g) if first[j] >= 0]
    # ties at one step: a comparison first, then the graph's order (operands before users)
    if not hit:
        return None
    k, _, j = min(hit)
    node = g.nodes[j]
    tables = {t.name for t in g.tables}
    args = [a for a in node.args if a not in tables]  # a segment's breakpoints: its table
    assert r.codes is not None
    head = [r.codes[: k + 1]]
    want = [node.name, *args]
    ax = [r.axis]
    fx = real_values(design, want, record_nodes(design, head, want, ax)[0][-1:])[0]
    fl = record_nodes(float_model, head, want, ax)[0][-1]
    ops = tuple(Operand(a, float(fx[i + 1]), float(fl[i + 1])) for i, a in enumerate(args))
    if g.is_boolean(node.name):
        vx: bool | int = bool(fx[0])
        vf: bool | int = bool(fl[0] != 0.0)
    else:  # a segment index
        vx, vf = int(fx[0]), int(fl[0])
    return Split(r.name, r.axis, node.name, node.op.value, k, k * r.run.params.controller.Ts,
                 vx, vf, ops, int(counts[j]))
