"""C99 target: ``fxpb_controller.{h,c}`` (stdint only, no float) and a self-checking testbench.

Every node computes its exact result in ``int64_t`` — or ``__int128`` where the design needs
more than 62 bits — then spells the netlist's quantization steps (netlist/steps.py): add the
bias, floor shift (``fxpb_floor``), exact left shift, saturate (``fxpb_sat``) or wrap
(``fxpb_wrap``) with the sticky flag; every constant is a literal computed in Python. Signed
overflow cannot happen (the widths are checked in Python) and no negative value is shifted:
left shifts are multiplications by powers of two, right shifts of negatives go through ``~``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import assert_never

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
from ..netlist.netlist import INT64_BITS, Kind, Netlist, Prime
from ..netlist.steps import AddBias, Saturate, ShiftLeft, ShiftRight, Wrap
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

WIDE_BITS = INT64_BITS  #: above this a cell is computed in __int128


def int_literal(v: int) -> str:
    """A C integer constant of any value from −2^63 to 2^127 − 1: ``INT64_C`` (INT64_MIN spelled
    safely), or a 128-bit value from ``UINT64_C`` words above INT64_MAX (an unsigned 64-bit
    word's bounds and raw constants, a 128-bit cell's rounding bias; such cells compute in
    ``fxpb_i128``)."""
    if v == -(2**63):
        return "(-INT64_C(9223372036854775807) - 1)"
    if -(2**63) < v < 2**63:
        return f"INT64_C({v})"
    if 2**63 <= v < 2**64:
        return f"((fxpb_i128)UINT64_C({v}))"
    if 2**64 <= v < 2**127:  # a rounding bias of a 128-bit cell
        hi, lo = divmod(v, 2**64)
        return f"((fxpb_i128)UINT64_C({hi}) * ((fxpb_i128)1 << 64) + (fxpb_i128)UINT64_C({lo}))"
    raise ValueError(f"literal {v} does not fit 127 bits")


def pow2(s: int, wide: bool) -> str:
    return f"((fxpb_i128)1 << {s})" if wide else f"INT64_C({1 << s})"


@dataclass(frozen=True)
class CNode:
    """Finished C for one quantized node (the template only places these lines)."""

    comment: str
    lines: list[str]


class CEmitter:
    """Names, literals and statements of the C code of a netlist: every cell's program
    (:mod:`fxp_bilateral.netlist.ir`) spelled primitive by primitive."""

    def __init__(self, nl: Netlist) -> None:
        self.nl = nl
        self.wide = not nl.fits_int64
        self.per_axis = {k.name for k in nl.per_axis}
        self._inline: dict[str, str] = {}  #: the cell's Boolean temporaries, as expressions

    def ref(self, name: str) -> str:
        k = self.nl.kind(name)
        if k is Kind.CONST:  # a per-axis constant: its entry of the axis the step computes
            return f"FXPB_K_{name}[axis]" if name in self.per_axis else f"FXPB_K_{name}"
        if k is Kind.REGISTER:
            return f"s->{name}"
        if k is Kind.INPUT:
            return name
        return f"n_{name}"

    def cell(self, prog: CellProgram) -> CNode:
        """One cell: a local per temporary (``<tag>_<cell>_``: a trailing underscore, which
        no node name has), in the cell's C type (``fxpb_i128`` where the netlist's widest
        integer of the cell passes 62 bits)."""
        c = prog.cell
        ct = "fxpb_i128" if c.work_bits > WIDE_BITS else "int64_t"
        self._inline = {}
        lines = [line for p in prog.prims for line in self.prim(p, ct)]
        comment = c.describe() + (f"; {c.doc}" if c.doc else "")
        return CNode(comment, lines)

    def spell(self, r: Ref, ct: str) -> str:
        """A value as the cell's C type reads it (a Boolean temporary: its expression, so
        that gcc sees a clamp's comparisons where it branches on them)."""
        if isinstance(r, Lit):
            return int_literal(r.value)
        if isinstance(r, Tmp):
            return self._inline.get(r.name, f"{r.name}_")
        return f"({ct}){self.ref(r.name)}"

    def boolean(self, d: Tmp | Val, e: str) -> list[str]:
        """A Boolean: a temporary is inlined where it is read, the node's value assigned."""
        if isinstance(d, Tmp):
            self._inline[d.name] = f"({e})"
            return []
        return [f"n_{d.name} = (int64_t)({e});"]

    def dst(self, d: Tmp | Val, ct: str) -> str:
        """The left-hand side: a new local for a temporary, the node's local for the cell."""
        return f"const {ct} {d.name}_" if isinstance(d, Tmp) else f"n_{d.name}"

    def prim(self, p: Prim, ct: str) -> list[str]:
        """One primitive's statements."""
        wide = ct == "fxpb_i128"
        w = "128" if wide else "64"

        def v(r: Ref) -> str:
            return self.spell(r, ct)
        match p:
            case Align(dst=d, src=src, shift=sh):
                x = self.spell(src, ct)
                return [f"{self.dst(d, ct)} = {x if sh == 0 else f'{x} * {pow2(sh, wide)}'};"]
            case Add(dst=d, a=a, b=b):
                return [f"{self.dst(d, ct)} = {v(a)} + {v(b)};"]
            case Sub(dst=d, a=a, b=b):
                return [f"{self.dst(d, ct)} = {v(a)} - {v(b)};"]
            case Neg(dst=d, a=a):
                return [f"{self.dst(d, ct)} = -{v(a)};"]
            case Mul(dst=d, a=a, b=b):
                return [f"{self.dst(d, ct)} = {v(a)} * {v(b)};"]
            case Compare(dst=d, op=op, a=a, b=b):
                return self.boolean(d, f"{v(a)} {op} {v(b)}")
            case Gate(dst=d, op=op, a=a, b=b):
                e = f"!{v(a)}" if b is None else f"{v(a)} {'&&' if op == 'and' else '||'} {v(b)}"
                return self.boolean(d, e)
            case Select(dst=d, cond=c, a=a, b=b):
                return [f"{self.dst(d, ct)} = {v(c)} ? {v(a)} : {v(b)};"]
            case ShiftDown(dst=d, a=a, n=n):  # a ≥ 0: the shift is defined
                return [f"{self.dst(d, ct)} = {v(a)} >> {n};"]
            case RomRead(dst=d, rom=rom, index=i):
                return [f"{self.dst(d, ct)} = ({ct})FXPB_{rom.upper()}[{v(i)}];"]
            case RoundTo(dst=d, a=a, bias=bias, rounding=r):
                t = v(a)
                if bias is not None:
                    terms = [t] + ([int_literal(bias.const)] if bias.const else [])
                    if bias.odd_bit is not None:  # half-even: the lowest kept bit
                        terms.append(f"(fxpb_floor{w}({t}, {bias.odd_bit}) & 1)")
                    t = " + ".join(terms)
                if isinstance(r, ShiftRight):
                    t = f"fxpb_floor{w}({t}, {r.n})"
                elif isinstance(r, ShiftLeft):
                    t = f"{t} * {pow2(r.n, wide)}"
                return [f"{self.dst(d, ct)} = {t};"]
            case FitTo(dst=d, a=a, fit=fit, flag=flag):
                t = v(a)
                if isinstance(fit, Saturate):
                    t = (f"fxpb_sat{w}({t}, {int_literal(fit.lo)}, {int_literal(fit.hi)}, "
                         f"s->flags, {flag})")
                elif isinstance(fit, Wrap):
                    t = (f"fxpb_wrap{w}({t}, {int_literal(fit.lo)}, {pow2(fit.width, wide)}, "
                         f"s->flags, {flag})")
                return [f"n_{d.name} = ({self.store_type(d.name)}){t};"]
            case Report(cond=c):
                e = v(c)
                return [f"if {e if e.startswith('(') else f'({e})'} *sat = 1;"]
            case _:
                assert_never(p)

    def helpers_used(self) -> dict[str, bool]:
        """Which helpers the cells call, per integer width (an unused static function fails
        -Werror=unused-function): floor shifts, saturation, wrapping."""
        out: dict[str, bool] = {}
        for w in ("64", "128"):
            cells = [c for c in self.nl.cells if (c.work_bits > WIDE_BITS) == (w == "128")]
            steps = [st for c in cells for st in c.q.steps]
            out[f"floor{w}"] = any(isinstance(st, ShiftRight) or (
                isinstance(st, AddBias) and st.odd_bit is not None) for st in steps)
            out[f"sat{w}"] = any(isinstance(st, Saturate) for st in steps)
            out[f"wrap{w}"] = any(isinstance(st, Wrap) for st in steps)
        return out

    def store_type(self, name: str) -> str:
        return "int64_t" if self.nl.word(name).fits_int64 else "fxpb_i128"

    def tables(self) -> list[tuple[str, str, int, list[str], str]]:
        """(array name, C type, length, literals, comment) of every ROM a table read reads
        (:func:`fxp_bilateral.netlist.ir.roms`)."""
        out = []
        for r in roms(self.nl):
            ct = "int64_t" if all(-(2**63) <= v < 2**63 for v in r.words) else "fxpb_i128"
            out.append((f"FXPB_{r.name.upper()}", ct, len(r.words),
                        [int_literal(v) for v in r.words],
                        f"{r.table} {r.what}, {self.nl.table(r.table).word}, at {r.word}"))
        return out


