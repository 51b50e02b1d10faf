"""Building the statement model (:mod:`.rtl`) of a datapath plan: per cell its operands, its
operation and its quantization steps; the shared units, the registers and the clocked
process. Every width and literal comes from the netlist and the plan."""

from __future__ import annotations

import dataclasses
from typing import assert_never

from ..netlist import ir
from ..netlist.csd import ShiftAdd
from ..netlist.ir import Lit, Ref, Tmp, Val
from ..netlist.ir import Rom as IrRom
from ..netlist.ir import roms as ir_roms
from ..netlist.netlist import BOOL, Cell, Logic
from ..netlist.steps import Saturate
from .hdl import HdlPlan, const_at_stage, const_of_axis
from .hdl_axes import axis_const_reads, dead_values, state_load_stage
from .hdl_parts import CellPlan, Read
from .hdl_ports import primed_first_read_by
from .rtl import (
    AddSub,
    Assign,
    AsSigned,
    AxisPick,
    Biased,
    BitAt,
    Blank,
    Cat,
    Choose,
    Clear,
    Clocked,
    Comment,
    Compare,
    CompareSigs,
    Const,
    Expr,
    Extend,
    Gate,
    IsAxis,
    Literal,
    Load,
    LoadBit,
    Low,
    Mem,
    MemRead,
    Module,
    Negate,
    Or,
    PhaseMux,
    Pick,
    PickIf,
    Process,
    Product,
    Reg,
    Rom,
    RomRead,
    Rounded,
    SatSelect,
    Sequence,
    SetBitAt,
    SetFlag,
    SetOne,
    Sig,
    Slice,
    Stmt,
    Store,
    Unused,
    When,
)


def _aligned(r: Read, E: int) -> Extend:
    return Extend(r.ident, r.word.width, r.word.signed, E, r.shift)


def table_rom(r: IrRom) -> Rom:
    """A ROM the table reads read (:func:`fxp_bilateral.netlist.ir.roms`), as the HDL
    declares it."""
    iw = rom_index_width(len(r.words))
    # every index of its width addresses a word (the last repeated): a simulator evaluating
    # the index before its clamp has settled (a VHDL delta cycle) reads in range
    words = r.words + (r.words[-1],) * ((1 << iw) - len(r.words))
    pad = ", the last repeated to a power of two" if len(words) > len(r.words) else ""
    return Rom(r.name, r.word.width, iw, words,
               f"{r.table} {r.what} for {', '.join(r.readers)} (LUT ROM, {len(r.words)} x "
               f"{r.word.width} bits{pad})")


def rom_index_width(n_words: int) -> int:
    """Bits of a ROM's unsigned index (at least 1)."""
    return max(1, (n_words - 1).bit_length())


def shift_add_statements(cp: CellPlan, sa: ShiftAdd) -> list[Stmt]:
    """A product by a constant as the sum of the operand shifted by the constant's signed
    digits (netlist.csd), every term and partial sum on the exact word (exact modulo
    2^width: the product fits), added in a balanced tree."""
    c = cp.cell
    assert isinstance(c, Cell)
    n, E = cp.name, c.exact.width
    r = cp.reads[sa.operand]
    k = " ".join(f"{'+' if d.sign > 0 else '-'}2^{d.shift}" for d in reversed(sa.digits))
    out: list[Stmt] = [Comment(f"shift-add: {sa.const} = {k}, {sa.adders} adder(s) in "
                               f"{sa.levels} level(s), no multiplier")]
    terms: list[tuple[int, str]] = []
    for j, d in enumerate(sa.digits):
        out.append(Assign(Sig(f"t{j}_{n}", E, True),
                          Extend(r.ident, r.word.width, r.word.signed, E, d.shift)))
        terms.append((d.sign, f"t{j}_{n}"))
    level = 0
    while len(terms) > 1:
        nxt = []
        for j in range(0, len(terms) - 1, 2):
            (s1, a), (s2, b) = terms[j], terms[j + 1]
            last = len(terms) == 2 and (s1 > 0 or s2 > 0)
            name = cp.e if last else f"sa{level}_{j // 2}_{n}"
            if s1 == s2:  # both added, or both subtracted (their sum negated later)
                e, sign = AddSub("+", a, b), s1
            else:
                e, sign = (AddSub("-", a, b) if s1 > 0 else AddSub("-", b, a)), 1
            out.append(Assign(Sig(name, E, True), e, f"{n} exact" if last else ""))
            nxt.append((sign, name))
        if len(terms) % 2:
            nxt.append(terms[-1])
        terms, level = nxt, level + 1
    sign, top = terms[0]
    if sign < 0:
        out.append(Assign(Sig(cp.e, E, True), Negate(top), f"{n} exact"))
    elif top != cp.e:  # one digit: the shifted operand itself
        out[-1] = Assign(Sig(cp.e, E, True), Extend(r.ident, r.word.width, r.word.signed, E,
                                                     sa.digits[0].shift), f"{n} exact")
    return out


