"""HLS C++ target: a Vitis-HLS-style top function ``fxpb_top`` on ``ap_fixed`` types (SPEC §7).

Files: ``fxpb_top.h`` (one typedef per node with the node's own rounding and overflow modes,
the I/O and flag types, the prototype), ``fxpb_top.cpp`` (the top function) and
``fxpb_tb.cpp`` (a self-checking testbench with the C testbench's CLI and output contract).

Every quantized node is computed in three explicit steps (SPEC §5), with every width chosen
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

from ..design import Design
from ..fxtype import FxType
from ..graph import Node, Op
from ..templating import render
from .base import (
    OVF_NAMES,
    ROUND_NAMES,
    GeneratedFile,
    Generator,
    NodeFacts,
    header_lines,
    node_facts,
    register,
)

#: PXI-7841R FPGA top-level clock; a 20 µs control period is 800 cycles (SPEC §7)
F_CLK_HZ = 40_000_000
_OPS = {Op.ADD: "+", Op.SUB: "-", Op.MUL: "*"}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def signed_bits(*values: int) -> int:
    """Fewest two's complement bits holding every one of ``values`` (at least 1)."""
    return max((v if v >= 0 else ~v).bit_length() for v in values) + 1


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


@dataclass(frozen=True)
class Widths:
    """The explicit intermediate types of one node (SPEC §5 steps), computed from ranges."""

    ex_w: int  #: word of the exact result (fraction bits = frac_in)
    ex_i: int
    rd_w: int  #: word of the rounded value (fraction bits = the node's)
    rd_i: int


def node_widths(f: NodeFacts) -> Widths:
    """Words that hold the aligned operands, the exact result and the rounded result."""
    # the rounding shift stays inside the exact word: the Xilinx conversion reads the bit
    # below the new LSB even when it lies beyond the source's MSB (an assertion in C sim)
    ex_w = max(signed_bits(*f.held), f.sh + 1)
    # the rounded word also holds every value of the node type, so that the flag compares
    # two values of one signed type (ap_fixed's mixed-signedness comparisons are unreliable)
    t = f.t.fx
    rd_w = signed_bits(f.rlo, f.rhi, t.raw_min, t.raw_max)
    return Widths(ex_w, ex_w - f.frac_in, rd_w, rd_w - t.frac)


def period_cycles(d: Design) -> int | None:
    """Clock cycles per control period (Ts · 40 MHz) from the graph's Ts or 1/Ts constant."""
    consts = {n.name: n.value for n in d.graph.consts}
    ts = consts.get("Ts")
    inv = consts.get("inv_Ts")
    if ts is None and inv:
        ts = 1.0 / inv
    if ts is None or ts <= 0:
        return None
    return max(1, round(ts * F_CLK_HZ))


@dataclass(frozen=True)
class HlsNode:
    """Finished C++ for one step of the body (the template only places these lines)."""

    comments: list[str]
    lines: list[str]


