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

from ..fixedpoint.fxtype import Round
from ..model.graph import Op
from ..templating import render
from .base import GeneratedFile, Testbench, header_lines, run_tool
from .hdl import CellPlan, EventDrivenTestbench, HdlPlan, HdlTarget, Read, ascii_text


# --- spelling ----------------------------------------------------------------------------------
def slit(v: int, w: int) -> str:
    """A ``w``-bit signed literal (two's complement hex)."""
    return f"{w}'sh{v & ((1 << w) - 1):x}"


def ulit(v: int, w: int) -> str:
    """A ``w``-bit raw (unsigned) literal of the two's complement pattern of ``v``."""
    return f"{w}'h{v & ((1 << w) - 1):x}"


def ext(ident: str, w: int, signed: bool, to: int, shift: int = 0) -> str:
    """``ident`` (``w`` bits) sign- or zero-extended and shifted left by ``shift``: ``to``
    bits, as a concatenation."""
    pad = to - w - shift
    if pad < 0:
        raise ValueError(f"{ident}: {w} bits << {shift} do not fit {to}")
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


class VerilogEmitter:
    """The module body of a plan, line by line."""

    def __init__(self, plan: HdlPlan) -> None:
        self.plan = plan

    def operand(self, r: Read, name: str, exact_w: int) -> str:
        return (f"wire signed {vec(exact_w)} {name} = "
                f"{ext(r.ident, r.word.width, r.word.signed, exact_w, r.shift)};")

    def cell(self, cp: CellPlan) -> list[str]:
        c = cp.cell
        E = c.exact.width
        n = c.name
        out = [f"// {cp.comment()}"]
        if c.doc:
            out.append(f"//   {c.doc}")
        out.append("/* verilator lint_off UNUSEDSIGNAL */  // rounding and fitting drop bits")
        if c.op is Op.MUL and self.plan.shared:
            u = self.plan.sched.unit_of(n)
            out.append(f"// the product: unit u{u}, registered in {cp.p}")
        elif c.op is Op.MUL:
            for tag, r in zip(("ma", "mb"), cp.reads, strict=True):
                w = r.word.signed_width
                v = r.ident if r.word.signed else f"{{1'b0, {r.ident}}}"
                out.append(f"wire signed {vec(w)} {tag}_{n} = {v};")
            out.append(f"wire signed {vec(E)} {cp.e} = ma_{n} * mb_{n};")
        elif c.op is Op.NEG:
            out.append(self.operand(cp.reads[0], f"oa_{n}", E))
            out.append(f"wire signed {vec(E)} {cp.e} = -oa_{n};")
        elif c.op in (Op.ADD, Op.SUB):
            out.append(self.operand(cp.reads[0], f"oa_{n}", E))
            out.append(self.operand(cp.reads[1], f"ob_{n}", E))
            sym = "+" if c.op is Op.ADD else "-"
            out.append(f"wire signed {vec(E)} {cp.e} = oa_{n} {sym} ob_{n};")
        else:  # CLAMP: min(max(a, -lim), lim), lim > 0
            out.append(self.operand(cp.reads[0], f"oa_{n}", E))
            out.append(self.operand(cp.reads[1], f"ob_{n}", E))
            out.append(f"wire signed {vec(E)} {cp.e} = (oa_{n} > ob_{n}) ? ob_{n} : "
                       f"((oa_{n} < -ob_{n}) ? -ob_{n} : oa_{n});")
        src, sw = cp.exact_src, E
        sh = c.shift
        if sh > 0 and c.rnd is not Round.TRUNCATE:
            B = c.round_width
            terms = [ext(src, E, True, B), slit(cp.bias, B)]
            if c.rnd is Round.HALF_EVEN:
                terms.append(f"{{{B - 1}'d0, {src}[{sh}]}}")
            out.append(f"wire signed {vec(B)} bs_{n} = {' + '.join(terms)};")
            src, sw = f"bs_{n}", B

        def rounded(to: int) -> str:
            if sh > 0:
                return asr(src, sw, sh, to)
            if sh < 0:
                return lsl(src, sw, -sh, to)
            return resize(src, sw, to)

        W = c.out.width
        if c.can_overflow:
            R = c.rounded.width
            out.append(f"wire signed {vec(R)} r_{n} = {rounded(R)};")
            out.append(f"wire hi_{n} = r_{n} > {slit(c.hi, R)};")
            out.append(f"wire lo_{n} = r_{n} < {slit(c.lo, R)};")
            out.append(f"wire ov_{n} = hi_{n} | lo_{n};")
            if cp.saturates:
                out.append(f"wire {vec(W)} {cp.q} = hi_{n} ? {ulit(c.hi, W)} : (lo_{n} ? "
                           f"{ulit(c.lo, W)} : r_{n}[{W - 1}:0]);")
            else:
                out.append(f"wire {vec(W)} {cp.q} = r_{n}[{W - 1}:0];  // wrap")
        else:
            out.append(f"wire {vec(W)} {cp.q} = {rounded(W)};")
        out.append("/* verilator lint_on UNUSEDSIGNAL */")
        return out

    def body(self) -> list[str]:
        """Datapath wires in evaluation order (every wire declared before it is read)."""
        out: list[str] = []
        first = self.plan.primed_first_read_by()
        for cp in self.plan.cells:
            for pr in first.get(cp.name, []):
                out += ["", f"// {pr.register}: the register, or on the first period after "
                        "reset its source (no start-up kick)",
                        f"wire {vec(pr.width)} {pr.ident} = primed ? {pr.state} : {pr.src};"]
            out.append("")
            out += self.cell(cp)
        return out + self.units()

    def registers(self) -> list[str]:
        """Declarations of every register (inputs, state, products, cell values, outputs)."""
        plan, nl = self.plan, self.plan.nl
        out = [f"reg {vec(i.word.width)} r_{i.name};  // captured {i.name}" for i in nl.inputs
               if i.name not in nl.unread]
        for r in nl.registers:
            decl = f"reg {vec(r.word.width)} s_{r.name};  // {r.word}: {r.doc}"
            out += ([f"/* verilator lint_off UNUSEDSIGNAL */  // {r.name}: read by nothing",
                     decl, "/* verilator lint_on UNUSEDSIGNAL */"]
                    if r.name in nl.unread else [decl])
        out += [f"reg {vec(nl.cell(o).out.width)} o_{o};  // output {o}" for o in nl.outputs]
        if plan.shared:
            return out + self.shared_registers()
        for cp in plan.cells:
            if cp.cell.op is Op.MUL:
                out.append("/* verilator lint_off UNUSEDSIGNAL */")
                out.append(f"reg signed {vec(cp.cell.exact.width)} {cp.p};  // product of "
                           f"{cp.name} (DSP48E M/P register), stage {cp.product_stage}")
                out.append("/* verilator lint_on UNUSEDSIGNAL */")
        out += [f"reg {vec(cp.cell.out.width)} {cp.n};  // {cp.name}, stage {cp.stage}"
                for cp in plan.registered_cells]
        return out

    def shared_registers(self) -> list[str]:
        """The units' product registers, the value registers shared by lifetime, and the
        wires that read a product or a value out of them."""
        plan = self.plan
        out = []
        for u in plan.units:
            names = ", ".join(f"{p} (stage {st})" for p, st, _, _ in u.issues)
            out += ["/* verilator lint_off UNUSEDSIGNAL */  // rounding drops low bits",
                    f"reg signed {vec(u.p_width)} up_{u.name};  // unit {u.name} product "
                    f"(DSP48E M/P register): {names}"]
            for p, _, _, _ in u.issues:
                E, P = plan.by_name[p].cell.exact.width, u.p_width
                src = (f"up_{u.name}[{E - 1}:0]" if E <= P else  # wider: sign-extended
                       f"{{{{{E - P}{{up_{u.name}[{P - 1}]}}}}, up_{u.name}}}")
                out.append(f"wire signed {vec(E)} p_{p} = {src};")
            out.append("/* verilator lint_on UNUSEDSIGNAL */")
        for k, vals in enumerate(plan.sched.registers or ()):
            R, W = plan.register_name(k), plan.sched.register_widths[k]
            out.append(f"reg {vec(W)} {R};  // holds " + ", ".join(vals))
            for v in vals:
                w = plan.by_name[v].cell.out.width
                sl = R if w == W else f"{R}[{w - 1}:0]"
                out.append(f"wire {vec(w)} n_{v} = {sl};  // {v}, stage "
                           f"{plan.by_name[v].stage}")
        return out

    def units(self) -> list[str]:
        """Each shared unit: its port multiplexers (by stage) and its product."""
        out: list[str] = []
        for u in self.plan.units:
            out += ["", f"// unit {u.name}: {u.a_width} x {u.b_width} signed; narrower "
                    "operands sign-extended (signed words) or zero-extended (unsigned)"]
            for port, width, side in (("ua", u.a_width, 0), ("ub", u.b_width, 1)):
                arms = []
                for _, st, a, b in u.issues:
                    r = (a, b)[side]
                    arms.append((st, ext(r.ident, r.word.width, r.word.signed, width)))
                expr = arms[-1][1]
                for st, e in reversed(arms[:-1]):
                    expr = f"ph[{st}] ? {e} : ({expr})"
                out.append(f"wire signed {vec(width)} {port}_{u.name} = {expr};")
            out.append(f"wire signed {vec(u.p_width)} um_{u.name} = ua_{u.name} * "
                       f"ub_{u.name};")
        return out

    def clocked(self) -> list[str]:
        """The one clocked process: reset, then per stage strobe the stage's registers."""
        plan, nl, S = self.plan, self.plan.nl, self.plan.S
        rst = [f"ph <= {S}'d0;", "done_r <= 1'b0;", *(["primed <= 1'b0;"] * nl.has_primed),
               f"sticky <= {nl.n_flags}'d0;"]
        rst += [f"{r} <= {w}'d0;" for r, w in plan.reset_registers]
        shift = "accept" if S == 1 else f"{{ph[{S - 1}:1], accept}}"
        run = [f"ph <= {shift};", f"done_r <= ph[{S}];", "if (accept) begin",
               *[f"    r_{i.name} <= {i.name};" for i in nl.inputs if i.name not in nl.unread],
               "end"]
        run += [f"up_{u.name} <= um_{u.name};  // every cycle: the unit's product"
                for u in plan.units]
        for k in range(1, S + 1):
            u = plan.stage_updates(k)
            body = [f"{m.dst}{'' if m.bits is None else f'[{m.bits - 1}:0]'} <= {m.src};"
                    for m in u.moves]
            body += [f"sticky[{j}] <= sticky[{j}] | {ov};" for j, ov in u.flags]
            body += ["primed <= 1'b1;"] if u.last and nl.has_primed else []
            if body:
                run += [f"if (ph[{k}]) begin  // stage {k}", *[f"    {b}" for b in body],
                        "end"]
        return ["if (reset) begin", *[f"    {x}" for x in rst], "end else if (enable) begin",
                *[f"    {x}" for x in run], "end"]


