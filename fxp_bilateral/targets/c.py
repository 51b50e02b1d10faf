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

from ..model.graph import Op
from ..netlist.netlist import INT64_BITS, Cell, Kind, Logic, Netlist, Prime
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


def _aligned(ct: str, x: str, s: int, wide: bool) -> str:
    """Operand ``x`` in the cell's C type, shifted left by ``s`` (a product by 2^s)."""
    return f"({ct}){x}" if s == 0 else f"({ct}){x} * {pow2(s, wide)}"


_C_COMPARE = {Op.LT: "<", Op.LE: "<=", Op.GT: ">", Op.GE: ">=", Op.EQ: "==", Op.NE: "!="}


@dataclass(frozen=True)
class CNode:
    """Finished C for one quantized node (the template only places these lines)."""

    comment: str
    lines: list[str]


class CEmitter:
    """Names, literals and statements of the C code of a netlist."""

    def __init__(self, nl: Netlist) -> None:
        self.nl = nl
        self.wide = not nl.fits_int64

    def ref(self, name: str) -> str:
        k = self.nl.kind(name)
        if k is Kind.CONST:
            return f"FXPB_K_{name}"
        if k is Kind.REGISTER:
            return f"s->{name}"
        if k is Kind.INPUT:
            return f"(int64_t){name}"
        return f"n_{name}"

    def logic(self, c: Logic) -> CNode:
        """A Boolean cell: a comparison of the aligned operands, or &&, ||, ! (0 or 1)."""
        wide = c.work_bits > WIDE_BITS
        ct = "fxpb_i128" if wide else "int64_t"
        a, b = self.ref(c.operands[0].src), self.ref(c.operands[-1].src)
        lines = []
        if c.op in _C_COMPARE:
            # the aligned operands in locals first: compared in place, an operand of a narrow
            # type against a constant beyond its range fails -Werror=type-limits ("always
            # true"), though the comparison is exact
            v, lim = ("T", "L") if wide else ("t", "l")
            x, y = (_aligned(ct, self.ref(o.src), o.shift, wide) for o in c.operands)
            lines += [f"{v} = {x};", f"{lim} = {y};"]
            e = f"{v} {_C_COMPARE[c.op]} {lim}"
        elif c.op is Op.NOT:
            e = f"!{a}"
        else:
            e = f"{a} {'&&' if c.op is Op.AND else '||'} {b}"
        comment = c.describe() + (f"; {c.doc}" if c.doc else "")
        return CNode(comment, [*lines, f"n_{c.name} = (int64_t)({e});"])

    def node(self, c: Cell) -> CNode:
        """The cell's operation, then its quantization steps (netlist/steps.py), in C."""
        wide = c.work_bits > WIDE_BITS
        ct = "fxpb_i128" if wide else "int64_t"
        w = "128" if wide else "64"
        args = [self.ref(o.src) for o in c.operands]
        al = [_aligned(ct, x, o.shift, wide) for x, o in zip(args, c.operands, strict=True)]
        lines: list[str] = []
        v = "T" if wide else "t"
        lim = "L" if wide else "l"
        if c.op is Op.MUL:
            lines.append(f"{v} = ({ct}){args[0]} * {args[1]};")
        elif c.op is Op.NEG:
            lines.append(f"{v} = -({ct}){args[0]};")
        elif c.op in (Op.ADD, Op.SUB):
            sym = "+" if c.op is Op.ADD else "-"
            lines.append(f"{v} = {al[0]} {sym} {al[1]};")
        elif c.op is Op.CLAMP:
            lines += [f"{v} = {al[0]};", f"{lim} = {al[1]};",
                      f"if ({v} > {lim}) {{ {v} = {lim}; *sat = 1; }}",
                      f"else if ({v} < -{lim}) {{ {v} = -{lim}; *sat = 1; }}"]
        elif c.op is Op.ABS:
            lines += [f"{v} = ({ct}){args[0]};", f"if ({v} < 0) {v} = -{v};"]
        elif c.op in (Op.MIN, Op.MAX):
            cmp = "<" if c.op is Op.MIN else ">"
            lines += [f"{v} = {al[0]};", f"{lim} = {al[1]};",
                      f"if ({lim} {cmp} {v}) {v} = {lim};"]
        elif c.op is Op.SELECT:
            lines.append(f"{v} = {args[0]} ? {al[1]} : {al[2]};")
        else:  # a table read: the grid point below the clamped index (netlist/exact.py)
            ix = c.index
            assert ix is not None
            lines += [f"{v} = {al[0]};",
                      f"if ({v} < 0) {v} = 0; else if ({v} > {int_literal(ix.lim)}) "
                      f"{v} = {int_literal(ix.lim)};",
                      f"{lim} = {v} >> {ix.frac};",
                      f"if ({lim} > {ix.n - 2}) {lim} = {ix.n - 2};"]
            if c.op is Op.TFRAC:
                lines.append(f"{v} = {v} - {lim} * {pow2(ix.frac, wide)};")
            else:
                rom = "FXPB_TAB" if c.op is Op.TVAL else "FXPB_DTAB"
                lines.append(f"{v} = ({ct}){rom}_{ix.table}[{lim}];")
        for st in c.q.steps:
            if isinstance(st, AddBias):
                terms = [v] + ([int_literal(st.const)] if st.const else [])
                if st.odd_bit is not None:  # half-even: the lowest kept bit
                    terms.append(f"(fxpb_floor{w}({v}, {st.odd_bit}) & 1)")
                lines.append(f"{v} = {' + '.join(terms)};")
            elif isinstance(st, ShiftRight):
                lines.append(f"{v} = fxpb_floor{w}({v}, {st.n});")
            elif isinstance(st, ShiftLeft):
                lines.append(f"{v} = {v} * {pow2(st.n, wide)};")
            elif isinstance(st, Saturate):
                lines.append(f"{v} = fxpb_sat{w}({v}, {int_literal(st.lo)}, "
                             f"{int_literal(st.hi)}, s->flags, {c.flag});")
            elif isinstance(st, Wrap):
                lines.append(f"{v} = fxpb_wrap{w}({v}, {int_literal(st.lo)}, "
                             f"{pow2(st.width, wide)}, s->flags, {c.flag});")
        lines.append(f"n_{c.name} = ({self.store_type(c.name)}){v};")
        comment = c.describe() + (f"; {c.doc}" if c.doc else "")
        return CNode(comment, lines)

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
        """(array name, C type, length, literals, comment) of every ROM a table read reads:
        a table's entries (TVAL) and its steps (TDELTA)."""
        reads = {(c.op, c.index.table) for c in self.nl.cells if c.index is not None}
        out = []
        for t in self.nl.tables:
            for op, rom, vals, what in ((Op.TVAL, "FXPB_TAB", t.raws, "entries"),
                                        (Op.TDELTA, "FXPB_DTAB", t.deltas, "steps")):
                if (op, t.name) not in reads:
                    continue
                ct = ("int64_t" if all(-(2**63) <= v < 2**63 for v in vals) else
                      "fxpb_i128")
                out.append((f"{rom}_{t.name}", ct, len(vals),
                            [int_literal(v) for v in vals], f"{t.name} {what}, {t.word}"))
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
                       for k in nl.consts],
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
            "step_sig": wrap_call("int fxpb_step", ["fxpb_state_t *s"]
                                  + [f"int32_t {i.name}" for i in ins]
                                  + [f"int32_t *{o}" for o in outs]),
            "compute_sig": wrap_call("static void fxpb_compute", ["fxpb_state_t *s"]
                                     + [f"int32_t {i.name}" for i in ins]
                                     + [f"int32_t *{o}" for o in outs] + ["int *sat"]),
            "compute_call": wrap_call("fxpb_compute", ["s", *(i.name for i in ins), *outs,
                                                       "&sat"], ";", indent=4),
            "tb_call": wrap_call("fxpb_step", ["&s"] + [f"(int32_t)in[{k}]"
                                                         for k in range(len(ins))]
                                 + [f"&got[{k}]" for k in range(len(outs))], ";", indent=8),
            "axes": self.options.axes,
        }
        if self.options.axes > 1:
            ctx["axes_call"] = wrap_call(
                "sat |= (uint64_t)fxpb_step", ["&s[a]"]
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
        for st in self.netlist.order:
            if isinstance(st, Prime):
                body.append((f"{st.register}: x[k-1] = x[k] on the first step (no start-up "
                             "kick)", [f"if (!s->primed) s->{st.register} = n_{st.src};"]))
            else:
                cn = e.node(st) if isinstance(st, Cell) else e.logic(st)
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