def cell_statements(plan: HdlPlan, cp: CellPlan) -> list[Stmt]:
    """One cell: its program's primitives (netlist/ir.py) as statements, in its stage."""
    c = cp.cell
    out: list[Stmt] = [Comment(cp.comment())]
    if c.doc:
        out.append(Comment(f"  {c.doc}"))
    out.append(Unused(True, "a Boolean that only a flag or nothing reads" if isinstance(c, Logic)
                      else "rounding and fitting drop bits"))
    spell = _CellSpeller(plan, cp)
    for p in plan.program(c.name).prims:
        out += spell.prim(p)
    out.append(Unused(False))
    return out


class _CellSpeller:
    """A cell's primitives as statements: operands as this stage reads them, temporaries as
    wires ``<tag>_<cell>`` (the exact result of a product: its product register)."""

    def __init__(self, plan: HdlPlan, cp: CellPlan) -> None:
        self.plan, self.cp = plan, cp
        self.reads = {o.src: r for o, r in zip(cp.cell.operands, cp.reads, strict=True)}
        self.n = cp.name
        self.k = 0
        prims = plan.program(cp.name).prims
        #: the temporaries the cell's value depends on (a Report's: no saturation port here)
        self.needed: set[str] = set()
        used: list[ir.Prim] = []
        for p in reversed(prims):
            d = ir.writes(p)
            if isinstance(d, Val) or (isinstance(d, Tmp) and d.name in self.needed):
                used.append(p)
                self.needed |= {r.name for r in ir.reads(p) if isinstance(r, Tmp)}
        #: comparisons only selects read: spelled inside the select (no one-bit wire)
        self.by_select = {p.cond.name for p in used if isinstance(p, ir.Select)
                          and isinstance(p.cond, Tmp)}
        self.by_select -= {r.name for p in used if not isinstance(p, ir.Select)
                           for r in ir.reads(p) if isinstance(r, Tmp)}
        self.deferred: dict[str, tuple[str, str, str]] = {}
        #: negations only comparisons and selects read: spelled where they are read
        self.inline_neg = {p.dst.name for p in used if isinstance(p, ir.Neg)
                           and p.dst.tag != "e"} - {
            r.name for p in used if not isinstance(p, ir.Compare | ir.Select)
            for r in ir.reads(p) if isinstance(r, Tmp)}
        self.alias: dict[str, str] = {}

    def name(self, r: Ref) -> str:
        if isinstance(r, Tmp):
            if r.name in self.alias:
                return self.alias[r.name]
            if r.tag == "e" and self.cp.multiplies:
                return self.cp.exact_src  # the product register (or a unit's)
            return r.name if r.tag != "e" else self.cp.e
        assert isinstance(r, Val), r
        return self.reads[r.name].ident

    def operand(self, r: Ref, out: list[Stmt]) -> str:
        """A signal for r: a literal becomes a constant wire of its word."""
        if isinstance(r, Lit):
            self.k += 1
            w = f"k{self.k}_{self.n}"
            out.append(Assign(Sig(w, r.word.width, True), Literal(r.value, r.word.width)))
            return w
        return self.name(r)

    def sig(self, d: Tmp | Val) -> Sig:
        if isinstance(d, Val):  # a Boolean cell's value
            return Sig(self.cp.q, 1)
        if d.word == BOOL:
            return Sig(d.name, 1)
        return Sig(self.name(d), d.word.width, True)

    def prim(self, p: ir.Prim) -> list[Stmt]:
        out: list[Stmt] = []
        cp, n = self.cp, self.n
        assert isinstance(p, ir.PRIMS), f"no HDL spelling of {p!r}"
        dst = ir.writes(p)
        if isinstance(p, ir.Report) or (isinstance(dst, Tmp) and dst.name not in self.needed):
            return out  # what only a clamp's Report reads: the HDL has no saturation port

        def v(r: Ref) -> str:
            return self.operand(r, out)
        match p:
            case ir.Align(dst=d, src=src, shift=sh):
                if cp.multiplies:
                    return self._mul_operand(d, src)
                if isinstance(src, Val):
                    rd = self.reads[src.name]
                    e: Expr = Extend(rd.ident, rd.word.width, rd.word.signed, d.word.width, sh)
                else:
                    e = Extend(v(src), src.word.width, True, d.word.width, sh)
                out.append(Assign(self.sig(d), e))
            case ir.Add(dst=d, a=a, b=b) | ir.Sub(dst=d, a=a, b=b):
                x, y = v(a), v(b)
                out.append(Assign(self.sig(d), AddSub("+" if isinstance(p, ir.Add) else "-", x, y),
                                  f"{n} exact" if d.tag == "e" else ""))
            case ir.Neg(dst=d, a=a):
                if d.name in self.inline_neg:
                    self.alias[d.name] = f"-{v(a)}"
                else:
                    out.append(Assign(self.sig(d), Negate(v(a)),
                                      f"{n} exact" if d.tag == "e" else ""))
            case ir.Mul(dst=d, a=a, b=b):
                sa = self.plan.shift_adds.get(n)
                if sa is not None:
                    out += shift_add_statements(cp, sa)
                elif self.plan.shared:
                    out.append(Comment(f"the product: unit u{self.plan.sched.unit_of(n)}, "
                                       f"registered in {cp.p}"))
                else:
                    out.append(Assign(Sig(cp.e, d.word.width, True),
                                      Product(self.name(a), self.name(b), d.word.width),
                                      f"{n} exact"))
            case ir.Compare(dst=d, op=op, a=a, b=b):
                x, y = v(a), v(b)
                if isinstance(d, Tmp) and d.name in self.by_select:
                    self.deferred[d.name] = (op, x, y)
                else:
                    out.append(Assign(self.sig(d), CompareSigs(op, x, y),
                                      f"{n}: Boolean" if isinstance(d, Val) else ""))
            case ir.Gate(dst=d, op=op, a=a, b=b):
                x = v(a)
                out.append(Assign(self.sig(d), Gate(op, x, None if b is None else v(b)),
                                  f"{n}: Boolean" if isinstance(d, Val) else ""))
            case ir.Select(dst=d, cond=c, a=a, b=b):
                x, y = v(a), v(b)
                if isinstance(c, Tmp) and c.name in self.deferred:
                    op, cx, cy = self.deferred[c.name]
                    e = PickIf(op, cx, cy, x, y)
                else:
                    e = Pick(v(c), x, y)
                out.append(Assign(self.sig(d), e, f"{n} exact" if d.tag == "e" else ""))
            case ir.ShiftDown(dst=d, a=a, n=k):
                assert isinstance(a, Tmp)
                out.append(Assign(self.sig(d), Rounded(v(a), a.word.width, k, d.word.width)))
            case ir.RomRead(dst=d, rom=rom, index=i):
                assert isinstance(i, Tmp)
                iw = rom_index_width(len(self.plan.rom(rom).words))
                out.append(Assign(Sig(f"gx_{n}", iw), Low(v(i), iw), "grid point"))
                out.append(Assign(self.sig(d), RomRead(rom, f"gx_{n}"), f"{n} exact"))
            case ir.RoundTo() | ir.FitTo():
                out += _quantization(cp, p, self.name(p.a))
            case ir.Report():  # the HDL top has no actuator-saturation output (skipped above)
                pass
            case _:
                assert_never(p)
        return out

    def _mul_operand(self, d: Tmp, src: Ref) -> list[Stmt]:
        """A product's operand wire (none where a shared unit or a shift-add computes it)."""
        if self.n in self.plan.shift_adds or self.plan.shared:
            return []
        assert isinstance(src, Val)
        rd, E = self.reads[src.name], self.cp.cell.exact
        assert E is not None
        if rd.word.signed_width <= E.width:
            return [Assign(Sig(d.name, rd.word.signed_width, True),
                           AsSigned(rd.ident, rd.word.width, rd.word.signed))]
        # a word wider than the exact product (a constant narrower than its word): its low E
        # bits; the product modulo 2^E is the exact one, which fits E bits
        return [Assign(Sig(d.name, E.width, True),
                       Extend(rd.ident, rd.word.width, rd.word.signed, E.width))]