class VerilogTarget(HdlTarget):
    name = "verilog"
    hash_file = "fxpb_top.v"
    hash_pattern = "design {hash}"
    language = "Verilog-2005"

    def context(self) -> dict[str, object]:
        plan, nl = self.plan, self.netlist
        e = VerilogEmitter(plan)
        body = e.body()
        ports = plan.ports()
        decl = []
        for i, p in enumerate(ports):
            rng = "" if p.width is None else f" {vec(p.width)}"
            d = f"{'output' if p.out else 'input '} wire{rng} {p.name}"
            d += "," if i < len(ports) - 1 else ""
            if p.name in nl.unread:  # an input the controller does not read
                off, on = "/* verilator lint_off UNUSEDSIGNAL */", "/* verilator lint_on " \
                    "UNUSEDSIGNAL */"
                d = f"{off} {d} {on}"
            decl.append((d, p.doc))
        fp = plan.flag_ports
        flag_assigns = [f"assign {f.name} = sticky[{f.lo + f.width - 1}:{f.lo}];" for f in fp]
        return {
            **self.common_context(),
            "ports": decl,
            "consts": [(f"localparam {vec(k.word.width)} K_{k.name} = "
                        f"{ulit(k.raw, k.word.width)};", f"{k.word} = {k.raw}·2^{-k.word.frac}"
                        f" ~ {k.value:.9g}: {k.doc}") for k in nl.consts
                       if k.name not in nl.unread],
            "flag_assigns": flag_assigns,
            "registers": e.registers(),
            "body": body,
            "clocked": e.clocked(),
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


TARGET = VerilogTarget
