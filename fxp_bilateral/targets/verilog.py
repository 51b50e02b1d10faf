"""Verilog-2005 target: the fully parallel datapath ``fxpb_top.v`` and two testbenches.

* ``fxpb_top.v``: synthesizable Verilog-2005, ``verilator --lint-only -Wall`` clean; the
  interface and timing of :mod:`.hdl` (a netlist stage schedule: every product registered,
  chains of at most ``max_levels`` logic levels per stage, latency L cycles).
* ``fxpb_tb.v``: self-checking testbench for Icarus Verilog (reads the vector file given by
  ``+vectors=FILE``, at most ``+steps=N`` steps; ``$fatal`` on a mismatch, exit 2 on a
  malformed file, since ``$finish`` exits 0).
* ``fxpb_tb_verilator.cpp``: the same checks as a C++ main driving the Verilated model
  (``fxpb_tb FILE [STEPS]``), exit status 1 on a mismatch, 2 on a malformed file.

Both testbenches drop ``enable`` on a fixed pattern of cycles, check that ``done`` comes
exactly L enabled cycles after ``start``, and start the next period in the cycle ``done`` is
high (back to back).

Every width and literal is computed here from the netlist; expressions keep every operand at
the width of the operation (explicit sign or zero extension by concatenation, truncation by
part-select), so no result depends on Verilog's expression-width rules.
"""

from __future__ import annotations

from pathlib import Path
from typing import assert_never

from ..templating import render
from . import rtl, rtl_build
from .base import GeneratedFile, Testbench, header_lines, run_tool
from .hdl import EventDrivenTestbench, HdlTarget, ascii_text
from .hdl_ports import flag_ports, ports
from .rtl import Sig


# --- spelling ----------------------------------------------------------------------------------
def slit(v: int, w: int) -> str:
    """A ``w``-bit signed literal (two's complement hex)."""
    return f"{w}'sh{v & ((1 << w) - 1):x}"


def ulit(v: int, w: int) -> str:
    """A ``w``-bit raw (unsigned) literal of the two's complement pattern of ``v``."""
    return f"{w}'h{v & ((1 << w) - 1):x}"


def ext(ident: str, w: int, signed: bool, to: int, shift: int = 0) -> str:
    """``ident`` (``w`` bits) sign- or zero-extended and shifted left by ``shift``: ``to``
    bits, as a concatenation. A word wider than ``to − shift`` bits (a constant whose value
    is narrower than its word) gives its low bits: the netlist's widths guarantee the value
    fits."""
    pad = to - w - shift
    if pad < 0:
        keep = to - shift
        if keep <= 0:
            return f"{{{to}{{1'b0}}}}"
        low = f"{ident}[{keep - 1}:0]"
        return low if not shift else f"{{{low}, {{{shift}{{1'b0}}}}}}"
    parts = []
    if pad:
        parts.append(f"{{{pad}{{{ident}[{w - 1}]}}}}" if signed else f"{{{pad}{{1'b0}}}}")
    parts.append(ident)
    if shift:
        parts.append(f"{{{shift}{{1'b0}}}}")
    return parts[0] if len(parts) == 1 else "{" + ", ".join(parts) + "}"


def resize(ident: str, w: int, to: int) -> str:
    """A signed ``w``-bit ``ident`` as ``to`` bits: sign-extended or truncated (the value
    fits, the netlist's widths guarantee it)."""
    return ext(ident, w, True, to) if to >= w else f"{ident}[{to - 1}:0]"


def asr(ident: str, w: int, sh: int, to: int) -> str:
    """``ident >>> sh`` (arithmetic) as ``to`` bits."""
    n = w - sh
    if to >= n:
        top = f"{ident}[{w - 1}:{sh}]"
        return top if to == n else f"{{{{{to - n}{{{ident}[{w - 1}]}}}}, {top}}}"
    return f"{ident}[{sh + to - 1}:{sh}]"


def lsl(ident: str, w: int, n: int, to: int) -> str:
    """``ident << n`` as ``to`` bits."""
    if to <= n:
        return f"{{{to}{{1'b0}}}}"
    if to >= w + n:
        return ext(ident, w, True, to, n)
    return f"{{{ident}[{to - n - 1}:0], {{{n}{{1'b0}}}}}}"


def vec(w: int) -> str:
    return f"[{w - 1}:0]"


