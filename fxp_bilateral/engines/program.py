"""The controller lowered to the tables of the compiled engines (:mod:`.vm`).

* the **instruction table**, from the graph: one instruction per operation node, in graph
  order: ``(opcode, dst, a, b, row)`` (columns :class:`~.vm.Ins`) with node indices ``dst,
  a, b`` into the value vector ``V`` (one slot per graph node) and ``row`` the node's row in
  the per-cell table (its index among the quantized nodes, the order of the overflow flags).
  Registers are slots of ``V`` that take their source's value at the end of each step;
  constants are slots written once;
* the **per-cell table** (columns :class:`~.vm.Col`): for a fixed-point design, the netlist's
  primitive steps of every cell as integers (:func:`fixed_table`); for the float reference,
  only the output codes' rounding (:func:`float_table`).

One compiled kernel serves every graph, every parameter set and every fixed-point design (no
per-design compilation).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..model.graph import Graph, Op
from ..netlist.netlist import Cell, Netlist
from ..netlist.steps import ShiftLeft, ShiftRight, Wrap
from .vm import N_COLS, Code, Col

#: opcodes of the operations
OPCODE: dict[Op, Code] = {Op.ADD: Code.ADD, Op.SUB: Code.SUB, Op.MUL: Code.MUL,
                          Op.NEG: Code.NEG, Op.CLAMP: Code.CLAMP}


def cell_row(c: Cell) -> list[int]:
    """The per-cell table row of a netlist cell: its primitive steps as integers."""
    row = [0] * N_COLS
    row[Col.SA] = c.operands[0].shift
    row[Col.SB] = c.operands[1].shift if len(c.operands) > 1 else 0
    if c.bias is not None:
        row[Col.BIAS] = c.bias.const
        row[Col.ODD] = 0 if c.bias.odd_bit is None else 1
    r = c.rounding
    row[Col.SH] = r.n if isinstance(r, ShiftRight) else -r.n if isinstance(r, ShiftLeft) else 0
    if c.check is not None:
        row[Col.CHECK] = 1
        row[Col.LO], row[Col.HI] = c.check.lo, c.check.hi
        row[Col.WRAP] = 1 if isinstance(c.fit, Wrap) else 0
    return row


def fixed_table(nl: Netlist) -> np.ndarray:
    """(n_cells, N_COLS) per-cell table of the bit-accurate engine (flag order)."""
    rows = [cell_row(c) for c in nl.cells]
    return np.array(rows, dtype=np.int64 if nl.fits_int64 else object).reshape(-1, N_COLS)


def const_row(nl: Netlist) -> np.ndarray:
    """The constants' raw integers in graph order (the engine's constant slots)."""
    vals = [k.raw for k in nl.consts]
    return np.array(vals, dtype=np.int64 if nl.fits_int64 else object)


def float_table(graph: Graph) -> np.ndarray:
    """Per-cell table of the float reference: only the output codes quantize, half up and
    saturated to the code range (``FQ`` marks them, ``LO``/``HI`` the range)."""
    rows = []
    for n in graph.quantized:
        row = [0] * N_COLS
        if n.io is not None and n.io.float_quantize:
            half = 2 ** (n.io.bits - 1)
            row[Col.FQ], row[Col.LO], row[Col.HI] = 1, -half, half - 1
        rows.append(row)
    return np.array(rows, dtype=np.int64).reshape(-1, N_COLS)


@dataclass(frozen=True)
class Program:
    """The instruction table, register updates and I/O slots of a graph."""

    graph: Graph

    @cached_property
    def instructions(self) -> np.ndarray:
        g = self.graph
        qidx = {n.name: j for j, n in enumerate(g.quantized)}
        rows = []
        for n in g:
            if n.op is Op.DELAY and n.prime:
                rows.append((Code.PRIME, g.index(n.name), g.index(n.args[0]), 0, -1))
            elif n.quantizes:
                a = g.index(n.args[0])
                b = g.index(n.args[1]) if len(n.args) > 1 else 0
                rows.append((OPCODE[n.op], g.index(n.name), a, b, qidx[n.name]))
        return np.array(rows, dtype=np.int64).reshape(-1, 5)

    @cached_property
    def updates(self) -> np.ndarray:
        """(n_registers, 2): register slot, source slot."""
        g = self.graph
        rows = [(g.index(d.name), g.index(d.args[0])) for d in g.delays]
        return np.array(rows, dtype=np.int64).reshape(-1, 2)

    @cached_property
    def io(self) -> np.ndarray:
        """Slots of the inputs, then the outputs, in graph order (the closed loop binds the
        teleoperator's master and slave positions to inputs 0, 1 and forces to outputs 0, 1)."""
        g = self.graph
        ins = [g.index(n.name) for n in g.inputs]
        outs = [g.index(o) for o in g.outputs]
        return np.array(ins + outs, dtype=np.int64)

    @cached_property
    def const_slots(self) -> np.ndarray:
        return np.array([self.graph.index(n.name) for n in self.graph.consts], dtype=np.int64)
