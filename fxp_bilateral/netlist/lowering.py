"""Lowering a fixed-point design to its bit-true netlist (:mod:`.netlist`): every operand's
alignment, the exact result's word and range (:mod:`.exact`), the rounding and fitting
steps (:mod:`.steps`), once per design."""

from __future__ import annotations

import weakref

from ..errors import UserError
from ..fixedpoint.design import Design
from ..model.graph import BOOLEAN, COMPARE, SOURCES, TABLE_READS, Graph, Node, Op
from .exact import (
    exact_frac,
    exact_range,
    frac_range,
    index_bounds,
    index_frac,
    seg_frac,
    seg_range,
    shifts,
)
from .netlist import (
    BOOL,
    MAX_INTERMEDIATE_BITS,
    Cell,
    Const,
    Input,
    Kind,
    Logic,
    Netlist,
    Operand,
    Prime,
    Register,
    Step,
    Table,
    TableIndex,
    Word,
    signed_bits,
)
from .steps import bias_bound, quantizer


def _round_range(lo: int, hi: int, sh: int) -> tuple[int, int]:
    """Rounding is monotone and moves a value by less than one output LSB: the rounded
    extremes lie within floor(lo/2^sh) .. ceil(hi/2^sh)."""
    if sh > 0:
        return lo >> sh, -((-hi) >> sh)
    return lo << -sh, hi << -sh


_lowered: dict[int, tuple[weakref.ref[Design], Netlist]] = {}


def lower(design: Design) -> Netlist:
    """The netlist of a :class:`~fxp_bilateral.fixedpoint.design.Design` (lowered once per
    design object); a UserError when an exact intermediate would need more than
    :data:`MAX_INTERMEDIATE_BITS` bits."""
    key = id(design)
    hit = _lowered.get(key)
    if hit is not None and hit[0]() is design:
        return hit[1]
    nl = _lower(design)
    _lowered[key] = (weakref.ref(design, lambda _r: _lowered.pop(key, None)), nl)
    return nl


