"""The controller lowered to the tables of the compiled engines (:mod:`.vm`).

* the **fixed-point program** (:func:`lower_programs`), from a design's netlist: its cell
  programs (:mod:`fxp_bilateral.netlist.ir`) as one instruction per primitive (columns
  :class:`~.vm.PIns`, opcodes :class:`~.vm.PCode`): an Align is no instruction (it sets the
  shift its reader aligns that operand by), the instruction that writes a cell's exact
  result also rounds and fits it (RoundTo, FitTo), a clamp's Report is one. The operands are
  slots of the value vector ``V``: one per graph node, then the programs' temporaries and
  literals (a literal is a slot of ``V0`` per design). Its per-instruction table (columns
  :class:`~.vm.PCol`) holds the design's shifts and quantization steps. Every design of a
  graph lowers to the same instructions (the lowering depends on the ops only), so one
  table interpreter or graph kernel serves every design;
* the **float program** (:func:`lower_float`), from the graph (the float reference computes
  the graph, not a netlist): its float programs (:mod:`fxp_bilateral.netlist.ir_float`, the
  same composite lowerings on float64 values) as one instruction per primitive (columns
  :class:`~.vm.Ins`, opcodes :class:`~.vm.Code`), the output codes' DAC model one of them;
* the register updates and the I/O slots, shared by both.

One compiled kernel serves every graph, every parameter set and every fixed-point design (no
per-design compilation).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import cached_property
from typing import assert_never

import numpy as np

from ..model.graph import Graph
from ..netlist import ir
from ..netlist.ir_float import FLOAT_OPS, FLit, FOp, FOut, FRef, FReport, FRom
from ..netlist.ir_float import programs as float_programs
from ..netlist.netlist import Netlist, Prime
from ..netlist.steps import Wrap
from .vm import N_INS, N_PCOLS, N_PINS, Code, PCode, PCol, PIns

_OPCODE = {ir.Add: PCode.ADD, ir.Sub: PCode.SUB, ir.Mul: PCode.MUL, ir.Neg: PCode.NEG,
           ir.Select: PCode.SELECT, ir.ShiftDown: PCode.SHR, ir.RomRead: PCode.ROM}
_COMPARE = {"<": PCode.LT, "<=": PCode.LE, ">": PCode.GT, ">=": PCode.GE, "==": PCode.EQ,
            "!=": PCode.NE}
_GATE = {"and": PCode.AND, "or": PCode.OR, "not": PCode.NOT}


@dataclass(frozen=True)
class Lowered:
    """A netlist's cell programs as the fixed-point engines read them: the instruction table
    (one row per primitive but Align, which aligns an operand, and RoundTo/FitTo, which the
    instruction writing the exact result does), its per-instruction table (the design's
    shifts and quantization steps), the literals' slots and values, the ROM vector, the
    number of value slots (the graph's nodes, then the temporaries and literals) and each
    instruction's cell (its index in ``nl.computing``, −1 for a Prime)."""

    instructions: np.ndarray
    table: np.ndarray
    lit_slots: tuple[int, ...]
    lit_values: tuple[int, ...]
    rom: tuple[int, ...]
    n_slots: int
    cells: tuple[int, ...]


_lowered: dict[int, tuple[weakref.ref[Netlist], Lowered]] = {}


def lower_programs(nl: Netlist, graph: Graph) -> Lowered:
    """The cell programs of ``nl`` (netlist/ir.py) as instructions over the value slots of
    ``graph``, its graph (module doc); lowered once per netlist object."""
    key = id(nl)
    hit = _lowered.get(key)
    if hit is not None and hit[0]() is nl:
        return hit[1]
    low = _lower_programs(nl, graph)
    _lowered[key] = (weakref.ref(nl, lambda _r: _lowered.pop(key, None)), low)
    return low


def _lower_programs(nl: Netlist, graph: Graph) -> Lowered:
    slot = {n.name: graph.index(n.name) for n in graph}
    nxt = len(graph)
    alias: dict[str, tuple[int, int]] = {}  # an Align's temporary: (source slot, shift)
    lits: list[tuple[int, int]] = []
    rom: list[int] = []
    rows: list[list[int]] = []
    T: list[list[int]] = []
    cells: list[int] = []
    index = {c.name: k for k, c in enumerate(nl.computing)}
    progs = {p.name: p for p in ir.programs(nl)}
    flags = {c.name: c.flag for c in nl.cells}

    def new_slot() -> int:
        nonlocal nxt
        nxt += 1
        return nxt - 1

    def ref(r: ir.Ref) -> tuple[int, int]:
        if isinstance(r, ir.Lit):
            s_ = new_slot()
            lits.append((s_, r.value))
            return s_, 0
        if isinstance(r, ir.Tmp):
            if r.name in alias:
                return alias[r.name]
            if r.name not in slot:
                slot[r.name] = new_slot()
            return slot[r.name], 0
        return slot[r.name], 0

    def dst(d: ir.Tmp | ir.Val) -> int:
        if d.name not in slot:
            slot[d.name] = new_slot()
        return slot[d.name]

    for st in nl.order:
        if isinstance(st, Prime):
            rows.append([PCode.PRIME, slot[st.register], slot[st.src], 0, 0, 0, -1, 0, 0])
            T.append([0] * N_PCOLS)
            cells.append(-1)
            continue
        writes: dict[str, int] = {}  # a temporary -> the instruction that writes it
        for p in progs[st.name].prims:
            match p:
                case ir.Align(dst=d, src=src, shift=sh):
                    s_, s0 = ref(src)
                    alias[d.name] = (s_, s0 + sh)
                    continue
                case ir.RoundTo(a=a, bias=bias):
                    assert isinstance(a, ir.Tmp) and a.name in writes
                    q = writes[a.name]
                    row, t = rows[q], T[q]
                    row[PIns.Q] = 1
                    if bias is not None:
                        t[PCol.BIAS] = bias.const
                        t[PCol.ODD] = 0 if bias.odd_bit is None else 1
                    t[PCol.SH] = p.shift
                    continue
                case ir.FitTo(dst=d, check=check, fit=fit):  # after its RoundTo: row q
                    row, t = rows[q], T[q]
                    row[PIns.DST] = slot[d.name]
                    row[PIns.FLAG] = flags[d.name]
                    if check is not None:
                        t[PCol.CHECK] = 1
                        t[PCol.LO], t[PCol.HI] = check.lo, check.hi
                        t[PCol.WRAP] = 1 if isinstance(fit, Wrap) else 0
                    continue
                case ir.Report(cond=c):
                    rows.append([PCode.REPORT, 0, ref(c)[0], 0, 0, len(T), -1, 0, 0])
                    T.append([0] * N_PCOLS)
                    cells.append(index[st.name])
                    continue
                case ir.Compare(op=cmp):
                    op, ops = _COMPARE[cmp], [p.a, p.b]
                case ir.Gate(op=g):
                    op, ops = _GATE[g], [p.a] if p.b is None else [p.a, p.b]
                case ir.Select():
                    op, ops = PCode.SELECT, [p.cond, p.a, p.b]
                case ir.RomRead():
                    op, ops = PCode.ROM, [p.index]
                case ir.Add() | ir.Sub() | ir.Mul():
                    op, ops = _OPCODE[type(p)], [p.a, p.b]
                case ir.Neg() | ir.ShiftDown():
                    op, ops = _OPCODE[type(p)], [p.a]
                case _:
                    assert_never(p)
            refs = [ref(r) for r in ops] + [(0, 0)] * (3 - len(ops))
            t = [0] * N_PCOLS
            t[PCol.SA], t[PCol.SB], t[PCol.SC] = refs[0][1], refs[1][1], refs[2][1]
            tab = 0
            if isinstance(p, ir.ShiftDown):
                t[PCol.K] = p.n
            if isinstance(p, ir.RomRead):
                tab = len(rom)
                rom += list(next(r for r in ir.roms(nl) if r.name == p.rom).words)
            d_ = dst(p.dst)
            writes[p.dst.name] = len(rows)
            rows.append([op, d_, refs[0][0], refs[1][0], refs[2][0], len(T), -1, tab, 0])
            T.append(t)
            cells.append(index[st.name])
    ins = np.array(rows, dtype=np.int64).reshape(-1, N_PINS)
    big = not nl.fits_int64
    table = np.array(T, dtype=object if big else np.int64).reshape(-1, N_PCOLS)
    return Lowered(ins, table, tuple(s_ for s_, _ in lits), tuple(v for _, v in lits),
                   tuple(rom), nxt, tuple(cells))


def const_row(nl: Netlist, axis: int = 0) -> np.ndarray:
    """The constants' raw integers on ``axis`` in graph order (the engine's constant
    slots)."""
    vals = [k.raw_at(axis) for k in nl.consts]
    return np.array(vals, dtype=np.int64 if nl.fits_int64 else object)


def float_rom_row(graph: Graph) -> np.ndarray:
    """The tables' exact entries and their steps (float64), as :func:`rom_row`."""
    vals = []
    for n in graph.tables:
        assert n.table is not None
        vals += [*n.table, *(n.table[i + 1] - n.table[i] for i in range(len(n.table) - 1))]
    return np.array(vals or [0.0], dtype=np.float64)


_FCODE = {"add": Code.ADD, "sub": Code.SUB, "mul": Code.MUL, "neg": Code.NEG,
          "select": Code.SELECT, "lt": Code.LT, "le": Code.LE, "gt": Code.GT, "ge": Code.GE,
          "eq": Code.EQ, "ne": Code.NE, "and": Code.AND, "or": Code.OR, "not": Code.NOT,
          "floor": Code.FLOOR}
assert set(_FCODE) == set(FLOAT_OPS)  # every float operation has an opcode


@dataclass(frozen=True)
class FloatLowered:
    """A graph's float programs (netlist/ir_float.py) as the float engines' instructions
    (columns :class:`~.vm.Ins`, opcodes :class:`~.vm.Code`): slots after the graph's nodes
    for the temporaries and the literals (their values in V0)."""

    instructions: np.ndarray
    lit_slots: tuple[int, ...]
    lit_values: tuple[float, ...]
    n_slots: int


def lower_float(graph: Graph) -> FloatLowered:
    """The float programs of ``graph``, in graph order, with its primed registers' Prime
    instructions where the graph holds them."""
    slot = {n.name: graph.index(n.name) for n in graph}
    nxt = len(graph)
    lits: list[tuple[int, float]] = []
    offset, tab = 0, {}
    for n in graph.tables:
        assert n.table is not None
        tab[n.name] = (offset, len(n.table))
        offset += 2 * len(n.table) - 1
    progs = dict(float_programs(graph))
    rows: list[list[int]] = []

    def ref(r: FRef) -> int:
        nonlocal nxt
        if isinstance(r, FLit):
            lits.append((nxt, r.value))
        elif r.name in slot:
            return slot[r.name]
        else:
            slot[r.name] = nxt
        nxt += 1
        return nxt - 1

    for n in graph:
        if n.prime:  # a primed register
            rows.append([Code.PRIME, slot[n.name], slot[n.args[0]], 0, 0, 0])
            continue
        for p in progs.get(n.name, ()):
            match p:
                case FOp(op=op, dst=d, args=args):
                    refs = [ref(x) for x in args] + [0] * (3 - len(args))
                    rows.append([_FCODE[op], ref(d), *refs, 0])
                case FRom(dst=d, table=t, steps=steps, index=i):
                    off, count = tab[t]
                    rows.append([Code.ROM, ref(d), ref(i), 0, 0, off + (count if steps else 0)])
                case FOut(dst=d, a=a, lo=lo, hi=hi):
                    rows.append([Code.OUT, ref(d), ref(a), ref(FLit(float(lo))),
                                 ref(FLit(float(hi))), 0])
                case FReport(cond=c):
                    rows.append([Code.REPORT, 0, ref(c), 0, 0, 0])
                case _:
                    assert_never(p)
    ins = np.array(rows, dtype=np.int64).reshape(-1, N_INS)
    return FloatLowered(ins, tuple(s_ for s_, _ in lits), tuple(v for _, v in lits), nxt)


@dataclass(frozen=True)
class Program:
    """A graph's float program, register updates and I/O slots."""

    graph: Graph

    @cached_property
    def float(self) -> FloatLowered:
        return lower_float(self.graph)

    @property
    def instructions(self) -> np.ndarray:
        """The float program's instructions."""
        return self.float.instructions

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