def _quantization(cp: CellPlan, p: ir.RoundTo | ir.FitTo, src: str) -> list[Stmt]:
    """The rounding (its bias adder, its shift) of the exact result ``src`` or the fit (the
    range check and the saturation or the wrap), as the netlist's steps give them."""
    out: list[Stmt] = []
    n = cp.name
    if isinstance(p, ir.RoundTo):
        a, bias = p.a, p.bias
        assert isinstance(a, Tmp)
        x, sw = src, a.word.width
        if bias is not None:
            out.append(Assign(Sig(f"bs_{n}", bias.width, True),
                              Biased(x, sw, bias.width, bias.const, bias.odd_bit),
                              "biased for rounding"))
            x, sw = f"bs_{n}", bias.width
        w = p.dst.word.width
        out.append(Assign(Sig(f"r_{n}", w, True), Rounded(x, sw, p.shift, w), "rounded"))
        return out
    a, check, fit = p.a, p.check, p.fit
    assert isinstance(a, Tmp)
    R, W = a.word.width, p.dst.word.width
    if check is not None:
        out.append(Assign(Sig(f"hi_{n}", None), Compare(">", f"r_{n}", R, check.hi)))
        out.append(Assign(Sig(f"lo_{n}", None), Compare("<", f"r_{n}", R, check.lo)))
        out.append(Assign(Sig(f"ov_{n}", None), Or(f"hi_{n}", f"lo_{n}")))
    if isinstance(fit, Saturate):
        out.append(Assign(Sig(cp.q, W), SatSelect(f"hi_{n}", f"lo_{n}", fit.hi,
                                                 fit.lo, f"r_{n}", W),
                          f"{n} {cp.cell.out}"))
    else:
        out.append(Assign(Sig(cp.q, W), Low(f"r_{n}", W),
                          f"{n} {cp.cell.out}" + (", wrap" if fit else "")))
    return out


