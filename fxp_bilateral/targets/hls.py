"""HLS C++ target: a Vitis-HLS-style top function ``fxpb_top`` on ``ap_fixed`` types.

Files: ``fxpb_top.h`` (one typedef per node with the node's own rounding and overflow modes,
the I/O and flag types, the prototype), ``fxpb_top.cpp`` (the top function) and
``fxpb_tb.cpp`` (a self-checking testbench with the C testbench's CLI and output contract).

Every quantized node is computed in three explicit steps, with every width chosen
here, in Python, from the operands' ranges, so that no result depends on ap_fixed's promotion
rules:

1. ``e_<n>`` of type ``<n>_ex_t``: the exact result. Its fraction bits are the node's exact
   fraction bits F (``Design.exact_frac``) and its word holds the aligned operands and every
   possible result, so its AP_TRN/AP_WRAP modes never act (and is wider than the rounding
   shift, which the Xilinx conversion needs);
2. ``q_<n>`` of type ``<n>_rd_t``: rounded to the node's fraction bits by the node's rounding
   mode, with integer bits enough for every rounded value and every value of the node type
   (AP_WRAP never acts);
3. ``n_<n>`` of the node type ``<n>_t``: the node's overflow mode fits the word length; the
   sticky flag is ``q_<n> != <n>_rd_t(n_<n>)`` (the value changed: it saturated or wrapped),
   a comparison within one signed type.

Operands of unsigned types enter products and negations through a signed type one bit
wider: the Xilinx headers' mixed-signedness operators are not relied on (their comparisons
of a signed with an unsigned word of equal fraction bits are wrong).

Constants are built from their raw two's complement words (``range()`` assignment), never from
a floating-point literal.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError
from ..fixedpoint.fxtype import Overflow, Round
from ..model.graph import Op
from ..netlist.netlist import Cell, Kind, Logic, Netlist, Prime, Word, signed_bits
from ..templating import render
from .base import (
    GeneratedFile,
    Target,
    Testbench,
    check_io_names,
    header_lines,
    run_tool,
    vector_columns,
    wrap_call,
)

_OPS = {Op.ADD: "+", Op.SUB: "-", Op.MUL: "*"}
_CMP = {Op.LT: "<", Op.LE: "<=", Op.GT: ">", Op.GE: ">=", Op.EQ: "==", Op.NE: "!="}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: identifiers the generated HLS C++ declares beside the nodes' (no I/O may take one)
HLS_TAKEN = frozenset({"fxpb_adc_t", "fxpb_dac_t", "fxpb_flags_t", "fxpb_top", "fxpb_from_raw",
                       "fxpb_zero",
                       "ovf", "sticky", "primed", "reset", "flags"})


def int_literal(v: int, signed: bool = True) -> str:
    """A C++ integer literal of type int, long long or unsigned long long for ``v``."""
    if signed and -(2**31) <= v < 2**31:
        return str(v)
    if signed and v == -(2**63):
        return "(-9223372036854775807LL - 1)"
    if signed and -(2**63) < v < 2**63:
        return f"{v}LL"
    if not signed and 0 <= v < 2**64:
        return f"{v}ULL"
    raise ValueError(f"literal {v} does not fit a 64-bit integer")


def fixed(w: int, i: int, q: str = "AP_TRN", o: str = "AP_WRAP") -> str:
    return f"ap_fixed<{w},{i},{q},{o}>"


def notation(w: int, i: int) -> str:
    """LabVIEW notation of a signed type of any width (FxType stops at 64 bits)."""
    return f"<±{w},{i}>"


def ap_type(w: Word, rnd: Round = Round.TRUNCATE, ovf: Overflow = Overflow.WRAP) -> str:
    """The Xilinx type of a word with its modes, e.g. ``ap_fixed<16,4,AP_RND_CONV,AP_SAT>``."""
    return f"ap_{'' if w.signed else 'u'}fixed<{w.width},{w.iwl},{rnd.ap},{ovf.ap}>"


@dataclass(frozen=True)
class HlsNode:
    """Finished C++ for one step of the body (the template only places these lines)."""

    comments: list[str]
    lines: list[str]


class HlsEmitter:
    """Names, types, literals and statements of the HLS C++ code of a netlist."""

    def __init__(self, nl: Netlist, axes: int = 1) -> None:
        self.nl = nl
        #: the state's index: several axis pairs keep every register, primed and sticky
        #: per axis, in arrays indexed by the axis loop's a
        self.ax = "[a]" if axes > 1 else ""
        self._check_names()

    # --- names ------------------------------------------------------------------------------
    @staticmethod
    def tname(name: str) -> str:
        return f"{name}_t"

    def ref(self, name: str) -> str:
        k = self.nl.kind(name)
        if k is Kind.CONST:
            return f"K_{name}"
        if k is Kind.REGISTER:
            return f"reg_{name}{self.ax}"
        return f"n_{name}"

    def signed_ref(self, name: str) -> str:
        """``ref(name)``, through a signed type one bit wider when the type is unsigned (the
        Xilinx headers' mixed-signedness products are not relied on)."""
        w = self.nl.word(name)
        if w.signed:
            return self.ref(name)
        sw = w.as_signed()
        return f"{fixed(sw.width, sw.iwl)}({self.ref(name)})"

    def _check_names(self) -> None:
        """Node names are C identifiers and every emitted identifier is distinct (the
        prefixes K_, reg_, n_, e_, l_, q_, d_ differ; typedef suffixes might not)."""
        nl = self.nl
        names_all = [*(i.name for i in nl.inputs), *(k.name for k in nl.consts),
                     *(t.name for t in nl.tables), *(r.name for r in nl.registers),
                     *(c.name for c in nl.computing)]
        for n in names_all:
            if not _IDENT.fullmatch(n):
                raise UserError(f"HLS target: node name {n!r} is not a C identifier; rename "
                                "the node")
        seen: set[str] = set(HLS_TAKEN)
        check_io_names(nl, "HLS", seen | {f"n_{c.name}" for c in nl.computing})
        names = [self.tname(n) for n in names_all]
        names += [f"{c.name}_ex_t" for c in nl.computing]
        names += [f"{c.name}_rd_t" for c in nl.cells]
        names += [f"{c.name}_ix_t" for c in nl.cells if c.index is not None]
        names += [n.name for n in nl.inputs] + list(nl.outputs)  # the top function's ports
        for x in names:
            if x in seen:
                raise UserError(f"HLS target: identifier {x} is used twice; rename a node")
            seen.add(x)

    # --- types ------------------------------------------------------------------------------
    def typedefs(self) -> list[tuple[str, str, str]]:
        """(C++ type, name, comment) of every node type, in an order where sources come first:
        inputs, constants, operations, then registers (aliases of their source's type)."""
        nl = self.nl
        out = []
        for i in nl.inputs:
            out.append((ap_type(i.word, Round.HALF_EVEN, Overflow.SATURATE), self.tname(i.name),
                        f"{i.word} half-even/saturate: {i.doc}"))
        for k in nl.consts:
            out.append((ap_type(k.word, Round.HALF_EVEN, Overflow.SATURATE), self.tname(k.name),
                        f"{k.word}: {k.doc}"))
        for t in nl.tables:
            out.append((ap_type(t.word, Round.HALF_EVEN, Overflow.SATURATE), self.tname(t.name),
                        f"{t.word}: {t.doc}"))
        for c in nl.computing:
            if isinstance(c, Logic):
                out.append(("ap_uint<1>", self.tname(c.name), f"Boolean: {c.doc}"))
                continue
            out.append((ap_type(c.out, c.rnd, c.ovf), self.tname(c.name),
                        f"{c.out} {c.rnd.value}/{c.ovf.value}: {c.doc}"))
        for r in nl.registers:
            out.append((self.tname(r.src), self.tname(r.name), f"register of {r.src}: {r.doc}"))
        return out

    def step_typedefs(self) -> list[tuple[str, str, str]]:
        """(C++ type, name, comment) of the exact and rounded type of every cell."""
        out = []
        for c in self.nl.computing:
            if c.exact is None:  # AND, OR, NOT
                continue
            ex = c.exact
            out.append((fixed(ex.width, ex.iwl), f"{c.name}_ex_t",
                        f"{c.name} exact: {notation(ex.width, ex.iwl)}, {ex.frac} fraction bits"))
            if isinstance(c, Logic):
                continue
            rd = c.rounded
            out.append((fixed(rd.width, rd.iwl, c.rnd.ap), f"{c.name}_rd_t",
                        f"{c.name} rounded {c.rnd.value}: {notation(rd.width, rd.iwl)}"))
            if c.index is not None:
                W, F = ex.width, c.index.frac
                out.append((fixed(W, W - F), f"{c.name}_ix_t",
                            f"{c.name} index: {notation(W, W - F)}, {F} fraction bits"))
        return out

    def roms(self) -> list[tuple[str, str, int, list[str], str]]:
        """(C++ word type, array name, length, literals, comment) of every ROM a table read
        reads: a table's raw entries (TVAL) and its raw steps (TDELTA)."""
        reads = {(c.op, c.index.table) for c in self.nl.cells if c.index is not None}
        out = []
        for t in self.nl.tables:
            for op, suffix, vals, what in ((Op.TVAL, "raw", t.raws, "entries"),
                                           (Op.TDELTA, "draw", t.deltas, "steps")):
                if (op, t.name) in reads:
                    w = signed_bits(*vals)
                    out.append((f"ap_int<{w}>", f"{t.name}_{suffix}", len(vals),
                                [int_literal(v) for v in vals], f"{t.name} {what}, {t.word}"))
        return out

    def consts(self) -> list[tuple[str, str, str]]:
        """(type, name, initializer) of every constant, built from its raw word."""
        out = []
        for k in self.nl.consts:
            word = f"ap_{'' if k.word.signed else 'u'}int<{k.word.width}>"
            lit = int_literal(k.raw, k.word.signed)
            out.append((self.tname(k.name), f"K_{k.name}",
                        f"fxpb_from_raw<{self.tname(k.name)}>({word}({lit}))"))
        return out

    def const_comments(self) -> list[str]:
        return [f"{k.word} = {k.raw}·2^{-k.word.frac} ~ {k.value:.9g}: {k.doc}"
                for k in self.nl.consts]

    # --- statements ---------------------------------------------------------------------------
    def logic(self, c: Logic) -> HlsNode:
        """A Boolean cell: ap_uint<1>, from the aligned comparison or &, |, not."""
        name, t = c.name, self.tname(c.name)
        if c.op in _CMP:
            ex = f"{name}_ex_t"
            a, b = (self.signed_ref(o.src) for o in c.operands)
            e = f"({ex}({a}) {_CMP[c.op]} {ex}({b}))"
        elif c.op is Op.NOT:
            e = f"({self.ref(c.operands[0].src)} == 0)"
        else:
            a, b = (self.ref(o.src) for o in c.operands)
            e = f"{a} {'&' if c.op is Op.AND else '|'} {b}"
        return HlsNode([c.describe()] + ([f"  {c.doc}"] if c.doc else []),
                       [f"const {t} n_{name} = {e};"])

    def node(self, c: Cell) -> HlsNode:
        name = c.name
        ex, rd = f"{name}_ex_t", f"{name}_rd_t"
        refs = [self.ref(o.src) if self.nl.kind(o.src) is Kind.LOGIC else
                self.signed_ref(o.src) for o in c.operands]
        a = refs[0]
        b = refs[1] if len(refs) > 1 else ""
        sa = c.operands[0].shift
        sb = c.operands[1].shift if len(c.operands) > 1 else 0
        e = f"e_{name}"
        aligned = f"operands aligned by <<{sa}, <<{sb}"
        if c.op is Op.MUL:
            lines = [f"const {ex} {e} = {a} * {b};"]
            how = "full product"
        elif c.op is Op.NEG:
            lines = [f"const {ex} {e} = -{a};"]
            how = "negation"
        elif c.op in (Op.ADD, Op.SUB):
            lines = [f"const {ex} {e} = {ex}({a}) {_OPS[c.op]} {ex}({b});"]
            how = aligned
        elif c.op is Op.CLAMP:  # as min(max(a, -lim), lim)
            lim = f"l_{name}"
            lines = [f"{ex} {e} = {a};", f"const {ex} {lim} = {b};",
                     f"if ({e} < -{lim})", f"    {e} = -{lim};",
                     f"if ({e} > {lim})", f"    {e} = {lim};"]
            how = aligned
        elif c.op is Op.ABS:
            lines = [f"{ex} {e} = {a};", f"if ({e} < 0)", f"    {e} = -{e};"]
            how = "magnitude"
        elif c.op in (Op.MIN, Op.MAX):
            lim = f"l_{name}"
            cmp = "<" if c.op is Op.MIN else ">"
            lines = [f"{ex} {e} = {ex}({a});", f"const {ex} {lim} = {ex}({b});",
                     f"if ({lim} {cmp} {e})", f"    {e} = {lim};"]
            how = aligned
        elif c.op is Op.SELECT:
            lines = [f"const {ex} {e} = ({a} == 1) ? {ex}({b}) : {ex}({refs[2]});"]
            how = f"operands aligned by <<{c.operands[1].shift}, <<{c.operands[2].shift}"
        else:  # a table read: the grid point below the clamped index
            ix = c.index
            assert ix is not None
            it, tc, i = f"{name}_ix_t", f"t_{name}", f"i_{name}"
            lines = [f"{it} {tc} = {it}({a});",
                     f"if ({tc} < 0)", f"    {tc} = 0;",
                     f"else if ({tc} > {ix.n - 1})", f"    {tc} = {ix.n - 1};",
                     f"int {i} = {tc}.to_int();",
                     f"if ({i} > {ix.n - 2})", f"    {i} = {ix.n - 2};"]
            if c.op is Op.TFRAC:
                lines.append(f"const {ex} {e} = {tc} - {it}({i});")
            else:
                rom = f"{ix.table}_{'raw' if c.op is Op.TVAL else 'draw'}"
                lines.append(f"const {ex} {e} = fxpb_from_raw<{ex}>(ap_int<{c.exact.width}>"
                             f"({rom}[{i}]));")
            how = f"table {ix.table}, {ix.n} entries, index with {ix.frac} fraction bits"
        lines += [f"const {rd} q_{name} = {e};",
                  f"const {self.tname(name)} n_{name} = q_{name};"]
        if c.check is not None:
            lines.append(f"ovf[{c.flag}] = q_{name} != {rd}(n_{name});")
        w_ex, w_rd = c.exact, c.rounded
        comments = [
            f"{c.describe()}; {ap_type(c.out, c.rnd, c.ovf)}",
            f"  exact {notation(w_ex.width, w_ex.iwl)} ({how}), {c.rounding_words()} to "
            f"{notation(w_rd.width, w_rd.iwl)}, fit to {c.out}",
        ]
        if c.doc:
            comments.append(f"  {c.doc}")
        return HlsNode(comments, lines)

    def body(self) -> list[HlsNode]:
        out = []
        for st in self.nl.order:
            if isinstance(st, Prime):
                out.append(HlsNode(
                    [f"{st.register}: x[k-1] = x[k] on the first step (no start-up kick)"],
                    [f"if (!primed{self.ax})",
                     f"    reg_{st.register}{self.ax} = {self.ref(st.src)};"]))
            else:
                out.append(self.node(st) if isinstance(st, Cell) else self.logic(st))
        return out

    def updates(self) -> list[str]:
        """Register updates at the end of a period (sources are computed nodes: the graph
        has no register chains, so the update order does not matter)."""
        return [f"reg_{r.name}{self.ax} = {self.ref(r.src)};" for r in self.nl.registers]


def _io_bits(words: list[Word], what: str) -> int:
    """The common word length of the I/O codes (integers: fraction bits 0)."""
    types = set(words)
    if len(types) != 1:
        raise ValueError(f"HLS target: the {what} codes have different types "
                         f"{sorted(map(str, types))}")
    t = types.pop()
    if t.frac != 0 or not t.signed:
        raise ValueError(f"HLS target: the {what} codes must be signed integers, not {t}")
    return t.width


class HlsTarget(Target):
    name = "hls"
    hash_file = "fxpb_top.h"

    def files(self) -> list[GeneratedFile]:
        nl = self.netlist
        axes = self.options.axes
        e = HlsEmitter(nl, axes)
        nq = nl.n_flags
        if nq == 0:
            raise ValueError("HLS target: needs a quantized node")
        ii = self.options.period_cycles
        ctx = {
            "header": header_lines(nl, self.options, "Vitis HLS top function of the "
                                   "bit-accurate fixed-point controller."),
            "tb_header": header_lines(nl, self.options, "Self-checking testbench of the HLS "
                                      "controller."),
            "design_hash": nl.design_hash,
            "n_flags": nq,
            "has_primed": nl.has_primed,
            "flag_names": list(nl.flag_names),
            "adc_bits": _io_bits([i.word for i in nl.inputs], "ADC"),
            "dac_bits": _io_bits([nl.cell(o).out for o in nl.outputs], "DAC"),
            "in_ports": [i.name for i in nl.inputs],
            "out_ports": [(o, f"n_{o}") for o in nl.outputs],
            "columns": vector_columns(nl),
            "top_sig": wrap_call("void fxpb_top", [f"fxpb_adc_t {i.name}" for i in nl.inputs]
                                 + [f"fxpb_dac_t *{o}" for o in nl.outputs]
                                 + ["fxpb_flags_t *flags", "bool reset"]),
            "tb_call": wrap_call("fxpb_top", [f"fxpb_adc_t(in[{k}])"
                                              for k in range(len(nl.inputs))]
                                 + [f"&got[{k}]" for k in range(len(nl.outputs))]
                                 + ["&got_flags", "k == 0"], ";", indent=8),
            "typedefs": e.typedefs(),
            "step_typedefs": e.step_typedefs(),
            "consts": e.consts(),
            "roms": e.roms(),
            "const_comments": e.const_comments(),
            "registers": [(e.tname(r.name), f"reg_{r.name}", f"{r.word}: {r.doc}")
                          for r in nl.registers],
            "inputs": [(e.tname(i.name), f"n_{i.name}", i.name) for i in nl.inputs],
            "body": e.body(),
            "updates": e.updates(),
            "ii": ii,
            "f_clk_mhz": self.options.clock_hz // 1_000_000,
            "axes": axes,
            "pad": "    " if axes == 1 else "        ",
        }
        if axes > 1:  # every port an array indexed by axis, one call per period
            ctx["top_sig"] = wrap_call(
                "void fxpb_top", [f"const fxpb_adc_t {i.name}[FXPB_N_AXES]" for i in nl.inputs]
                + [f"fxpb_dac_t {o}[FXPB_N_AXES]" for o in nl.outputs]
                + ["fxpb_flags_t flags[FXPB_N_AXES]", "bool reset"])
            ctx["tb_call"] = wrap_call(
                "fxpb_top", [f"in{k}" for k in range(len(nl.inputs))]
                + [f"got{k}" for k in range(len(nl.outputs))] + ["got_flags", "k == 0"],
                ";", indent=8)
        return [
            GeneratedFile("fxpb_top.h", render("hls/fxpb_top.h.j2", **ctx)),
            GeneratedFile("fxpb_top.cpp", render("hls/fxpb_top.cpp.j2", **ctx)),
            GeneratedFile("fxpb_tb.cpp", render("hls/fxpb_tb.cpp.j2", **ctx)),
        ]

    @classmethod
    def testbenches(cls, sanitize: bool = False) -> list[Testbench]:
        return [GxxTestbench()]


CXX_FLAGS = ["-std=c++14", "-O2", "-Wall"]


class GxxTestbench(Testbench):
    """The HLS testbench compiled with g++ against Xilinx's ap_types headers."""

    name = "g++"
    tools = ("g++",)
    needs_ap_types = True

    def build(self, src: Path, work: Path, tools: dict[str, str]) -> list[str]:
        exe = work / "tb_hls"
        run_tool([tools["g++"], *CXX_FLAGS, "-isystem", tools["ap_types"], "-o", str(exe),
                  str(src / "fxpb_top.cpp"), str(src / "fxpb_tb.cpp")], "hls")
        return [str(exe)]

