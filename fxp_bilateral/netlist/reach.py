"""Which sides of its range each cell can reach, and which values each Boolean can take: a
range analysis over the netlist, tighter than the lowering's, whose "impossible" is a proof.

The lowering bounds every cell's exact result from its operands' *words* (the widths it needs).
Here each cell's exact range comes from its operands' *fitted* ranges by the same rules
(:mod:`.exact`), rounded by the cell's own steps at both ends (rounding is monotone), then
fitted; first-order filters get an induction bound (:func:`_filter_range`), and registers are
narrowed pass by pass. Every bound holds on every step of every input sequence: a side this
analysis calls impossible can be taken by no input (the golden vectors' coverage reports it
``unreachable``, :mod:`fxp_bilateral.targets.coverage`)."""

from __future__ import annotations

import math
from fractions import Fraction

from ..model.graph import COMPARE, TABLE_READS, Op
from .exact import exact_range, frac_range, seg_range
from .netlist import Cell, Const, Logic, Netlist, Register, Word
from .steps import Saturate, ShiftLeft, ShiftRight


def ranges(nl: Netlist) -> tuple[dict[str, tuple[int, int]], dict[str, tuple[bool, bool]],
                                 dict[str, tuple[bool, bool]]]:
    """Interval arithmetic over the evaluation order, tighter than the lowering's (which
    reads every cell at its word's range): each cell's exact range from its operands'
    *fitted* ranges (netlist/exact.py's rules), rounded, then fitted (a saturating cell holds
    its rounded range cut to its word); a first-order filter c = r + k·(x − r) of its own
    register r with a constant 0 < k ≤ 1 stays between its reset 0 and x's range, widened by
    its rounding errors over k (:func:`_filter_range`). Registers start at their word's range;
    each pass, valid given the registers' ranges, gives each register its source's range and
    its reset, and the passes repeat until nothing narrows. Returns every value's raw range,
    per cell that can overflow whether it can pass above and below, per Boolean cell whether
    it can be true and false."""
    regs = {r.name: (min(r.word.raw_min, r.reset), max(r.word.raw_max, r.reset))
            for r in nl.registers}
    for _ in range(12):
        rng, cells, bools = _pass(nl, regs)
        new = {r.name: (max(regs[r.name][0], min(rng[r.src][0], r.reset)),
                        min(regs[r.name][1], max(rng[r.src][1], r.reset)))
               for r in nl.registers}
        if new == regs:
            break
        regs = new
    return rng, cells, bools


def _pass(nl: Netlist, regs: dict[str, tuple[int, int]]
          ) -> tuple[dict[str, tuple[int, int]], dict[str, tuple[bool, bool]],
                     dict[str, tuple[bool, bool]]]:
    rng: dict[str, tuple[int, int]] = dict(regs)
    truth: dict[str, tuple[bool, bool]] = {}
    for i in nl.inputs:
        rng[i.name] = (i.word.raw_min, i.word.raw_max)
    for k in nl.consts:
        rng[k.name] = (min(k.raws), max(k.raws))
    for t in nl.tables:
        rng[t.name] = (min(t.raws), max(t.raws))
    cells: dict[str, tuple[bool, bool]] = {}
    for c in nl.computing:
        ops = [(rng[o.src][0] << o.shift, rng[o.src][1] << o.shift) for o in c.operands]
        if isinstance(c, Logic):
            truth[c.name] = _truth(nl, c, ops, truth)
            rng[c.name] = (0 if truth[c.name][1] else 1, 1 if truth[c.name][0] else 0)
            continue
        elo, ehi = _exact(nl, c, ops)
        rlo, rhi = _rounded(c, elo), _rounded(c, ehi)  # rounding is monotone
        filt = _filter_range(nl, c, rng)
        if filt is not None:
            rlo, rhi = max(rlo, filt[0]), min(rhi, filt[1])
        if c.check is not None:
            cells[c.name] = (rhi > c.hi, rlo < c.lo)
            if isinstance(c.fit, Saturate):
                rlo, rhi = max(min(rlo, c.hi), c.lo), min(max(rhi, c.lo), c.hi)
            elif rhi > c.hi or rlo < c.lo:
                rlo, rhi = c.lo, c.hi  # a wrap may land anywhere in the word
        rng[c.name] = (rlo, rhi)
    for r in nl.registers:  # a Boolean register: its source's values and its reset
        if r.src in truth:
            truth[r.name] = (truth[r.src][0], True)
    return rng, cells, {g.name: truth[g.name] for g in nl.logic}


def _real(w: Word, raw: int) -> Fraction:
    return Fraction(raw) / (1 << w.frac) if w.frac >= 0 else Fraction(raw * (1 << -w.frac))