def _units(plan: HdlPlan) -> list[Stmt]:
    """Each shared unit: its port multiplexers (by stage) and its product."""
    out: list[Stmt] = []
    for u in plan.units:
        out += [Blank(), Comment(f"unit {u.name}: {u.a_width} x {u.b_width} signed; narrower "
                                 "operands sign-extended (signed words) or zero-extended "
                                 "(unsigned)")]
        for port, width, side in (("ua", u.a_width, 0), ("ub", u.b_width, 1)):
            arms = tuple((st, Extend(r.ident, r.word.width, r.word.signed, width))
                         for st, r in ((st, (a, b)[side]) for _, st, a, b in u.issues))
            out.append(Assign(Sig(f"{port}_{u.name}", width, True), PhaseMux(arms, width)))
        out.append(Assign(Sig(f"um_{u.name}", u.p_width, True),
                          Product(f"ua_{u.name}", f"ub_{u.name}", u.p_width)))
    return out


def _shared_reads(plan: HdlPlan) -> list[Stmt]:
    """The exact products read out of the units' product registers and the values read out
    of the shared registers."""
    out: list[Stmt] = []
    if plan.units:
        out.append(Unused(True, "rounding drops low bits"))
    for u in plan.units:
        for p, _, _, _ in u.issues:
            pc = plan.by_name[p].cell
            assert isinstance(pc, Cell)
            E = pc.exact.width
            out.append(Assign(Sig(f"p_{p}", E, True), Slice(f"up_{u.name}", u.p_width, E, True)))
    if plan.units:
        out.append(Unused(False))
    for k, vals in enumerate(plan.sched.registers or ()):
        R, W = plan.register_name(k), plan.sched.register_widths[k]
        for v in vals:
            w = plan.by_name[v].cell.out.width
            out.append(Assign(Sig(f"n_{v}", w), Slice(R, W, w, False),
                              f"{v}, stage {plan.by_name[v].stage}"))
    return out


def _body(plan: HdlPlan) -> list[Stmt]:
    out: list[Stmt] = _shared_reads(plan)
    first = primed_first_read_by(plan)
    for cp in plan.cells:
        for pr in first.get(cp.name, []):
            # several axes: whether the axis in this stage has run since reset
            primed = "primed" if plan.axes == 1 else f"pv_{pr.ident.rsplit('_', 1)[1]}"
            out += [Blank(), Comment(f"{pr.register}: the register, or on the first period "
                                     "after reset its source (no start-up kick)"),
                    Assign(Sig(pr.ident, pr.width), Choose(primed, pr.state, pr.src),
                           f"{pr.register} as read in its stage")]
        out.append(Blank())
        out += cell_statements(plan, cp)
    return out + _units(plan)