#: identifiers the generated C declares beside the nodes' (no I/O or register may take one)
C_TAKEN = frozenset({"s", "sat", "t", "l", "T", "L", "i", "primed", "flags"})


class CTarget(Target):
    name = "c"
    hash_file = "fxpb_controller.h"

    def files(self) -> list[GeneratedFile]:
        nl = self.netlist
        check_io_names(nl, "C", set(C_TAKEN) | {f"n_{c.name}" for c in nl.computing},
                       extra=[r.name for r in nl.registers])
        e = CEmitter(nl)
        nq = nl.n_flags
        ins, outs = nl.inputs, nl.outputs
        axis_arg = ["int axis"] if nl.per_axis else []  # per-axis constants: which axis
        ctx = {
            "header": header_lines(nl, self.options, "Bit-accurate fixed-point controller "
                                   "(C99)."),
            "design_hash": nl.design_hash,
            "wide": e.wide,
            "used": e.helpers_used(),
            "n_flags": nq,
            "flag_words": (nq + 31) // 32,
            "flag_names": list(nl.flag_names),
            "registers": [(r.name, e.store_type(r.name), str(r.word), r.doc)
                          for r in nl.registers],
            "consts": [(k.name, int_literal(k.raw), str(k.word), k.doc, k.value)
                       for k in nl.consts if not k.per_axis],
            # a per-axis constant: an array indexed by the axis (a ROM of the axes)
            "axis_consts": [(k.name, "fxpb_i128" if not all(
                -(2**63) <= r < 2**63 for r in k.raws) else "int64_t",
                [int_literal(r) for r in k.raws], str(k.word), k.doc,
                ", ".join(f"{v:.9g}" for v in k.axis_values)) for k in nl.per_axis],
            "locals": [(c.name, e.store_type(c.name)) for c in nl.computing],
            "tables": e.tables(),
            "body": self._body(e),
            "updates": [(r.name, e.ref(r.src)) for r in nl.registers],
            "unread": [f"n_{c.name}" for c in nl.computing if c.name in nl.unread]
            + [i.name for i in ins if i.name in nl.unread],
            "inputs": [i.name for i in ins],
            "outputs": [(o, f"n_{o}") for o in outs],
            "io_docs": [(i.name, i.word.width, i.doc or "input code") for i in ins]
            + [(o, nl.cell(o).out.width, nl.cell(o).doc or "output code") for o in outs],
            "columns": vector_columns(nl),
            "step_sig": wrap_call("int fxpb_step", ["fxpb_state_t *s", *axis_arg]
                                  + [f"int32_t {i.name}" for i in ins]
                                  + [f"int32_t *{o}" for o in outs]),
            "compute_sig": wrap_call("static void fxpb_compute", ["fxpb_state_t *s", *axis_arg]
                                     + [f"int32_t {i.name}" for i in ins]
                                     + [f"int32_t *{o}" for o in outs] + ["int *sat"]),
            "compute_call": wrap_call("fxpb_compute", ["s", *(["axis"] if axis_arg else []),
                                                       *(i.name for i in ins), *outs,
                                                       "&sat"], ";", indent=4),
            "tb_call": wrap_call("fxpb_step", ["&s"] + [f"(int32_t)in[{k}]"
                                                         for k in range(len(ins))]
                                 + [f"&got[{k}]" for k in range(len(outs))], ";", indent=8),
            "axes": self.options.axes,
        }
        if self.options.axes > 1:
            ctx["axes_call"] = wrap_call(
                "sat |= (uint64_t)fxpb_step", ["&s[a]", *(["a"] if axis_arg else [])]
                + [f"in[a][{k}]" for k in range(len(ins))]
                + [f"&out[a][{k}]" for k in range(len(outs))], " << a;", indent=8)
            ctx["tb_call"] = ["        (void)fxpb_step_axes(s, (const int32_t(*)[N_IN])in, got);"]
        return [
            GeneratedFile("fxpb_controller.h", render("c/fxpb_controller.h.j2", **ctx)),
            GeneratedFile("fxpb_controller.c", render("c/fxpb_controller.c.j2", **ctx)),
            GeneratedFile("fxpb_tb.c", render("c/fxpb_tb.c.j2", **ctx)),
        ]

    def _body(self, e: CEmitter) -> list[tuple[str, list[str]]]:
        body: list[tuple[str, list[str]]] = []
        progs = {p.name: p for p in programs(self.netlist)}
        for st in self.netlist.order:
            if isinstance(st, Prime):
                body.append((f"{st.register}: x[k-1] = x[k] on the first step (no start-up "
                             "kick)", [f"if (!s->primed) s->{st.register} = n_{st.src};"]))
            else:
                cn = e.cell(progs[st.name])
                body.append((cn.comment, cn.lines))
        return body

    @classmethod
    def testbenches(cls, sanitize: bool = False) -> list[Testbench]:
        return [GccTestbench(), *([GccSanitizeTestbench()] if sanitize else [])]


C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
SAN_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1", "-g",
             "-fsanitize=undefined,address", "-fno-sanitize-recover=all",
             "-fno-omit-frame-pointer"]
SOURCES = ["fxpb_controller.c", "fxpb_tb.c"]


class GccTestbench(Testbench):
    """The C testbench compiled with gcc under the project's flags (C99, -Werror)."""

    name = "gcc"
    tools = ("gcc",)
    flags = C_FLAGS

    def build(self, src: Path, work: Path, tools: dict[str, str]) -> list[str]:
        exe = work / f"tb_{self.name}"
        run_tool([tools["gcc"], *self.flags, "-o", str(exe), *(str(src / f) for f in SOURCES)],
                 "c")
        return [str(exe)]


class GccSanitizeTestbench(GccTestbench):
    """The same under -fsanitize=undefined,address (stress set only)."""

    name = "gcc-sanitize"
    flags = SAN_FLAGS
    stress_only = True

