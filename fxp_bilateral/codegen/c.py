"""C99 target: ``fxpb_controller.{h,c}`` (stdint only, no float) and a self-checking testbench.

Every node computes its exact result in ``int64_t`` — or ``__int128`` where the design needs
more than 62 bits — then rounds and fits it with one helper whose arguments are literals, so
the compiler folds each call to the few instructions that node needs. Signed overflow cannot
happen (the widths are checked in Python) and no negative value is shifted: left shifts are
multiplications by powers of two, right shifts of negatives go through ``~``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..design import Design
from ..graph import Op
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

_RM = {"truncate": "FXPB_TRN", "half-up": "FXPB_RND", "half-even": "FXPB_RND_CONV"}
_OM = {"saturate": "FXPB_SAT", "wrap": "FXPB_WRAP"}
WIDE_BITS = 62  #: above this an exact intermediate is computed in __int128


def int_literal(v: int, wide: bool = False) -> str:
    """A C integer constant for any value of at most 64 bits (INT64_MIN spelled safely)."""
    if v == -(2**63):
        return "(-INT64_C(9223372036854775807) - 1)"
    if not -(2**63) <= v < 2**63:
        raise ValueError(f"literal {v} does not fit int64_t")
    return f"INT64_C({v})"


def pow2(s: int, wide: bool) -> str:
    return f"((fxpb_i128)1 << {s})" if wide else int_literal(1 << s)


@dataclass(frozen=True)
class CNode:
    """Finished C for one quantized node (the template only places these lines)."""

    comment: str
    lines: list[str]


class CEmitter:
    """Computes names, literals and statements of the C code from a design."""

    def __init__(self, d: Design) -> None:
        self.d = d
        self.facts = node_facts(d)
        self.wide = any(f.exact_bits > WIDE_BITS for f in self.facts) or any(
            not d.fx(n.name).fits_int64 for n in d.graph if n.op is not Op.DELAY)

    def ref(self, name: str) -> str:
        n = self.d.graph[name]
        if n.op is Op.CONST:
            return f"FXPB_K_{name}"
        if n.op is Op.DELAY:
            return f"s->{name}"
        if n.op is Op.INPUT:
            return f"(int64_t){name}"
        return f"n_{name}"

    def node(self, f: NodeFacts) -> CNode:
        n = f.node
        wide = f.exact_bits > WIDE_BITS
        ct = "fxpb_i128" if wide else "int64_t"
        a = self.ref(n.args[0])
        b = self.ref(n.args[1]) if len(n.args) > 1 else ""

        def al(x: str, s: int) -> str:
            return f"({ct}){x}" if s == 0 else f"({ct}){x} * {pow2(s, wide)}"

        lines: list[str] = []
        if n.op is Op.MUL:
            lines.append(f"t = ({ct}){a} * {b};" if not wide else f"T = ({ct}){a} * {b};")
        elif n.op is Op.NEG:
            lines.append(("T" if wide else "t") + f" = -({ct}){a};")
        elif n.op in (Op.ADD, Op.SUB):
            sym = "+" if n.op is Op.ADD else "-"
            lines.append(("T" if wide else "t") + f" = {al(a, f.sa)} {sym} {al(b, f.sb)};")
        else:  # CLAMP
            v = "T" if wide else "t"
            lim = "L" if wide else "l"
            lines += [f"{v} = {al(a, f.sa)};", f"{lim} = {al(b, f.sb)};",
                      f"if ({v} > {lim}) {{ {v} = {lim}; *sat = 1; }}",
                      f"else if ({v} < -{lim}) {{ {v} = -{lim}; *sat = 1; }}"]
        rm = _RM[ROUND_NAMES[f.t.rnd]]
        fx = f.t.fx
        var = "T" if wide else "t"
        suffix = "128" if wide else "64"
        if f.can_overflow:
            om = _OM[OVF_NAMES[f.t.ovf]]
            call = (f"fxpb_q{suffix}({var}, {f.sh}, {rm}, {int_literal(fx.raw_min)}, "
                    f"{int_literal(fx.raw_max)}, {om}, {fx.wl}, s->flags, {f.j})")
        else:
            call = f"fxpb_r{suffix}({var}, {f.sh}, {rm})"
        lines.append(f"n_{n.name} = ({self.store_type(n.name)}){call};")
        ops = {Op.ADD: "+", Op.SUB: "-", Op.MUL: "*"}
        if n.op is Op.NEG:
            expr = f"-{n.args[0]}"
        elif n.op is Op.CLAMP:
            expr = f"clamp({n.args[0]}, ±{n.args[1]})"
        else:
            expr = f"{n.args[0]} {ops[n.op]} {n.args[1]}"
        comment = (f"{n.name} = {expr}: {fx} {ROUND_NAMES[f.t.rnd]}/{OVF_NAMES[f.t.ovf]}, "
                   f"flag bit {f.j}" + ("" if f.can_overflow else " (cannot overflow)") +
                   (f"; {n.doc}" if n.doc else ""))
        return CNode(comment, lines)

    def store_type(self, name: str) -> str:
        return "int64_t" if self.d.fx(name).fits_int64 else "fxpb_i128"


@register
class CGenerator(Generator):
    target = "c"

    def files(self) -> list[GeneratedFile]:
        d = self.design
        e = CEmitter(d)
        g = d.graph
        nq = len(g.quantized)
        ctx = {
            "header": header_lines(d, self.config_hash, "Bit-accurate fixed-point controller "
                                   "(C99), robust bilateral control (SPEC 2, 5)."),
            "design_hash": d.hash,
            "wide": e.wide,
            "n_flags": nq,
            "flag_words": (nq + 31) // 32,
            "flag_names": [n.name for n in g.quantized],
            "registers": [(r.name, e.store_type(r.name), str(d.fx(r.name)), r.doc)
                          for r in g.delays],
            "consts": [(n.name, int_literal(d.const_raw[n.name]), str(d.fx(n.name)), n.doc,
                        n.value) for n in g.consts],
            "locals": [(f.node.name, e.store_type(f.node.name)) for f in e.facts],
            "body": self._body(e),
            "updates": [(r.name, e.ref(r.args[0])) for r in g.delays],
            "out_m": f"n_{g.outputs[0]}", "out_s": f"n_{g.outputs[1]}",
            "in_m": g.inputs[0].name, "in_s": g.inputs[1].name,
            "adc_bits": g.inputs[0].io.bits if g.inputs[0].io else 16,
        }
        return [
            GeneratedFile("fxpb_controller.h", render("c/fxpb_controller.h.j2", **ctx)),
            GeneratedFile("fxpb_controller.c", render("c/fxpb_controller.c.j2", **ctx)),
            GeneratedFile("fxpb_tb.c", render("c/fxpb_tb.c.j2", **ctx)),
        ]

    def _body(self, e: CEmitter) -> list[tuple[str, list[str]]]:
        body: list[tuple[str, list[str]]] = []
        facts = {f.node.name: f for f in e.facts}
        for n in self.design.graph:
            if n.op is Op.DELAY and n.prime:
                body.append((f"{n.name}: x[k-1] = x[k] on the first step (no start-up kick)",
                             [f"if (!s->primed) s->{n.name} = n_{n.args[0]};"]))
            elif n.name in facts:
                cn = e.node(facts[n.name])
                body.append((cn.comment, cn.lines))
        return body