def _registers(plan: HdlPlan) -> list[Reg]:
    nl = plan.nl
    out = [Reg(Sig(f"r_{i.name}", i.word.width), f"captured {i.name}") for i in nl.inputs
           if i.name not in nl.unread]
    out += [Reg(Sig(f"s_{r.name}", r.word.width), f"{r.word}: {r.doc}", r.name in nl.unread)
            for r in nl.registers]
    out += [Reg(Sig(f"o_{o}", nl.cell(o).out.width), f"output {o}") for o in nl.outputs]
    if plan.shared:
        for u in plan.units:
            names = ", ".join(f"{p} (stage {st})" for p, st, _, _ in u.issues)
            out.append(Reg(Sig(f"up_{u.name}", u.p_width, True),
                           f"unit {u.name} product (DSP48E M/P register): {names}", True))
        for k, vals in enumerate(plan.sched.registers or ()):
            out.append(Reg(Sig(plan.register_name(k), plan.sched.register_widths[k]),
                           "holds " + ", ".join(vals)))
        return out + product_registers(plan, shared=True)
    out += product_registers(plan, shared=False)
    out += [Reg(Sig(cp.n, cp.cell.out.width), f"{cp.name}, stage {cp.stage}")
            for cp in plan.registered_cells]
    return out


def product_registers(plan: HdlPlan, shared: bool) -> list[Reg]:
    """The exact product registers of the products not on a shared unit: every product of
    the parallel datapath (the DSP48E M/P register, or a shift-add's), the shift-adds of the
    shared one."""
    return [Reg(Sig(cp.p, cp.cell.exact.width, True),
                f"product of {cp.name} (" + ("shift-add" if cp.name in plan.shift_adds else
                                             "DSP48E M/P register") +
                f"), stage {cp.product_stage}", True)
            for cp in plan.cells if isinstance(cp.cell, Cell) and cp.multiplies
            and (not shared or cp.name in plan.shift_adds)]


def _process(plan: HdlPlan) -> Process:
    """Reset, then per stage the registers its strobe loads."""
    nl, S = plan.nl, plan.S
    reset: list[Clocked] = [Clear("ph", S), Clear("done_r", None)]
    reset += [Clear("primed", None)] * nl.has_primed
    reset += [Clear("sticky", nl.n_flags)]
    reset += [Clear(r, w) for r, w in plan.reset_registers]
    run: list[Clocked] = [Sequence(S), LoadBit("done_r", "ph", S),
                          When("accept", tuple(Load(f"r_{i.name}", i.name) for i in nl.inputs
                                               if i.name not in nl.unread))]
    run += [Load(f"up_{u.name}", f"um_{u.name}", None, "every cycle: the unit's product")
            for u in plan.units]
    for k in range(1, S + 1):
        u = plan.stage_updates(k)
        body: list[Clocked] = [Load(m.dst, m.src, m.bits) for m in u.moves]
        body += [SetFlag(j, ov) for j, ov in u.flags]
        body += [SetOne("primed")] if u.last and nl.has_primed else []
        if body:
            run.append(When("ph", tuple(body), k, f"stage {k}"))
    return Process(tuple(reset), tuple(run))


# --- several axes through one datapath ----------------------------------------------------------
def axis_at(k: int) -> str:
    """The axis index of the token in stage ``k`` (0: the axis entering)."""
    return "ia_now" if k == 0 else f"ax_{k}"