def _lower(d: Design) -> Netlist:
    g = d.graph
    words: dict[str, Word] = {}
    bounds: dict[str, tuple[int, int]] = {}  # raw values a value can take
    inputs = []
    for n in g.inputs:
        w = Word.of(d.fx(n.name))
        words[n.name] = w
        bounds[n.name] = (w.raw_min, w.raw_max)
        inputs.append(Input(n.name, w, n.doc))
    consts = []
    for n in g.consts:
        assert n.value is not None
        w = Word.of(d.fx(n.name))
        raw = d.const_raw[n.name]
        raws = d.axis_const_raw.get(n.name, ())  # a per-axis constant: every axis's raw
        words[n.name] = w
        bounds[n.name] = (min(raws or (raw,)), max(raws or (raw,)))
        consts.append(Const(n.name, w, raw, n.value, n.doc, raws, n.axis_values or ()))
    tables = []
    for n in g.tables:
        assert n.table is not None
        w = Word.of(d.fx(n.name))
        words[n.name] = w
        raws = d.table_raw[n.name]
        bounds[n.name] = (min(raws), max(raws))
        tables.append(Table(n.name, w, raws, n.table, n.doc))
    for n in g:
        if g.is_boolean(n.name):
            words[n.name] = BOOL
            bounds[n.name] = (0, 1)
        elif n.op is Op.DELAY or n.quantizes:
            w = Word.of(d.fx(n.name))
            words[n.name] = w
            bounds[n.name] = (w.raw_min, w.raw_max)
    registers = tuple(Register(n.name, g.type_owner(n.name), words[n.name], n.prime, 0, n.doc)
                      for n in g.delays)
    kinds = {n.name: _node_kind(g, n.name) for n in g}
    table_of = {t.name: t for t in tables}
    order: list[Step] = []
    flag = 0
    read = {a for n in g for a in n.args} | set(g.outputs)
    for n in g:
        if n.op is Op.DELAY and n.prime:
            if n.name in read:  # priming a register nothing reads changes nothing
                order.append(Prime(n.name, n.args[0]))
            continue
        if n.op in SOURCES:
            continue
        fracs = [words[a].frac for a in n.args]
        F = exact_frac(n.op, fracs)
        sh_ops = shifts(n.op, fracs, F)
        ops = tuple(Operand(a, kinds[a], words[a], s) for a, s in zip(n.args, sh_ops,
                                                                      strict=True))
        aligned = [(bounds[a][0] << s, bounds[a][1] << s) for a, s in zip(n.args, sh_ops,
                                                                           strict=True)]
        if n.op in BOOLEAN:
            logic_exact = None
            if n.op in COMPARE:
                _, _, held = exact_range(n.op, aligned)
                logic_exact = Word(signed_bits(*held), True, F)
            order.append(Logic(n.name, n.op, ops, logic_exact, n.group, n.doc))
            continue
        index = None
        if n.op is Op.SEG:  # compares at seg_frac: the index word's fraction bits
            tab = table_of[n.args[1]]
            index = TableIndex(tab.name, tab.n, seg_frac(fracs))
            elo, ehi, held = seg_range(aligned[0], [r << sh_ops[1] for r in tab.raws])
        elif n.op in TABLE_READS:
            tab = table_of[n.args[1]]
            index = TableIndex(tab.name, tab.n, F if n.op is Op.TFRAC else index_frac(fracs[0]))
            if n.op is Op.TFRAC:
                elo, ehi, held = frac_range(index.frac)
            else:
                elo, ehi, held = exact_range(n.op, aligned, tab.raws)
            held = (*held, *index_bounds(aligned[0], tab.n, index.frac))
        else:
            elo, ehi, held = exact_range(n.op, aligned)
        cell = _cell(n, d, F, ops, elo, ehi, held, flag, index)
        if cell.work_bits > MAX_INTERMEDIATE_BITS:
            raise UserError(
                f"node {n.name} needs a {cell.work_bits}-bit exact intermediate (> "
                f"{MAX_INTERMEDIATE_BITS}); narrow its operands' types or align their "
                "fraction bits in [types]")
        order.append(cell)
        flag += 1
    return Netlist(d.hash, tuple(inputs), tuple(consts), registers, tuple(order),
                   tuple(g.outputs), g.title, tuple(tables))


def _cell(n: Node, d: Design, F: int, ops: tuple[Operand, ...], elo: int, ehi: int,
          held: tuple[int, ...], flag: int, index: TableIndex | None) -> Cell:
    """A quantizing cell: the exact word, the rounding and the fit (netlist/steps.py)."""
    t = d.type_of(n.name)
    out = Word.of(t.fx)
    sh = F - out.frac
    ex_w = max(signed_bits(*held), sh + 1)
    if sh > 0:
        round_w = max(ex_w, signed_bits(elo, ehi + bias_bound(sh, t.rnd)))
    elif sh < 0:
        round_w = signed_bits(elo << -sh, ehi << -sh)
    else:
        round_w = signed_bits(elo, ehi)
    rlo, rhi = _round_range(elo, ehi, sh)
    rd_w = signed_bits(rlo, rhi, out.raw_min, out.raw_max)
    can = rlo < out.raw_min or rhi > out.raw_max
    q = quantizer(sh, t.rnd, t.ovf, round_w, rd_w, out.raw_min, out.raw_max, out.width,
                  can, flag)
    return Cell(n.name, n.op, ops, Word(ex_w, True, F), elo, ehi, t.rnd, sh, round_w,
                Word(rd_w, True, out.frac), rlo, rhi, out, t.ovf, flag, can, q, index,
                io=n.io is not None, group=n.group, doc=n.doc)


def _node_kind(g: Graph, name: str) -> Kind:
    op = g[name].op
    if op in _SOURCE_KIND:
        return _SOURCE_KIND[op]
    return Kind.LOGIC if g.is_boolean(name) else Kind.CELL


_SOURCE_KIND = {Op.INPUT: Kind.INPUT, Op.CONST: Kind.CONST, Op.TABLE: Kind.TABLE,
                Op.DELAY: Kind.REGISTER}
