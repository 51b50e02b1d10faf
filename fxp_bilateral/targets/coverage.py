"""What the golden vectors exercise: per cell that can leave its range, the steps it
saturated or wrapped above the range (``high``) and below it (``low``); per Boolean cell, the
steps it was true and false — counted over every set of every axis (the controller in open
loop on each set's input codes, which is how every target computes them).

A side the netlist's range analysis proves impossible is ``unreachable``: a cell's rounded
result cannot pass that bound (:class:`~fxp_bilateral.netlist.netlist.Cell` ``rounded_lo``,
``rounded_hi``), or a comparison's operand ranges cannot give that answer. Every other side
is *reachable* as far as the analysis can tell, and a vector set that leaves one at 0 steps
leaves that path of every target untested (a fault there passes every testbench)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..engines.sim import overflow_sides, record_nodes
from ..fixedpoint.design import Design
from ..model.graph import COMPARE, TABLE_READS, Op
from ..netlist.exact import exact_range, frac_range, seg_range
from ..netlist.lowering import lower
from ..netlist.netlist import Cell, Const, Logic, Netlist, Register, Word
from ..netlist.steps import Saturate, ShiftLeft, ShiftRight

#: a side's count, or None: proven unreachable
Count = int | None


@dataclass(frozen=True)
class Coverage:
    """Per cell that can overflow its (high, low) steps, per Boolean cell its (true, false)
    steps, in evaluation order (None: unreachable)."""

    cells: tuple[tuple[str, Count, Count], ...]
    booleans: tuple[tuple[str, Count, Count], ...]

    def uncovered(self) -> list[str]:
        """The reachable sides no step took: ``"z_m high"``, ``"dead false"`` …"""
        out = []
        for rows, sides in ((self.cells, ("high", "low")), (self.booleans, ("true", "false"))):
            for name, *counts in rows:
                out += [f"{name} {s}" for s, c in zip(sides, counts, strict=True) if c == 0]
        return out

    @property
    def sides(self) -> tuple[int, int, int]:
        """(reachable sides, of them covered, unreachable sides)."""
        every = [c for rows in (self.cells, self.booleans) for _, *cs in rows for c in cs]
        reach = [c for c in every if c is not None]
        return len(reach), sum(1 for c in reach if c > 0), len(every) - len(reach)

    def summary(self) -> str:
        """One line: the sides covered, the unreachable ones, what is left uncovered."""
        reach, covered, unreach = self.sides
        line = (f"coverage: {covered} of {reach} reachable sides covered ({len(self.cells)} "
                f"cells that can overflow: high/low; {len(self.booleans)} Booleans: "
                f"true/false), {unreach} proven unreachable")
        left = self.uncovered()
        return line + (f"; NOT covered: {', '.join(left)}" if left else "")

    def to_json(self) -> dict[str, dict[str, int | str]]:
        """``meta.json`` ``coverage``: per node its sides' steps, ``"unreachable"`` for a side
        proven impossible."""
        def val(c: Count) -> int | str:
            return "unreachable" if c is None else c
        out: dict[str, dict[str, int | str]] = {}
        for name, hi, lo in self.cells:
            out[name] = {"high": val(hi), "low": val(lo)}
        for name, t, f in self.booleans:
            out[name] = {"true": val(t), "false": val(f)}
        return out

    @classmethod
    def from_json(cls, data: dict[str, dict[str, int | str]]) -> Coverage:
        """The coverage ``meta.json`` holds (:meth:`to_json`)."""
        def val(v: int | str) -> Count:
            return None if v == "unreachable" else int(v)
        return cls(tuple((n, val(d["high"]), val(d["low"])) for n, d in data.items()
                         if "high" in d),
                   tuple((n, val(d["true"]), val(d["false"])) for n, d in data.items()
                         if "true" in d))

    def add(self, other: Coverage) -> Coverage:
        """The counts of both (one netlist's)."""
        def plus(a: Count, b: Count) -> Count:
            return None if a is None else a + (b or 0)
        return Coverage(
            tuple((n, plus(h, h2), plus(low, l2)) for (n, h, low), (_, h2, l2)
                  in zip(self.cells, other.cells, strict=True)),
            tuple((n, plus(t, t2), plus(f, f2)) for (n, t, f), (_, t2, f2)
                  in zip(self.booleans, other.booleans, strict=True)))


def reachable(nl: Netlist) -> tuple[dict[str, tuple[bool, bool]], dict[str, tuple[bool, bool]]]:
    """Per cell that can overflow, whether it can pass its range (above, below); per Boolean
    cell whether it can be (true, false), by :func:`ranges`."""
    rng, cells, bools = ranges(nl)
    return cells, bools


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


def coverage(design: Design, codes: Sequence[np.ndarray], axes: Sequence[int]
             ) -> Coverage:
    """The coverage of the design's controller fed ``codes`` (open loop, run b from reset on
    axis ``axes[b]``), every run's steps counted together."""
    nl = lower(design)
    cells, bools = reachable(nl)
    if not codes:
        return _from(cells, bools, {}, {}, {})
    OH, OL, _ = overflow_sides(design, codes, axes)
    flags = {c.name: c.flag for c in nl.cells}
    high = {n: int(OH[:, flags[n]].sum()) for n in cells}
    low = {n: int(OL[:, flags[n]].sum()) for n in cells}
    names = list(bools)
    true: dict[str, int] = dict.fromkeys(names, 0)
    steps = sum(len(c) for c in codes)
    if names:
        for rec in record_nodes(design, codes, names, axes):
            for j, n in enumerate(names):
                true[n] += int(np.count_nonzero(np.asarray(rec[:, j], dtype=np.int64)))
    false = {n: steps - true[n] for n in names}
    return _from(cells, bools, {**high, **{f"~{n}": v for n, v in low.items()}}, true, false)


def _from(cells: dict[str, tuple[bool, bool]], bools: dict[str, tuple[bool, bool]],
          counts: dict[str, int], true: dict[str, int], false: dict[str, int]) -> Coverage:
    return Coverage(
        tuple((n, counts.get(n, 0) if hi else None, counts.get(f"~{n}", 0) if lo else None)
              for n, (hi, lo) in cells.items()),
        tuple((n, true.get(n, 0) if t else None, false.get(n, 0) if f else None)
              for n, (t, f) in bools.items()))