def _axes_parts(plan: HdlPlan, body: list[Stmt], run: list[Clocked]
                ) -> tuple[list[Reg], list[Mem], list[Stmt], list[Clocked]]:
    """Several axes (module doc of :mod:`.hdl`): the per-axis memories, their reads and
    writes, the axis index of every stage, and the stage strobes of the datapath rewritten
    to index them."""
    nl, S, aw = plan.nl, plan.S, plan.aw
    depth = 1 << aw
    dead = dead_values(plan)
    regs = [Reg(Sig(f"ax_{k}", aw), f"axis in stage {k}") for k in range(1, S + 1)]
    mems: list[Mem] = []
    wires: list[Stmt] = [Blank(), Comment("per-axis memories: reads (an axis that has not "
                                           "run since reset reads 0)")]
    valid: set[int] = set()
    entry: list[Clocked] = []
    by_stage: dict[int, list[Clocked]] = {}
    # the input codes: two banks, the host writing one (in_we, in_axis) while the axes of a
    # period read the other; start swaps them (a write in its cycle already goes to the next
    # bank), so a write at any time reaches the next period only
    wires += [Assign(Sig("ib_w", None), Gate("xor", "ib", "accept"),
                     "the input bank the host writes"),
              Assign(Sig("ib_r", None), Gate("not", "ib_w"), "the input bank the axes read"),
              Assign(Sig("iw_addr", aw + 1), Cat("ib_w", "in_axis", aw)),
              Assign(Sig("ir_addr", aw + 1), Cat("ib_r", "ia_now", aw))]
    for i in nl.inputs:
        if i.name in nl.unread:
            continue
        mems.append(Mem(f"im_{i.name}", i.word.width, 2 * depth, f"{i.name} of every axis, "
                        "two banks: written through in_we/in_axis, read by the next period"))
        wires.append(Assign(Sig(f"mi_{i.name}", i.word.width),
                            MemRead(f"im_{i.name}", "ir_addr", i.word.width)))
        entry.append(Load(f"r_{i.name}", f"mi_{i.name}"))
    for r in nl.registers:
        k0 = state_load_stage(plan, r)
        if k0 is None:
            continue
        w = r.word.width
        mems.append(Mem(f"sm_{r.name}", w, depth, f"{r.name} of every axis ({r.word})"))
        valid.add(k0)
        wires.append(Assign(Sig(f"ms_{r.name}", w), MemRead(f"sm_{r.name}", axis_at(k0), w,
                                                             f"pv_{k0}")))
        load = Load(f"s_{r.name}", f"ms_{r.name}")
        (entry if k0 == 0 else by_stage.setdefault(k0, [])).append(load)
        ws = plan.sched.stage_of(r.src)
        by_stage.setdefault(ws, []).append(Store(f"sm_{r.name}", axis_at(ws), f"q_{r.src}"))
    # the output codes: two banks, written in the last stage into the bank not shown, shown
    # from done on (held from done to the next done, as with one axis)
    n = plan.axes
    wires += [Assign(Sig("ow_addr", aw + 1), Cat("ob_w", axis_at(S), aw)),
              Assign(Sig("or_addr", aw + 1), Cat("ob", "out_axis", aw)),
              Assign(Sig("ob_w", None), Gate("not", "ob"))]
    shown = "shown"
    if n < depth:  # an out_axis beyond the last axis shows zeros, not an unwritten word
        wires += [Assign(Sig("oa_in", None), IsAxis("out_axis", aw, n, below=True),
                         f"out_axis names an axis (below {n})"),
                  Assign(Sig("oa_ok", None), Gate("and", "shown", "oa_in"))]
        shown = "oa_ok"
    for o in nl.outputs:
        w = nl.cell(o).out.width
        mems.append(Mem(f"om_{o}", w, 2 * depth, f"output {o} of every axis, two banks"))
        by_stage.setdefault(S, []).append(Store(f"om_{o}", "ow_addr", plan.end_value(o)))
        wires.append(Assign(Sig(f"y_{o}", w), MemRead(f"om_{o}", "or_addr", w, shown),
                            f"output {o} of axis out_axis"))
    nf = nl.n_flags
    # the sticky flags: a register per axis (set bit by bit in many stages: flip-flops), and
    # a copy per axis taken after done, shown from then on, so that the flags too hold from
    # one done to the next (in the done cycle itself the live ones: the last stage's flags
    # are set in the cycle before)
    regs += [Reg(Sig(f"sticky_{a}", nf), f"sticky overflow flags of axis {a}")
             for a in range(n)]
    regs += [Reg(Sig(f"held_{a}", nf), f"axis {a}'s flags at the last done") for a in range(n)]
    zero = nf if n < depth else 0  # beyond the last axis: zeros
    wires += [Assign(Sig("fl_live", nf), AxisPick("out_axis", aw, tuple(
                  f"sticky_{a}" for a in range(n)), zero), "axis out_axis's flags, live"),
              Assign(Sig("fl_held", nf), AxisPick("out_axis", aw, tuple(
                  f"held_{a}" for a in range(n)), zero), "… and at the last done"),
              Assign(Sig("y_flags", nf), Choose("done_r", "fl_live", "fl_held"),
                     "flags of axis out_axis: live in the done cycle, then held")]
    at: set[tuple[int, int]] = set()
    valid |= {int(pr.ident.rsplit("_", 1)[1]) for pr in plan.primed}
    head: list[Stmt] = []
    if valid:  # pm only where a stage reads it (no register read, none primed: no pm)
        head += [Blank(), Comment("whether the axis in a stage has run since reset")]
        head += [Assign(Sig(f"pv_{k}", None), BitAt("pm", axis_at(k))) for k in sorted(valid)]
        regs.append(Reg(Sig("pm", depth), "bit a: axis a has run since reset"))
    regs += [Reg(Sig("ob", None), "the output bank shown (flips at done)"),
             Reg(Sig("ib", None), "the input bank the host writes (flips at start)"),
             Reg(Sig("shown", None), "a done since reset: the outputs are valid")]
    # the datapath's stage strobes: state and outputs to the memories, flags per axis
    new_run: list[Clocked] = []
    for x in run:
        if isinstance(x, When) and x.cond == "accept":
            new_run.append(When("in_we", tuple(Store(f"im_{i.name}", "iw_addr", i.name)
                                               for i in nl.inputs if i.name not in nl.unread),
                                comment="the host writes an axis's input codes"))
            new_run.append(When("tok", tuple(entry), comment="an axis enters"))
            continue
        if isinstance(x, Sequence):
            new_run.append(Sequence(S, "tok"))
            new_run.append(Load("ax_1", "ia_now"))
            new_run += [Load(f"ax_{k}", f"ax_{k - 1}") for k in range(2, S + 1)]
            continue
        if isinstance(x, LoadBit):  # done once the last axis leaves; then its outputs show
            new_run.append(Load("done_r", "done_n"))
            new_run.append(When("done_n", (Load("ob", "ob_w"), SetOne("shown"))))
            new_run.append(When("done_r", tuple(Load(f"held_{a}", f"sticky_{a}")
                                                for a in range(n)),
                                comment="the flags of the period just done, held"))
            continue
        if isinstance(x, When) and x.strobe is not None:
            k = x.strobe
            items: list[Clocked] = []
            for y in x.body:
                if isinstance(y, Load) and (y.dst.startswith("s_") or y.dst.startswith("o_")) \
                        and k == S and y.dst[2:] in {*(r.name for r in nl.registers),
                                                     *nl.outputs}:
                    continue  # to the memories at their source's stage instead
                if isinstance(y, Load) and y.src.startswith("q_") and y.src[2:] in dead:
                    continue  # a value nothing reads any more: not written (occupancy)
                if isinstance(y, SetFlag):
                    for a in range(n):
                        at.add((k, a))
                        items.append(When(f"at_{k}_{a}", (SetFlag(y.j, y.ov, f"sticky_{a}"),)))
                elif isinstance(y, SetOne):
                    items += [SetBitAt("pm", axis_at(k))] if valid else []
                else:
                    items.append(y)
            items += by_stage.pop(k, [])
            if items:
                new_run.append(When("ph", tuple(items), k, x.comment))
            continue
        new_run.append(x)
    for k in sorted(by_stage):  # stages that had no strobe of their own
        new_run.append(When("ph", tuple(by_stage[k]), k, f"stage {k}"))
    # the axis has run since reset: set as it leaves the last stage (primed's place)
    last = next((i for i, x in enumerate(new_run) if isinstance(x, When) and x.strobe == S),
                None)
    if valid and last is None:
        new_run.append(When("ph", (SetBitAt("pm", axis_at(S)),), S, f"stage {S}"))
    elif valid and last is not None:
        strobe = new_run[last]
        assert isinstance(strobe, When)
        if not any(isinstance(y, SetBitAt) for y in strobe.body):
            new_run[last] = When("ph", (*strobe.body, SetBitAt("pm", axis_at(S))), S,
                                 strobe.comment)
    new_run += [When("cnt", (Load("gap", "gap_dec"),)),
                When("adv", (Load("ia", "ia_inc"), Load("gap", "II_GAP"))),
                When("adv_last", (Clear("issuing", None),)),
                When("accept", (SetOne("issuing"), Load("ia", "ONE"), Load("gap", "II_GAP"),
                                Load("ib", "ib_w")))]
    head += [Assign(Sig(f"at_{k}_{a}", None), IsAxis(f"ax_{k}", aw, a))
             for k, a in sorted(at)]
    return regs, mems, head + body + wires, new_run