def _filter_range(nl: Netlist, c: Cell, rng: dict[str, tuple[int, int]]
                  ) -> tuple[int, int] | None:
    """A first-order filter c = r + d, d = k·e, e = x − r (r the register of c, reset 0,
    k a constant with every value in (0, 1]): by induction c stays within
    [min(0, x_lo − ε/k), max(0, x_hi + ε/k)], ε = k·LSB_e + LSB_d + LSB_c the step's rounding
    error (each step moves c from r toward x by the share k, saturation only shortening the
    move, when e's and d's ranges hold a move of ε). None: c is not such a filter."""
    if c.op is not Op.ADD:
        return None
    a, b = (nl[o.src] for o in c.operands)
    reg, d = (a, b) if isinstance(a, Register) else (b, a)
    if not (isinstance(reg, Register) and reg.src == c.name and not reg.prime
            and reg.reset == 0 and isinstance(d, Cell) and d.op is Op.MUL):
        return None
    p, q = (nl[o.src] for o in d.operands)
    k, e = (p, q) if isinstance(p, Const) else (q, p)
    if not (isinstance(k, Const) and isinstance(e, Cell) and e.op is Op.SUB
            and e.operands[1].src == reg.name and e.operands[0].src != reg.name):
        return None
    ks = [_real(k.word, r) for r in k.raws]
    if not all(0 < x <= 1 for x in ks):
        return None
    if any(v.check is not None and not isinstance(v.fit, Saturate) for v in (e, d)):
        return None  # a wrap could turn the move around: only saturation shortens it
    x = e.operands[0].src
    xw = nl.word(x)
    lsb = [_real(w, 1) for w in (e.out, d.out, c.out)]
    eps = max(ks) * lsb[0] + lsb[1] + lsb[2]
    reach = eps / min(ks)
    if _real(e.out, e.hi) < reach or -_real(e.out, e.lo) < reach or \
            _real(d.out, d.hi) < eps or -_real(d.out, d.lo) < eps:
        return None
    lo = min(Fraction(0), _real(xw, rng[x][0]) - reach)
    hi = max(Fraction(0), _real(xw, rng[x][1]) + reach)
    return math.floor(lo / lsb[2]), math.ceil(hi / lsb[2])


def _rounded(c: Cell, e: int) -> int:
    """The cell's rounding of exact value ``e`` (its AddBias and shift steps)."""
    r, b = c.rounding, c.bias
    if isinstance(r, ShiftLeft):
        return e << r.n
    if not isinstance(r, ShiftRight):
        return e
    if b is not None:
        e = e + b.const + ((e >> b.odd_bit) & 1 if b.odd_bit is not None else 0)
    return e >> r.n


def _exact(nl: Netlist, c: Cell, ops: list[tuple[int, int]]) -> tuple[int, int]:
    """The exact result's range of cell ``c`` over aligned operand ranges (netlist/exact.py)."""
    ix = c.index
    if c.op is Op.SEG:
        assert ix is not None
        xs = [r << c.operands[1].shift for r in nl.table(ix.table).raws]
        return seg_range(ops[0], xs)[:2]
    if c.op is Op.TFRAC:
        assert ix is not None
        return frac_range(ix.frac)[:2]
    if c.op in TABLE_READS:
        assert ix is not None
        return exact_range(c.op, ops, nl.table(ix.table).raws)[:2]
    return exact_range(c.op, ops)[:2]


def _truth(nl: Netlist, g: Logic, ops: list[tuple[int, int]],
           known: dict[str, tuple[bool, bool]]) -> tuple[bool, bool]:
    """Whether a Boolean cell can be (true, false) over its operands' ranges."""
    def of(name: str) -> tuple[bool, bool]:
        v = nl[name]
        if isinstance(v, Register):  # a Boolean register: its source's values, and reset 0
            return of(v.src)[0] if v.src in known else True, True
        return known.get(name, (True, True))
    if g.op in COMPARE:
        (alo, ahi), (blo, bhi) = ops
        meet, same = alo <= bhi and blo <= ahi, alo == ahi == blo == bhi
        return {Op.LT: (alo < bhi, ahi >= blo), Op.LE: (alo <= bhi, ahi > blo),
                Op.GT: (ahi > blo, alo <= bhi), Op.GE: (ahi >= blo, alo < bhi),
                Op.EQ: (meet, not same), Op.NE: (not same, meet)}[g.op]
    if g.op is Op.NOT:
        t, f = of(g.operands[0].src)
        return f, t
    (pt, pf), (qt, qf) = (of(o.src) for o in g.operands)
    return (pt and qt, pf or qf) if g.op is Op.AND else (pt or qt, pf and qf)