def decl(sig: Sig) -> str:
    """``wire signed [W-1:0] name`` / ``wire [W-1:0] name`` / ``wire name``."""
    if sig.width is None:
        return f"wire {sig.name}"
    return f"wire {'signed ' if sig.signed else ''}{vec(sig.width)} {sig.name}"


class VerilogDialect(rtl.Dialect):
    """Verilog-2005 spelling of the statement model (:mod:`.rtl`): every operand at the width
    of its operation by explicit extension and part-selects."""

    comment = "//"

    def expr(self, e: rtl.Expr) -> str:
        match e:
            case rtl.Extend():
                return ext(e.src, e.width, e.word_signed, e.to, e.shift)
            case rtl.AsSigned():
                return e.src if e.word_signed else f"{{1'b0, {e.src}}}"
            case rtl.Product():
                return f"{e.a} * {e.b}"
            case rtl.Literal():
                return slit(e.value, e.width)
            case rtl.Negate():
                return f"-{e.a}"
            case rtl.AddSub():
                return f"{e.a} {e.op} {e.b}"
            case rtl.Biased():
                terms = [ext(e.src, e.width, True, e.to), slit(e.const, e.to)]
                if e.odd_bit is not None:
                    terms.append(f"{{{e.to - 1}'d0, {e.src}[{e.odd_bit}]}}")
                return " + ".join(terms)
            case rtl.Rounded():
                if e.n > 0:
                    return asr(e.src, e.width, e.n, e.to)
                if e.n < 0:
                    return lsl(e.src, e.width, -e.n, e.to)
                return resize(e.src, e.width, e.to)
            case rtl.Compare():
                return f"{e.a} {e.op} {slit(e.value, e.width)}"
            case rtl.Or():
                return f"{e.a} | {e.b}"
            case rtl.Low():
                return f"{e.src}[{e.to - 1}:0]"
            case rtl.SatSelect():
                return (f"{e.hi} ? {ulit(e.hi_value, e.to)} : ({e.lo} ? {ulit(e.lo_value, e.to)} : "
                        f"{e.src}[{e.to - 1}:0])")
            case rtl.Choose():
                return f"{e.cond} ? {e.a} : {e.b}"
            case rtl.PhaseMux():
                out = self.expr(e.arms[-1][1])
                for st, arm in reversed(e.arms[:-1]):
                    out = f"ph[{st}] ? {self.expr(arm)} : ({out})"
                return out
            case rtl.CompareSigs():
                return f"{e.a} {e.op} {e.b}"
            case rtl.Gate():
                sym = {"and": "&", "or": "|", "xor": "^"}
                return f"~{e.a}" if e.b is None else f"{e.a} {sym[e.op]} {e.b}"
            case rtl.Pick():
                return f"{e.cond}[0] ? {e.a} : {e.b}"
            case rtl.PickIf():
                return f"({e.x} {e.op} {e.y}) ? {e.a} : {e.b}"
            case rtl.RomRead():
                return f"{e.rom}({e.index})"
            case rtl.MemRead():
                word = f"{e.mem}[{e.index}]"
                return word if e.valid is None else f"{e.valid} ? {word} : {e.width}'d0"
            case rtl.BitAt():
                return f"{e.src}[{e.index}]"
            case rtl.Cat():
                return f"{{{e.hi}, {e.lo}}}"
            case rtl.IsAxis():
                return f"{e.index} {'<' if e.below else '=='} {e.width}'d{e.value}"
            case rtl.AxisPick():
                out, last = (f"{{{e.zero}{{1'b0}}}}", len(e.arms)) if e.zero else (
                    e.arms[-1], len(e.arms) - 1)
                for a in reversed(range(last)):
                    out = f"({e.index} == {e.width}'d{a}) ? {e.arms[a]} : {out}"
                return out
            case rtl.Slice():
                if e.to == e.width:
                    return e.src
                if e.to < e.width:
                    return f"{e.src}[{e.to - 1}:0]"
                return f"{{{{{e.to - e.width}{{{e.src}[{e.width - 1}]}}}}, {e.src}}}"
            case _:
                assert_never(e)

    def assign(self, a: rtl.Assign) -> tuple[str | None, str]:
        return None, f"{decl(a.sig)} = {self.expr(a.expr)};"  # the cell's comment says it

    def unused(self, u: rtl.Unused) -> str | None:
        if not u.begin:
            return "/* verilator lint_on UNUSEDSIGNAL */"
        return "/* verilator lint_off UNUSEDSIGNAL */" + (f"  // {u.why}" if u.why else "")

    def reg(self, r: rtl.Reg) -> list[str]:
        w = r.sig.width
        line = (f"reg {'signed ' if r.sig.signed else ''}{vec(w) + ' ' if w else ''}"
                f"{r.sig.name};  // {r.comment}")
        if not r.unused:
            return [line]
        return ["/* verilator lint_off UNUSEDSIGNAL */", line,
                "/* verilator lint_on UNUSEDSIGNAL */"]

    def const(self, c: rtl.Const) -> str:
        return f"localparam {vec(c.width)} {c.name} = {ulit(c.raw, c.width)};  // {c.comment}"

    def rom(self, r: rtl.Rom) -> list[str]:
        """A function with one case per entry: a combinational ROM."""
        i = self.indent
        out = [f"// {r.comment}", f"function signed {vec(r.width)} {r.name};",
               f"{i}input {vec(r.index_width)} i;", f"{i}begin", f"{i}{i}case (i)"]
        out += [f"{i}{i}{i}{r.index_width}'d{k}: {r.name} = {slit(v, r.width)};"
                for k, v in enumerate(r.words)]
        out += [f"{i}{i}{i}default: {r.name} = {slit(r.words[-1], r.width)};",
                f"{i}{i}endcase", f"{i}end", "endfunction"]
        return out

    def clear(self, c: rtl.Clear) -> str:
        return f"{c.dst} <= 1'b0;" if c.width is None else f"{c.dst} <= {c.width}'d0;"

    def load(self, x: rtl.Load) -> str:
        dst = x.dst if x.bits is None else f"{x.dst}[{x.bits - 1}:0]"
        return f"{dst} <= {x.src};" + (f"  // {x.comment}" if x.comment else "")

    def sequence(self, x: rtl.Sequence) -> str:
        S = x.stages
        return f"ph <= {x.src};" if S == 1 else f"ph <= {{ph[{S - 1}:1], {x.src}}};"

    def mem(self, m: rtl.Mem) -> list[str]:
        return [f"reg {vec(m.width)} {m.name} [0:{m.depth - 1}];  // {m.comment}"]

    def store(self, x: rtl.Store) -> str:
        return f"{x.mem}[{x.index}] <= {x.src};"

    def set_bit_at(self, x: rtl.SetBitAt) -> str:
        return f"{x.dst}[{x.index}] <= 1'b1;"

    def load_bit(self, x: rtl.LoadBit) -> str:
        return f"{x.dst} <= {x.src}[{x.k}];"

    def set_flag(self, x: rtl.SetFlag) -> str:
        return f"{x.vec}[{x.j}] <= {x.vec}[{x.j}] | {x.ov};"

    def set_one(self, x: rtl.SetOne) -> str:
        return f"{x.dst} <= 1'b1;"

    def when(self, x: rtl.When) -> tuple[str, str]:
        cond = x.cond if x.strobe is None else f"{x.cond}[{x.strobe}]"
        return f"if ({cond}) begin" + (f"  // {x.comment}" if x.comment else ""), "end"

    def process(self, reset: list[str], run: list[str]) -> list[str]:
        i = self.indent
        return ["if (reset) begin", *(i + x for x in reset), "end else if (enable) begin",
                *(i + x for x in run), "end"]


