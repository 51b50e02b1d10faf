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
from typing import assert_never

from ..errors import UserError
from ..fixedpoint.fxtype import Overflow, Round
from ..netlist.ir import (
    Add,
    Align,
    CellProgram,
    Compare,
    FitTo,
    Gate,
    Lit,
    Mul,
    Neg,
    Prim,
    Ref,
    Report,
    RomRead,
    RoundTo,
    Select,
    ShiftDown,
    Sub,
    Tmp,
    Val,
    programs,
    roms,
)
from ..netlist.netlist import BOOL, Kind, Logic, Netlist, Prime, Word, signed_bits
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


def temp_type(w: Word, rnd: Round = Round.TRUNCATE) -> str:
    """The type of a cell program's temporary (a signed word that holds every value it
    takes: its overflow mode never acts); a rounded value's with its rounding mode."""
    mode = "" if rnd is Round.TRUNCATE else f",{rnd.ap}"  # (AP_TRN, AP_WRAP: the defaults)
    return f"ap_fixed<{w.width},{w.iwl}{mode}>"


@dataclass(frozen=True)
class HlsNode:
    """Finished C++ for one step of the body (the template only places these lines)."""

    comments: list[str]
    lines: list[str]


def _tname(name: str) -> str:
    return f"{name}_t"


def check_hls_names(nl: Netlist) -> None:
    """Node names are C identifiers and every emitted identifier is distinct (the
    prefixes K_, reg_, n_, e_, l_, q_, d_ differ; typedef suffixes might not)."""
    names_all = [*(i.name for i in nl.inputs), *(k.name for k in nl.consts),
                 *(t.name for t in nl.tables), *(r.name for r in nl.registers),
                 *(c.name for c in nl.computing)]
    for n in names_all:
        if not _IDENT.fullmatch(n):
            raise UserError(f"HLS target: node name {n!r} is not a C identifier; rename "
                            "the node")
    seen: set[str] = set(HLS_TAKEN)
    check_io_names(nl, "HLS", seen | {f"n_{c.name}" for c in nl.computing})
    names = [f"{n}_t" for n in names_all]
    names += [n.name for n in nl.inputs] + list(nl.outputs)  # the top function's ports
    for x in names:
        if x in seen:
            raise UserError(f"HLS target: identifier {x} is used twice; rename a node")
        seen.add(x)


def typedefs(nl: Netlist) -> list[tuple[str, str, str]]:
    """(C++ type, name, comment) of every node type, in an order where sources come first:
    inputs, constants, operations, then registers (aliases of their source's type)."""
    out = []
    for i in nl.inputs:
        out.append((ap_type(i.word, Round.HALF_EVEN, Overflow.SATURATE), _tname(i.name),
                    f"{i.word} half-even/saturate: {i.doc}"))
    for k in nl.consts:
        out.append((ap_type(k.word, Round.HALF_EVEN, Overflow.SATURATE), _tname(k.name),
                    f"{k.word}: {k.doc}"))
    for t in nl.tables:
        out.append((ap_type(t.word, Round.HALF_EVEN, Overflow.SATURATE), _tname(t.name),
                    f"{t.word}: {t.doc}"))
    for c in nl.computing:
        if isinstance(c, Logic):
            out.append(("ap_uint<1>", _tname(c.name), f"Boolean: {c.doc}"))
            continue
        out.append((ap_type(c.out, c.rnd, c.ovf), _tname(c.name),
                    f"{c.out} {c.rnd.value}/{c.ovf.value}: {c.doc}"))
    for r in nl.registers:
        out.append((_tname(r.src), _tname(r.name), f"register of {r.src}: {r.doc}"))
    return out


def rom_arrays(nl: Netlist) -> list[tuple[str, str, int, list[str], str]]:
    """(C++ word type, array name, length, literals, comment) of every ROM a table read
    reads (:func:`fxp_bilateral.netlist.ir.roms`)."""
    out = []
    for r in roms(nl):
        w = signed_bits(*r.words)
        out.append((f"ap_int<{w}>", f"{r.name}_", len(r.words),
                    [int_literal(v) for v in r.words],
                    f"{r.table} {r.what}, {nl.table(r.table).word}, at {r.word}"))
    return out


def const_decls(nl: Netlist) -> list[tuple[str, str, str]]:
    """(type, name, initializer) of every constant, built from its raw word; a per-axis
    constant: an array of the axes, indexed by the axis loop's a (a ROM of the axes)."""
    out = []
    for k in nl.consts:
        word = f"ap_{'' if k.word.signed else 'u'}int<{k.word.width}>"
        inits = [f"fxpb_from_raw<{_tname(k.name)}>({word}({int_literal(r, k.word.signed)}))"
                 for r in k.raws]
        if k.per_axis:
            out.append((_tname(k.name), f"K_{k.name}[FXPB_N_AXES]",
                        "{" + ", ".join(inits) + "}"))
        else:
            out.append((_tname(k.name), f"K_{k.name}", inits[0]))
    return out


def const_comments(nl: Netlist) -> list[str]:
    """A comment line per constant: its word, raw integer(s) and value(s)."""
    return [f"{k.word} = {k.raw}·2^{-k.word.frac} ~ {k.value:.9g}: {k.doc}"
            if not k.per_axis else
            f"{k.word} per axis = {', '.join(map(str, k.raws))}·2^{-k.word.frac} ~ "
            f"{', '.join(f'{v:.9g}' for v in k.axis_values)}: {k.doc}"
            for k in nl.consts]