def build(plan: HdlPlan) -> Module:
    """The statements of the plan's datapath."""
    nl = plan.nl
    read = {o.src for c in nl.computing for i, o in enumerate(c.operands)
            if c.name not in plan.shift_adds or i == plan.shift_adds[c.name].operand}
    consts = tuple(Const(f"K_{k.name}", k.word.width, k.raw, f"{k.word} = {k.raw}·2^"
                         f"{-k.word.frac} ~ {k.value:.9g}: {k.doc}")
                   for k in nl.consts if k.name in read and not k.per_axis)  # a shift-add
    # spells its constant; a per-axis constant is one per axis, read by the stage's axis
    consts += tuple(Const(const_of_axis(k.name, a), k.word.width, r,
                          f"{k.word} = {r}·2^{-k.word.frac} ~ {v:.9g} on axis {a}: {k.doc}")
                    for k in nl.per_axis if k.name in read
                    for a, (r, v) in enumerate(zip(k.axis_raws, k.axis_values, strict=True)))
    roms = tuple(table_rom(r) for r in ir_roms(nl))  # each once, shared by its readers
    if plan.axes == 1:
        if nl.per_axis:
            raise ValueError("per-axis constants need a datapath of several axes")
        return Module(consts, tuple(_registers(plan)), tuple(_body(plan)), _process(plan),
                      roms)
    proc = _process(plan)
    regs, mems, body, run = _axes_parts(plan, _axis_consts(plan) + _body(plan),
                                        list(proc.run))
    outs = {f"o_{o}" for o in nl.outputs}
    read = {r.ident for cp in plan.cells for r in cp.reads} | {p.src for p in plan.primed}
    read |= {f"n_{o}" for o in nl.outputs}
    # a value registered only for the period end (the memories now take it in its stage):
    # no register
    keep = [r for r in _registers(plan) if r.sig.name not in outs and not (
        r.sig.name.startswith("n_") and r.sig.name not in read and not plan.shared)]
    reset = tuple(x for x in proc.reset
                  if not (isinstance(x, Clear)
                          and (x.dst in outs or x.dst in ("primed", "sticky"))))
    reset += (Clear("issuing", None), Clear("ia", plan.aw), Clear("gap", gap_width(plan)),
              *([Clear("pm", 1 << plan.aw)] if any(r.sig.name == "pm" for r in regs) else []),
              Clear("ob", None), Clear("ib", None), Clear("shown", None),
              *(Clear(f"sticky_{a}", nl.n_flags) for a in range(plan.axes)),
              *(Clear(f"held_{a}", nl.n_flags) for a in range(plan.axes)))
    if plan.shared:  # a shared register's value read by nothing now (the period end's)
        body = [st for st in body if not (isinstance(st, Assign) and st.sig.name.startswith(
            "n_") and isinstance(st.expr, Slice) and st.sig.name not in read)]
        sliced = {st.expr.src for st in body if isinstance(st, Assign)
                  and isinstance(st.expr, Slice)}
        shared_regs = {plan.register_name(k) for k in range(len(plan.sched.registers or ()))}
        written = _loaded(tuple(run))
        keep = [Reg(r.sig, r.comment, True) if r.sig.name in shared_regs - sliced else r
                for r in keep if r.sig.name not in shared_regs - sliced - written]
        # a shared register as wide as the values still written into it (one that only the
        # period end read was the widest: its top bits would be neither driven nor read)
        live: dict[str, list[str]] = {}
        for k, vals in enumerate(plan.sched.registers or ()):
            live[plan.register_name(k)] = [v for v in vals if f"n_{v}" in read]
        keep = [Reg(dataclasses.replace(r.sig, width=max(nl.word(v).width for v in live[n])),
                    "holds " + ", ".join(live[n]), r.unused)
                if (n := r.sig.name) in live and live[n] else r for r in keep]
    return Module(consts, tuple(keep + regs), tuple(body),
                  Process(reset, tuple(run)), roms, tuple(mems))