class HlsEmitter:
    """Names, types, literals and statements of the HLS C++ code of a design."""

    def __init__(self, d: Design) -> None:
        self.d = d
        self.facts = node_facts(d)
        self.widths = {f.node.name: node_widths(f) for f in self.facts}
        self._check_names()

    # --- names ------------------------------------------------------------------------------
    @staticmethod
    def tname(name: str) -> str:
        return f"{name}_t"

    def ref(self, name: str) -> str:
        n = self.d.graph[name]
        if n.op is Op.CONST:
            return f"K_{name}"
        if n.op is Op.DELAY:
            return f"reg_{name}"
        return f"n_{name}"

    def signed_ref(self, name: str) -> str:
        """``ref(name)``, through a signed type one bit wider when the type is unsigned (the
        Xilinx headers' mixed-signedness products are not relied on)."""
        fx = self.d.fx(name)
        if fx.signed:
            return self.ref(name)
        return f"{fixed(fx.wl + 1, fx.iwl + 1)}({self.ref(name)})"

    def _check_names(self) -> None:
        """Node names are C identifiers and every emitted identifier is distinct (the
        prefixes K_, reg_, n_, e_, l_, q_, d_ differ; typedef suffixes might not)."""
        g = self.d.graph
        for n in g:
            if not _IDENT.fullmatch(n.name):
                raise ValueError(f"HLS target: node name {n.name!r} is not a C identifier")
        seen: set[str] = {"fxpb_adc_t", "fxpb_dac_t", "fxpb_flags_t", "fxpb_top",
                          "fxpb_from_raw", "ovf", "sticky", "primed", "reset", "flags",
                          "dac_m", "dac_s"}
        names = [self.tname(n.name) for n in g]
        names += [f"{f.node.name}_ex_t" for f in self.facts]
        names += [f"{f.node.name}_rd_t" for f in self.facts]
        names += [n.name for n in g.inputs]
        for x in names:
            if x in seen:
                raise ValueError(f"HLS target: identifier {x} is used twice; rename a node")
            seen.add(x)

    # --- types ------------------------------------------------------------------------------
    def node_type(self, n: Node) -> str:
        t = self.d.type_of(n.name)
        return t.fx.ap_type(t.rnd, t.ovf)

    def typedefs(self) -> list[tuple[str, str, str]]:
        """(C++ type, name, comment) of every node type, in an order where sources come first:
        inputs, constants, operations, then registers (aliases of their source's type)."""
        g = self.d.graph
        out = []
        for n in [*g.inputs, *g.consts, *g.quantized]:
            t = self.d.type_of(n.name)
            modes = "" if n.op is Op.CONST else f" {ROUND_NAMES[t.rnd]}/{OVF_NAMES[t.ovf]}"
            out.append((self.node_type(n), self.tname(n.name), f"{t.fx}{modes}: {n.doc}"))
        for r in g.delays:
            src = r.args[0]
            out.append((self.tname(src), self.tname(r.name), f"register of {src}: {r.doc}"))
        return out

    def step_typedefs(self) -> list[tuple[str, str, str]]:
        """(C++ type, name, comment) of the exact and rounded type of every quantized node."""
        out = []
        for f in self.facts:
            w = self.widths[f.node.name]
            name = f.node.name
            out.append((fixed(w.ex_w, w.ex_i), f"{name}_ex_t",
                        f"{name} exact: {notation(w.ex_w, w.ex_i)}, {f.frac_in} fraction bits"))
            out.append((fixed(w.rd_w, w.rd_i, f.t.rnd.ap), f"{name}_rd_t",
                        f"{name} rounded {ROUND_NAMES[f.t.rnd]}: {notation(w.rd_w, w.rd_i)}"))
        return out

    def consts(self) -> list[tuple[str, str, str]]:
        """(type, name, initializer) of every constant, built from its raw word."""
        out = []
        for n in self.d.graph.consts:
            fx = self.d.fx(n.name)
            word = f"ap_{'' if fx.signed else 'u'}int<{fx.wl}>"
            lit = int_literal(self.d.const_raw[n.name], fx.signed)
            out.append((self.tname(n.name), f"K_{n.name}",
                        f"fxpb_from_raw<{self.tname(n.name)}>({word}({lit}))"))
        return out

    def const_comments(self) -> list[str]:
        return [f"{self.d.fx(n.name)} = {self.d.const_raw[n.name]}·2^{-self.d.fx(n.name).frac}"
                f" ~ {n.value:.9g}: {n.doc}" for n in self.d.graph.consts]

    # --- statements ---------------------------------------------------------------------------
    def node(self, f: NodeFacts) -> HlsNode:
        n = f.node
        name = n.name
        ex, rd = f"{name}_ex_t", f"{name}_rd_t"
        w = self.widths[name]
        a = self.signed_ref(n.args[0])
        b = self.signed_ref(n.args[1]) if len(n.args) > 1 else ""
        e = f"e_{name}"
        if n.op is Op.MUL:
            lines = [f"const {ex} {e} = {a} * {b};"]
            how = "full product"
        elif n.op is Op.NEG:
            lines = [f"const {ex} {e} = -{a};"]
            how = "negation"
        elif n.op in (Op.ADD, Op.SUB):
            lines = [f"const {ex} {e} = {ex}({a}) {_OPS[n.op]} {ex}({b});"]
            how = f"operands aligned by <<{f.sa}, <<{f.sb}"
        else:  # CLAMP, as min(max(a, -lim), lim)
            lim = f"l_{name}"
            lines = [f"{ex} {e} = {a};", f"const {ex} {lim} = {b};",
                     f"if ({e} < -{lim})", f"    {e} = -{lim};",
                     f"if ({e} > {lim})", f"    {e} = {lim};"]
            how = f"operands aligned by <<{f.sa}, <<{f.sb}"
        lines += [f"const {rd} q_{name} = {e};",
                  f"const {self.tname(name)} n_{name} = q_{name};"]
        if f.can_overflow:
            lines.append(f"ovf[{f.j}] = q_{name} != {rd}(n_{name});")
        if n.op is Op.NEG:
            expr = f"-{n.args[0]}"
        elif n.op is Op.CLAMP:
            expr = f"clamp({n.args[0]}, ±{n.args[1]})"
        else:
            expr = f"{n.args[0]} {_OPS[n.op]} {n.args[1]}"
        fx = f.t.fx
        shift = (f"round off {f.sh} bit{'s' if f.sh > 1 else ''}" if f.sh > 0 else
                 "no rounding" if f.sh == 0 else f"exact <<{-f.sh}")
        comments = [
            f"{name} = {expr}: {fx} {ROUND_NAMES[f.t.rnd]}/{OVF_NAMES[f.t.ovf]} "
            f"({fx.ap_type(f.t.rnd, f.t.ovf)}), flag bit {f.j}"
            + ("" if f.can_overflow else " (cannot overflow)"),
            f"  exact {notation(w.ex_w, w.ex_i)} ({how}), {shift} to "
            f"{notation(w.rd_w, w.rd_i)}, fit to {fx}",
        ]
        if n.doc:
            comments.append(f"  {n.doc}")
        return HlsNode(comments, lines)

    def body(self) -> list[HlsNode]:
        facts = {f.node.name: f for f in self.facts}
        out = []
        for n in self.d.graph:
            if n.op is Op.DELAY and n.prime:
                out.append(HlsNode(
                    [f"{n.name}: x[k-1] = x[k] on the first step (no start-up kick)"],
                    ["if (!primed)", f"    reg_{n.name} = {self.ref(n.args[0])};"]))
            elif n.name in facts:
                out.append(self.node(facts[n.name]))
        return out

    def updates(self) -> list[str]:
        """Register updates at the end of a period (sources are computed nodes: the graph
        has no register chains, so the update order does not matter)."""
        return [f"reg_{r.name} = {self.ref(r.args[0])};" for r in self.d.graph.delays]


