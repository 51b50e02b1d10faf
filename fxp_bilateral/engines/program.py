"""The controller lowered to the tables of the compiled engines (:mod:`.vm`).

* the **instruction table**, from the graph: one instruction per operation node, in graph
  order (columns :class:`~.vm.Ins`): the opcode, node indices into the value vector ``V``
  (one slot per graph node) of the result and the operands, the node's row in the per-cell
  table (its index among the operation nodes), its overflow flag (its index among the
  quantized nodes; −1 for a Boolean) and, for a table read, where the table's entries start
  in the ROM vector and how many there are.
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

from ..model.graph import SOURCES, TABLE_READS, Graph, Node, Op
from ..netlist.netlist import Cell, Logic, Netlist
from ..netlist.steps import Wrap
from .vm import N_COLS, N_INS, Code, Col

#: opcodes of the operations
OPCODE: dict[Op, Code] = {op: Code[op.name] for op in Op if op not in SOURCES}


def cell_row(c: Cell | Logic) -> list[int]:
    """The per-cell table row of a netlist cell: its operands' alignment, its primitive
    steps (or, for a table read, its index word) as integers."""
    row = [0] * N_COLS
    for col, o in zip((Col.SA, Col.SB, Col.SC), c.operands, strict=False):
        row[col] = o.shift
    if isinstance(c, Logic):
        return row
    if c.index is not None:
        row[Col.TF], row[Col.TL] = c.index.frac, c.index.lim
    if c.bias is not None:
        row[Col.BIAS] = c.bias.const
        row[Col.ODD] = 0 if c.bias.odd_bit is None else 1
    row[Col.SH] = c.q.shift
    if c.check is not None:
        row[Col.CHECK] = 1
        row[Col.LO], row[Col.HI] = c.check.lo, c.check.hi
        row[Col.WRAP] = 1 if isinstance(c.fit, Wrap) else 0
    return row


def fixed_table(nl: Netlist) -> np.ndarray:
    """(n_operations, N_COLS) per-cell table of the bit-accurate engine, one row per cell
    (quantizing or Boolean) in evaluation order."""
    rows = [cell_row(c) for c in nl.computing]
    return np.array(rows, dtype=np.int64 if nl.fits_int64 else object).reshape(-1, N_COLS)


def const_row(nl: Netlist) -> np.ndarray:
    """The constants' raw integers in graph order (the engine's constant slots)."""
    vals = [k.raw for k in nl.consts]
    return np.array(vals, dtype=np.int64 if nl.fits_int64 else object)


def rom_row(nl: Netlist) -> np.ndarray:
    """The tables' raw entries and steps, table after table (``Ins.TAB`` offsets)."""
    vals = [v for t in nl.tables for v in (*t.raws, *t.deltas)]
    return np.array(vals or [0], dtype=np.int64 if nl.fits_int64 else object)


def float_rom_row(graph: Graph) -> np.ndarray:
    """The tables' exact entries and their steps (float64), as :func:`rom_row`."""
    vals = []
    for n in graph.tables:
        assert n.table is not None
        vals += [*n.table, *(n.table[i + 1] - n.table[i] for i in range(len(n.table) - 1))]
    return np.array(vals or [0.0], dtype=np.float64)


def operations(graph: Graph) -> list[Node]:
    """The operation nodes (every node but inputs, constants, tables and registers): one row
    each in the per-cell table, in graph order."""
    return [n for n in graph if n.op not in SOURCES]


def float_table(graph: Graph) -> np.ndarray:
    """Per-cell table of the float reference: only the output codes quantize, half up and
    saturated to the code range (``FQ`` marks them, ``LO``/``HI`` the range)."""
    rows = []
    for n in operations(graph):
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
        flag = {n.name: j for j, n in enumerate(g.quantized)}
        row = {n.name: j for j, n in enumerate(operations(g))}
        offset, tab = 0, {}
        for n in g.tables:
            assert n.table is not None
            tab[n.name] = (offset, len(n.table))
            offset += 2 * len(n.table) - 1
        rows = []
        for n in g:
            if n.op is Op.DELAY and n.prime:
                rows.append((Code.PRIME, g.index(n.name), g.index(n.args[0]), 0, 0, -1, -1,
                             0, 0))
            elif n.op not in SOURCES:
                slots = [g.index(a) for a in n.args] + [0, 0]
                off, count = tab.get(n.args[1], (0, 0)) if n.op in TABLE_READS else (0, 0)
                rows.append((OPCODE[n.op], g.index(n.name), slots[0], slots[1], slots[2],
                             row[n.name], flag.get(n.name, -1), off, count))
        return np.array(rows, dtype=np.int64).reshape(-1, N_INS)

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