def _axis_consts(plan: HdlPlan) -> list[Stmt]:
    """Several axes: each per-axis constant as each stage reads it, the entry of the axis
    in that stage (a multiplexer of the axes' constants: a small ROM indexed by the axis)."""
    out = list[Stmt]()
    per_axis = {k.name: k for k in plan.nl.per_axis}
    for name, stages in axis_const_reads(plan).items():
        k = per_axis[name]
        arms = tuple(const_of_axis(name, a) for a in range(len(k.axis_raws)))
        for at in stages:
            if not out:
                out += [Blank(), Comment("per-axis constants: the entry of the axis in the "
                                         "stage that reads them")]
            out.append(Assign(Sig(const_at_stage(name, at), k.word.width),
                              AxisPick(axis_at(at), plan.aw, arms),
                              f"{name} of the axis in stage {at}"))
    return out


def _loaded(items: tuple[Clocked, ...]) -> set[str]:
    """Every register a clocked process loads."""
    out: set[str] = set()
    for x in items:
        if isinstance(x, When):
            out |= _loaded(x.body)
        elif isinstance(x, Load):
            out.add(x.dst)
    return out


def gap_width(plan: HdlPlan) -> int:
    """Bits of the counter of cycles between two axes entering (II − 1 down to 0)."""
    return max(1, (plan.ii - 1).bit_length())
