"""The controller graph lowered to a flat instruction table for the compiled engines.

One instruction per operation node, in graph order: ``(opcode, dst, a, b, j)`` with node
indices ``dst, a, b`` into the value vector ``V`` (one slot per graph node) and ``j`` the
node's row in the per-node parameter table (its index among the quantized nodes, the order of
the overflow flags, SPEC §6). Registers are slots of ``V`` that take their source's value at
the end of each step; constants are slots written once. The engines in
:mod:`fxp_bilateral.engines.vm` interpret this table inside compiled code, so one compiled
kernel serves every graph, every parameter set and every fixed-point design (no per-design
compilation, SPEC §10).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..fixedpoint.fxtype import Overflow, Round
from ..model.graph import Graph, Op
from ..netlist.netlist import Netlist

#: opcodes of the instruction table (see vm.py)
OPCODE: dict[Op, int] = {Op.ADD: 0, Op.SUB: 1, Op.MUL: 2, Op.NEG: 3, Op.CLAMP: 4}
OP_PRIME = 5  #: a primed register on the first step: V[dst] = V[a]

#: columns of the per-node parameter table T: operand alignment shifts, rounding shift,
#: raw range, rounding mode (0 truncate, 1 half-up, 2 half-even), overflow mode (0 sat, 1 wrap)
TYPE_FIELDS = ("sa", "sb", "sh", "lo", "hi", "rm", "om")
ROUND_CODE = {Round.TRUNCATE: 0, Round.HALF_UP: 1, Round.HALF_EVEN: 2}
OVF_CODE = {Overflow.SATURATE: 0, Overflow.WRAP: 1}


def fixed_table(nl: Netlist) -> np.ndarray:
    """(n_cells, 7) parameter table of the bit-accurate engine, read from the netlist's cells
    (flag order): operand shifts, rounding shift, raw range, rounding and overflow modes."""
    rows = []
    for c in nl.cells:
        sb = c.operands[1].shift if len(c.operands) > 1 else 0
        rows.append([c.operands[0].shift, sb, c.shift, c.lo, c.hi, ROUND_CODE[c.rnd],
                     OVF_CODE[c.ovf]])
    return np.array(rows, dtype=np.int64 if nl.fits_int64 else object).reshape(-1, 7)


def const_row(nl: Netlist) -> np.ndarray:
    """The constants' raw integers in graph order (the engine's constant slots)."""
    vals = [k.raw for k in nl.consts]
    return np.array(vals, dtype=np.int64 if nl.fits_int64 else object)


@dataclass(frozen=True)
class Program:
    graph: Graph

    @cached_property
    def instructions(self) -> np.ndarray:
        g = self.graph
        qidx = {n.name: j for j, n in enumerate(g.quantized)}
        rows = []
        for n in g:
            if n.op is Op.DELAY and n.prime:
                rows.append((OP_PRIME, g.index(n.name), g.index(n.args[0]), 0, -1))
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

    def float_table(self) -> np.ndarray:
        """Parameter table of the float reference: only the I/O outputs quantize, half up and
        saturated to the code range (SPEC §2 step 9): rm = 1 marks them, lo/hi the range."""
        rows = []
        for n in self.graph.quantized:
            if n.io is not None and n.io.float_quantize:
                half = 2 ** (n.io.bits - 1)
                rows.append((0, 0, 0, -half, half - 1, 1, 0))
            else:
                rows.append((0, 0, 0, 0, 0, 0, 0))
        return np.array(rows, dtype=np.int64).reshape(-1, 7)