def _io_bits(nodes: list[Node] | tuple[Node, ...], d: Design, what: str) -> int:
    """The common word length of the I/O codes (integers: fraction bits 0)."""
    types = {d.fx(n.name) for n in nodes}
    if len(types) != 1:
        raise ValueError(f"HLS target: the {what} codes have different types {types}")
    t: FxType = types.pop()
    if t.frac != 0 or not t.signed:
        raise ValueError(f"HLS target: the {what} codes must be signed integers, not {t}")
    return t.wl


@register
class HlsGenerator(Generator):
    target = "hls"

    def files(self) -> list[GeneratedFile]:
        d = self.design
        g = d.graph
        e = HlsEmitter(d)
        nq = len(g.quantized)
        if nq == 0 or len(g.inputs) != 2 or len(g.outputs) != 2:
            raise ValueError("HLS target: needs two inputs, two outputs and a quantized node")
        ii = period_cycles(d)
        what = "Vitis HLS top function of the bit-accurate fixed-point controller, robust "
        ctx = {
            "header": header_lines(d, self.config_hash, what + "bilateral control (SPEC 2, 5)."),
            "tb_header": header_lines(d, self.config_hash, "Self-checking testbench of the HLS "
                                      "controller (SPEC 6, 7)."),
            "design_hash": d.hash,
            "n_flags": nq,
            "flag_names": [n.name for n in g.quantized],
            "adc_bits": _io_bits(g.inputs, d, "ADC"),
            "dac_bits": _io_bits([g[o] for o in g.outputs], d, "DAC"),
            "in_m": g.inputs[0].name, "in_s": g.inputs[1].name,
            "out_m": f"n_{g.outputs[0]}", "out_s": f"n_{g.outputs[1]}",
            "typedefs": e.typedefs(),
            "step_typedefs": e.step_typedefs(),
            "consts": e.consts(),
            "const_comments": e.const_comments(),
            "registers": [(e.tname(r.name), f"reg_{r.name}", f"{d.fx(r.name)}: {r.doc}")
                          for r in g.delays],
            "inputs": [(e.tname(n.name), f"n_{n.name}", n.name) for n in g.inputs],
            "body": e.body(),
            "updates": e.updates(),
            "ii": ii,
            "f_clk_mhz": F_CLK_HZ // 1_000_000,
        }
        return [
            GeneratedFile("fxpb_top.h", render("hls/fxpb_top.h.j2", **ctx)),
            GeneratedFile("fxpb_top.cpp", render("hls/fxpb_top.cpp.j2", **ctx)),
            GeneratedFile("fxpb_tb.cpp", render("hls/fxpb_tb.cpp.j2", **ctx)),
        ]