class VerilogTarget(HdlTarget):
    name = "verilog"
    hash_file = "fxpb_top.v"
    hash_pattern = "design {hash}"
    language = "Verilog-2005"

    def context(self) -> dict[str, object]:
        plan, nl = self.plan, self.netlist
        r = VerilogDialect().render(rtl_build.build(plan))
        port_list = ports(plan)
        decl = []
        for i, p in enumerate(port_list):
            rng = "" if p.width is None else f" {vec(p.width)}"
            d = f"{'output' if p.out else 'input '} wire{rng} {p.name}"
            d += "," if i < len(port_list) - 1 else ""
            if p.name in nl.unread:  # an input the controller does not read
                off, on = "/* verilator lint_off UNUSEDSIGNAL */", "/* verilator lint_on " \
                    "UNUSEDSIGNAL */"
                d = f"{off} {d} {on}"
            decl.append((d, p.doc))
        fp = flag_ports(plan.nl)
        src = "sticky" if plan.axes == 1 else "y_flags"
        flag_assigns = [f"assign {f.name} = {src}[{f.lo + f.width - 1}:{f.lo}];" for f in fp]
        return {
            **self.common_context(),
            "ports": decl,
            "consts": r.consts,
            "roms": r.roms,
            "flag_assigns": flag_assigns,
            "registers": r.registers,
            "body": r.body,
            "clocked": r.clocked,
            "flag_digits": (nl.n_flags + 3) // 4,
            "flag_read_bits": 4 * ((nl.n_flags + 3) // 4) + 64,
            "flag_concat": "{" + ", ".join(f.name for f in reversed(fp)) + "}",
            "scan_format": " ".join(["%d"] * (len(nl.inputs) + len(nl.outputs)) + ["%h"]),
            "scan_args": ", ".join([*(f"x_{i.name}" for i in nl.inputs),
                                    *(f"x_{o}" for o in nl.outputs), "x_flags"]),
            "n_fields": len(nl.inputs) + len(nl.outputs) + 1,
            "cpp_inputs": [(i.name, i.word.width) for i in nl.inputs],
            "cpp_outputs": [(o, nl.cell(o).out.width) for o in nl.outputs],
            "cpp_scan_args": ", ".join(f"&x_{n}" for n in [*(i.name for i in nl.inputs),
                                                            *nl.outputs]),
            "cpp_scan": " ".join(["%lld"] * (len(nl.inputs) + len(nl.outputs)) + ["%255s"]),
            "cpp_scan_args_axes": ", ".join(f"&x_{n}[a]" for n in
                                            [*(i.name for i in nl.inputs), *nl.outputs]),
        }

    def files(self) -> list[GeneratedFile]:
        ctx = self.context()
        ctx_tb = {**ctx, "header": header_lines(
            self.netlist, self.options, "Self-checking testbench of the Verilog datapath.")}
        return [
            GeneratedFile("fxpb_top.v", ascii_text(render("verilog/fxpb_top.v.j2", **ctx))),
            GeneratedFile("fxpb_tb.v", ascii_text(render("verilog/fxpb_tb.v.j2", **ctx_tb))),
            GeneratedFile("fxpb_tb_verilator.cpp",
                          ascii_text(render("verilog/fxpb_tb_verilator.cpp.j2", **ctx_tb))),
        ]

    @classmethod
    def testbenches(cls, sanitize: bool = False) -> list[Testbench]:
        return [VerilatorTestbench(), IcarusTestbench()]


class IcarusTestbench(EventDrivenTestbench):
    """fxpb_tb.v under Icarus Verilog (iverilog -g2005, vvp)."""

    name = "icarus"
    tools = ("iverilog", "vvp")

    def build(self, src: Path, work: Path, tools: dict[str, str]) -> list[str]:
        out = work / "fxpb_tb.vvp"
        run_tool([tools["iverilog"], "-g2005", "-Wall", "-o", str(out),
                  str((src / "fxpb_tb.v").resolve()), str((src / "fxpb_top.v").resolve())],
                 "verilog (icarus)")
        return [tools["vvp"], "-n", str(out)]

    def run_args(self, vector_file: Path, max_steps: int | None) -> list[str]:
        return [f"+vectors={vector_file}"] + ([f"+steps={max_steps}"] if max_steps else [])


class VerilatorTestbench(Testbench):
    """fxpb_tb_verilator.cpp driving the Verilated fxpb_top (every step of every set).

    Verilator is 2-state (no X or Z): built with ``--x-assign unique --x-initial unique`` and
    run with random reset values (seeded), an X the design assigns or a register read before
    it is loaded gives random bits, so an output fed by one mismatches the vectors."""

    name = "verilator"
    tools = ("verilator", "g++", "make")

    def build(self, src: Path, work: Path, tools: dict[str, str]) -> list[str]:
        obj = work / "obj_dir"
        run_tool([tools["verilator"], "-Wall", "--cc", "--exe", "--build", "-j", "2", "-O2",
                  "--x-assign", "unique", "--x-initial", "unique", "--Mdir", str(obj),
                  "-o", "fxpb_tb", "--top-module", "fxpb_top", str((src / "fxpb_top.v").resolve()),
                  str((src / "fxpb_tb_verilator.cpp").resolve()), "-CFLAGS", "-O1"],
                 "verilog (verilator)", timeout=1200)
        return [str(obj / "fxpb_tb")]

    def run_args(self, vector_file: Path, max_steps: int | None) -> list[str]:
        return [str(vector_file)] + ([str(max_steps)] if max_steps else [])