class HlsEmitter:
    """Names, types, literals and statements of the HLS C++ code of a netlist."""

    def __init__(self, nl: Netlist, axes: int = 1) -> None:
        self.nl = nl
        #: the state's index: several axis pairs keep every register, primed and sticky
        #: per axis, in arrays indexed by the axis loop's a
        self.ax = "[a]" if axes > 1 else ""
        self.per_axis = {k.name for k in nl.per_axis}  # per-axis constants (axes > 1)
        check_hls_names(nl)

    # --- names ------------------------------------------------------------------------------
    @staticmethod
    def tname(name: str) -> str:
        return _tname(name)

    def ref(self, name: str) -> str:
        k = self.nl.kind(name)
        if k is Kind.CONST:  # a per-axis constant: its entry of the axis loop's axis a
            return f"K_{name}[a]" if name in self.per_axis else f"K_{name}"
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

    # --- types ------------------------------------------------------------------------------
    def typedefs(self) -> list[tuple[str, str, str]]:
        """(C++ type, name, comment) of every node type (:func:`typedefs`)."""
        return typedefs(self.nl)

    def roms(self) -> list[tuple[str, str, int, list[str], str]]:
        """Every ROM a table read reads (:func:`rom_arrays`)."""
        return rom_arrays(self.nl)

    # --- statements: the cell programs (netlist/ir.py), primitive by primitive -----------------
    def spell(self, r: Ref) -> str:
        """A value as a primitive reads it: a netlist value (unsigned ones through a signed
        type one bit wider), a temporary (``<tag>_<cell>_``), a literal from its raw word."""
        if isinstance(r, Lit):
            return f"fxpb_from_raw<{temp_type(r.word)}>(ap_int<{r.word.width}>" \
                   f"({int_literal(r.value)}))"
        if isinstance(r, Tmp):
            return f"{r.name}_"
        if self.nl.kind(r.name) is Kind.LOGIC:
            return self.ref(r.name)
        return self.signed_ref(r.name)

    def let(self, d: Tmp | Val, e: str, ctype: str | None = None) -> list[str]:
        """``const <type> <dst> = e;``: a temporary in its word's type (or ``ctype``), the
        cell's value in its node type."""
        if isinstance(d, Tmp):
            t = ctype or ("bool" if d.word == BOOL else temp_type(d.word))
            return [f"const {t} {d.name}_ = {e};"]
        return [f"const {self.tname(d.name)} n_{d.name} = {e};"]

    def prim(self, p: Prim) -> list[str]:
        """One primitive's statements."""
        v = self.spell
        match p:
            case Align(dst=d, src=src):  # a value-preserving conversion (dst holds it)
                return self.let(d, f"{temp_type(d.word)}({v(src)})")
            case Add(dst=d, a=a, b=b):
                return self.let(d, f"{v(a)} + {v(b)}")
            case Sub(dst=d, a=a, b=b):
                return self.let(d, f"{v(a)} - {v(b)}")
            case Neg(dst=d, a=a):
                return self.let(d, f"-{v(a)}")
            case Mul(dst=d, a=a, b=b):
                return self.let(d, f"{v(a)} * {v(b)}")
            case Compare(dst=d, op=op, a=a, b=b):
                return self.let(d, f"({v(a)} {op} {v(b)})")
            case Gate(dst=d, op=op, a=a, b=b):
                return self.let(d, f"!{v(a)}" if b is None else
                                f"({v(a)} {'&&' if op == 'and' else '||'} {v(b)})")
            case Select(dst=d, cond=c, a=a, b=b):
                t = temp_type(d.word)
                return self.let(d, f"{v(c)} ? {t}({v(a)}) : {t}({v(b)})")
            case ShiftDown(dst=d, a=a):  # dst has n fraction bits fewer: AP_TRN floors
                return self.let(d, f"{temp_type(d.word)}({v(a)})")
            case RomRead(dst=d, rom=rom, index=i):
                return self.let(d, f"fxpb_from_raw<{temp_type(d.word)}>(ap_int<{d.word.width}>"
                                   f"({rom}_[{v(i)}.to_int()]))")
            case RoundTo(dst=d, a=a, rnd=rnd):  # the conversion rounds by the type's mode
                return self.let(d, v(a), temp_type(d.word, rnd))
            case FitTo(dst=d, a=a, check=check, flag=flag):  # the node type's overflow mode
                out = self.let(d, v(a))
                if check is not None:
                    assert isinstance(a, Tmp)
                    out.append(f"ovf[{flag}] = {v(a)} != {temp_type(a.word)}(n_{d.name});")
                return out
            case Report(cond=c):
                return [f"(void){v(c)}; // the HLS top has no actuator-saturation output"]
            case _:
                assert_never(p)

    def cell(self, prog: CellProgram) -> HlsNode:
        c = prog.cell
        lines = [x for p in prog.prims for x in self.prim(p)]
        if isinstance(c, Logic):
            return HlsNode([c.describe()] + ([f"  {c.doc}"] if c.doc else []), lines)
        comments = [
            f"{c.describe()}; {ap_type(c.out, c.rnd, c.ovf)}",
            f"  exact {notation(c.exact.width, c.exact.iwl)}, {c.rounding_words()} to "
            f"{notation(c.rounded.width, c.rounded.iwl)}, fit to {c.out}",
        ]
        if c.doc:
            comments.append(f"  {c.doc}")
        return HlsNode(comments, lines)

    def body(self) -> list[HlsNode]:
        out = []
        progs = {p.name: p for p in programs(self.nl)}
        for st in self.nl.order:
            if isinstance(st, Prime):
                out.append(HlsNode(
                    [f"{st.register}: x[k-1] = x[k] on the first step (no start-up kick)"],
                    [f"if (!primed{self.ax})",
                     f"    reg_{st.register}{self.ax} = {self.ref(st.src)};"]))
            else:
                out.append(self.cell(progs[st.name]))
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
            "consts": const_decls(nl),
            "roms": e.roms(),
            "const_comments": const_comments(nl),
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

