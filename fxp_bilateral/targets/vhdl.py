"""VHDL target: ``fxpb_top.vhd`` for LabVIEW FPGA's IP Integration Node, its testbench, and an
integration note.

* ``fxpb_top.vhd``: VHDL-93 (analysed by GHDL with ``--std=93``, and also valid VHDL-2008),
  ``ieee.numeric_std`` only. The top entity has only ``std_logic`` and ``std_logic_vector``
  ports, none wider than 64 bits, one clock, a synchronous reset and a clock enable — what the
  IP Integration Node accepts. Same datapath, interface and timing as the Verilog target
  (:mod:`.hdl`).
* ``fxpb_tb.vhd``: self-checking VHDL-2008 testbench for GHDL (generics ``VECTORS`` and
  ``MAX_STEPS``): the same protocol and checks as the Verilog testbenches; ``std.env.finish``
  with status 1 on a mismatch, 2 on a malformed or missing file.
* ``INTEGRATION.md``: how to place the IP in a LabVIEW FPGA single-cycle Timed Loop.

numeric_std's ``resize`` of a signed value to fewer bits keeps the sign bit; it is used only
where the value provably fits (the netlist's widths). Wrapping and reinterpreting take slices.
"""

from __future__ import annotations

from pathlib import Path

from ..fixedpoint.fxtype import Round
from ..model.graph import Op
from ..templating import render
from ..toolchain import find_tool
from .base import GeneratedFile, Testbench, header_lines, run_tool
from .hdl import CellPlan, EventDrivenTestbench, HdlPlan, HdlTarget, Read, ascii_text, bits

#: registers start at 0 (an FPGA's configuration value; also no 'U' in simulation)
ZERO = " := (others => '0')"


def slv(w: int) -> str:
    return f"std_logic_vector({w - 1} downto 0)"


def sgn(w: int) -> str:
    return f"signed({w - 1} downto 0)"


def slit(v: int, w: int) -> str:
    """A ``w``-bit signed literal."""
    return f'signed\'("{bits(v, w)}")'


def blit(v: int, w: int) -> str:
    """A ``w``-bit std_logic_vector literal of the two's complement pattern of ``v``."""
    return f'"{bits(v, w)}"'


def as_signed(r: Read) -> str:
    """The operand's raw vector as a signed value of its signed width."""
    return f"signed({r.ident})" if r.word.signed else f"signed('0' & {r.ident})"


class VhdlEmitter:
    """Declarations and concurrent statements of a plan."""

    def __init__(self, plan: HdlPlan) -> None:
        self.plan = plan
        self.signals: list[str] = []
        self.reads: list[str] = []  #: concurrent slices out of shared registers

    def sig(self, name: str, typ: str, comment: str = "") -> None:
        self.signals.append(f"signal {name} : {typ};" + (f"  -- {comment}" if comment else ""))

    def aligned(self, r: Read, name: str, E: int) -> str:
        self.sig(name, sgn(E))
        v = f"resize({as_signed(r)}, {E})"
        return f"{name} <= shift_left({v}, {r.shift});" if r.shift else f"{name} <= {v};"

    def cell(self, cp: CellPlan) -> list[str]:
        c = cp.cell
        n = c.name
        E = c.exact.width
        out = [f"-- {cp.comment()}"]
        if c.doc:
            out.append(f"--   {c.doc}")
        if not (c.op is Op.MUL and self.plan.shared):
            self.sig(cp.e, sgn(E), f"{n} exact")
        if c.op is Op.MUL and self.plan.shared:
            out.append(f"-- the product: unit u{self.plan.sched.unit_of(n)}, registered in "
                       f"{cp.p}")
        elif c.op is Op.MUL:
            for tag, r in zip(("ma", "mb"), cp.reads, strict=True):
                self.sig(f"{tag}_{n}", sgn(r.word.signed_width))
                out.append(f"{tag}_{n} <= {as_signed(r)};")
            out.append(f"{cp.e} <= resize(ma_{n} * mb_{n}, {E});")
        elif c.op is Op.NEG:
            out.append(self.aligned(cp.reads[0], f"oa_{n}", E))
            out.append(f"{cp.e} <= -oa_{n};")
        elif c.op in (Op.ADD, Op.SUB):
            out.append(self.aligned(cp.reads[0], f"oa_{n}", E))
            out.append(self.aligned(cp.reads[1], f"ob_{n}", E))
            out.append(f"{cp.e} <= oa_{n} {'+' if c.op is Op.ADD else '-'} ob_{n};")
        else:  # CLAMP: min(max(a, -lim), lim), lim > 0
            out.append(self.aligned(cp.reads[0], f"oa_{n}", E))
            out.append(self.aligned(cp.reads[1], f"ob_{n}", E))
            out.append(f"{cp.e} <= ob_{n} when oa_{n} > ob_{n} else -ob_{n} when oa_{n} < "
                       f"-ob_{n} else oa_{n};")
        src = cp.exact_src
        sh = c.shift
        R = c.rounded.width
        W = c.out.width
        if sh > 0 and c.rnd is not Round.TRUNCATE:
            B = c.round_width
            self.sig(f"bs_{n}", sgn(B), "biased for rounding")
            terms = [f"resize({src}, {B})", slit(cp.bias, B)]
            if c.rnd is Round.HALF_EVEN:
                terms.append(f"signed'('0' & {src}({sh}))")
            out.append(f"bs_{n} <= {' + '.join(terms)};")
            src = f"bs_{n}"
        self.sig(f"r_{n}", sgn(R), "rounded")
        if sh > 0:
            out.append(f"r_{n} <= resize(shift_right({src}, {sh}), {R});")
        elif sh < 0:
            out.append(f"r_{n} <= shift_left(resize({src}, {R}), {-sh});")
        else:
            out.append(f"r_{n} <= resize({src}, {R});")
        self.sig(cp.q, slv(W), f"{n} {c.out}")
        low = f"std_logic_vector(r_{n}({W - 1} downto 0))"
        if c.can_overflow:
            for s in ("hi", "lo", "ov"):
                self.sig(f"{s}_{n}", "std_logic")
            out.append(f"hi_{n} <= '1' when r_{n} > {slit(c.hi, R)} else '0';")
            out.append(f"lo_{n} <= '1' when r_{n} < {slit(c.lo, R)} else '0';")
            out.append(f"ov_{n} <= hi_{n} or lo_{n};")
            if cp.saturates:
                out.append(f"{cp.q} <= {blit(c.hi, W)} when hi_{n} = '1' else "
                           f"{blit(c.lo, W)} when lo_{n} = '1' else {low};")
            else:
                out.append(f"{cp.q} <= {low};  -- wrap")
        else:
            out.append(f"{cp.q} <= {low};")
        return out

    def body(self) -> list[str]:
        out: list[str] = []
        first = self.plan.primed_first_read_by()
        for cp in self.plan.cells:
            for pr in first.get(cp.name, []):
                self.sig(pr.ident, slv(pr.width), f"{pr.register} as read in its stage")
                out += ["", f"-- {pr.register}: the register, or on the first period after "
                        "reset its source (no start-up kick)",
                        f"{pr.ident} <= {pr.state} when primed = '1' else {pr.src};"]
            out.append("")
            out += self.cell(cp)
        return out + self.units()

    def registers(self) -> list[str]:
        plan, nl = self.plan, self.plan.nl
        out = [f"signal r_{i.name} : {slv(i.word.width)}{ZERO};  -- captured {i.name}"
               for i in nl.inputs if i.name not in nl.unread]
        out += [f"signal s_{r.name} : {slv(r.word.width)}{ZERO};  -- {r.word}: {r.doc}"
                for r in nl.registers]
        out += [f"signal o_{o} : {slv(nl.cell(o).out.width)}{ZERO};  -- output {o}"
                for o in nl.outputs]
        if plan.shared:
            return out + self.shared_registers()
        out += [f"signal {cp.p} : {sgn(cp.cell.exact.width)}{ZERO};  -- product of "
                f"{cp.name} (DSP48E M/P register), stage {cp.product_stage}"
                for cp in plan.cells if cp.cell.op is Op.MUL]
        out += [f"signal {cp.n} : {slv(cp.cell.out.width)}{ZERO};  -- {cp.name}, stage "
                f"{cp.stage}" for cp in plan.registered_cells]
        return out

    def shared_registers(self) -> list[str]:
        """Declarations of the units' product registers and the shared value registers; the
        slices that read a product or a value out of them go to ``self.reads``."""
        plan = self.plan
        out = []
        for u in plan.units:
            names = ", ".join(f"{p} (stage {st})" for p, st, _, _ in u.issues)
            out.append(f"signal up_{u.name} : {sgn(u.p_width)}{ZERO};  -- unit {u.name} product "
                       f"(DSP48E M/P register): {names}")
            for p, _, _, _ in u.issues:
                E = plan.by_name[p].cell.exact.width
                out.append(f"signal p_{p} : {sgn(E)};")
                src = (f"up_{u.name}({E - 1} downto 0)" if E <= u.p_width else
                       f"resize(up_{u.name}, {E})")  # an exact word wider than the product
                self.reads.append(f"p_{p} <= {src};")
        for k, vals in enumerate(plan.sched.registers or ()):
            R, W = plan.register_name(k), plan.sched.register_widths[k]
            out.append(f"signal {R} : {slv(W)}{ZERO};  -- holds " + ", ".join(vals))
            for v in vals:
                w = plan.by_name[v].cell.out.width
                out.append(f"signal n_{v} : {slv(w)};  -- {v}, stage {plan.by_name[v].stage}")
                self.reads.append(f"n_{v} <= {R}({w - 1} downto 0);")
        return out

    def units(self) -> list[str]:
        """Each shared unit: its port multiplexers (by stage) and its product."""
        out: list[str] = []
        for u in self.plan.units:
            out += ["", f"-- unit {u.name}: {u.a_width} x {u.b_width} signed; narrower "
                    "operands sign-extended (signed words) or zero-extended (unsigned)"]
            for port, width, side in (("ua", u.a_width, 0), ("ub", u.b_width, 1)):
                self.sig(f"{port}_{u.name}", sgn(width))
                arms = []
                for _, st, a, b in u.issues:
                    r = (a, b)[side]
                    arms.append((st, f"resize({as_signed(r)}, {width})"))
                expr = " else ".join(f"{e} when ph({st}) = '1'" for st, e in arms[:-1])
                expr = f"{expr} else {arms[-1][1]}" if expr else arms[-1][1]
                out.append(f"{port}_{u.name} <= {expr};")
            self.sig(f"um_{u.name}", sgn(u.p_width))
            out.append(f"um_{u.name} <= ua_{u.name} * ub_{u.name};")
        return out

    def clocked(self) -> list[str]:
        plan, nl, S = self.plan, self.plan.nl, self.plan.S
        rst = ["ph <= (others => '0');", "done_r <= '0';", *(["primed <= '0';"] * nl.has_primed),
               "sticky <= (others => '0');"]
        rst += [f"{r} <= (others => '0');" for r, _ in plan.reset_registers]
        run = ["ph(1) <= accept;" if S == 1 else f"ph <= ph({S - 1} downto 1) & accept;",
               f"done_r <= ph({S});", "if accept = '1' then",
               *[f"    r_{i.name} <= {i.name};" for i in nl.inputs if i.name not in nl.unread],
               "end if;"]
        run += [f"up_{u.name} <= um_{u.name};  -- every cycle: the unit's product"
                for u in plan.units]
        for k in range(1, S + 1):
            u = plan.stage_updates(k)
            body = [f"{m.dst}{'' if m.bits is None else f'({m.bits - 1} downto 0)'} <= "
                    f"{m.src};" for m in u.moves]
            body += [f"sticky({j}) <= sticky({j}) or {ov};" for j, ov in u.flags]
            body += ["primed <= '1';"] if u.last and nl.has_primed else []
            if body:
                run += [f"if ph({k}) = '1' then  -- stage {k}", *[f"    {b}" for b in body],
                        "end if;"]
        return ["if reset = '1' then", *[f"    {x}" for x in rst], "elsif enable = '1' then",
                *[f"    {x}" for x in run], "end if;"]


class VhdlTarget(HdlTarget):
    name = "vhdl"
    hash_file = "fxpb_top.vhd"
    hash_pattern = "design {hash}"
    language = "VHDL-93, numeric_std"

    def context(self) -> dict[str, object]:
        plan, nl = self.plan, self.netlist
        e = VhdlEmitter(plan)
        registers = e.registers()
        body = e.reads + e.body()
        ports = plan.ports()
        decl = []
        for i, p in enumerate(ports):
            typ = "std_logic" if p.width is None else slv(p.width)
            d = f"{p.name:8s} : {'out' if p.out else 'in '} {typ}"
            decl.append((d + (";" if i < len(ports) - 1 else ""), p.doc))
        fp = plan.flag_ports
        return {
            **self.common_context(),
            "ports": decl,
            "port_table": [(p, "std_logic" if p.width is None else slv(p.width))
                           for p in ports],
            "consts": [(f"constant K_{k.name} : {slv(k.word.width)} := "
                        f"{blit(k.raw, k.word.width)};", f"{k.word} = {k.raw}·2^{-k.word.frac}"
                        f" ~ {k.value:.9g}: {k.doc}") for k in nl.consts],
            "flag_assigns": [f"{f.name} <= sticky({f.lo + f.width - 1} downto {f.lo});"
                             for f in fp],
            "registers": registers,
            "signals": e.signals,
            "body": body,
            "clocked": e.clocked(),
            "flag_concat": " & ".join(f.name for f in reversed(fp)),
            "rate_khz": f"{self.options.clock_hz / plan.latency / 1e3:.0f}",
            "period_cycles": self.options.period_cycles,
            "latency_ns": f"{plan.latency * 1e9 / self.options.clock_hz:g}",
        }

    def files(self) -> list[GeneratedFile]:
        ctx = self.context()
        tb = {**ctx, "header": header_lines(self.netlist, self.options,
                                            "Self-checking testbench of the VHDL datapath.")}
        note = {**ctx, "header": header_lines(self.netlist, self.options,
                                              "Integration note of the VHDL datapath.")}
        return [
            GeneratedFile("fxpb_top.vhd", ascii_text(render("vhdl/fxpb_top.vhd.j2", **ctx))),
            GeneratedFile("fxpb_tb.vhd", ascii_text(render("vhdl/fxpb_tb.vhd.j2", **tb))),
            GeneratedFile("INTEGRATION.md", render("vhdl/INTEGRATION.md.j2", **note)),
        ]

    @classmethod
    def testbenches(cls, sanitize: bool = False) -> list[Testbench]:
        return [GhdlTestbench()]


class GhdlTestbench(EventDrivenTestbench):
    """fxpb_tb.vhd under GHDL (VHDL-2008; the design is also analysed as VHDL-93 and
    synthesized by ``ghdl --synth --std=93``: its exit status is the synthesizability check,
    its output is not used). GHDL's LLVM back end (``ghdl-llvm``, about twice as fast here) is
    used when it is installed."""

    name = "ghdl"
    tools = ("ghdl",)

    def build(self, src: Path, work: Path, tools: dict[str, str]) -> list[str]:
        g = tools["ghdl"]
        llvm = find_tool("ghdl-llvm")
        top = str((src / "fxpb_top.vhd").resolve())
        wd = f"--workdir={work}"
        run_tool([g, "-s", "--std=93", wd, top], "vhdl (ghdl, VHDL-93)", cwd=work)
        synth = work / "synth93"  # its own library: the design as VHDL-93, synthesized
        synth.mkdir(exist_ok=True)
        run_tool([g, "--synth", "--std=93", f"--workdir={synth}", top, "-e", "fxpb_top"],
                 "vhdl (ghdl --synth, VHDL-93)", cwd=work)
        ghdl = llvm or g
        for f in (top, str((src / "fxpb_tb.vhd").resolve())):
            run_tool([ghdl, "-a", "--std=08", wd, f], "vhdl (ghdl)", cwd=work)
        if llvm:
            exe = work / "fxpb_tb"
            run_tool([ghdl, "-e", "--std=08", wd, "-o", str(exe), "fxpb_tb"], "vhdl (ghdl)",
                     cwd=work)
            return [str(exe)]
        run_tool([ghdl, "-e", "--std=08", wd, "fxpb_tb"], "vhdl (ghdl)", cwd=work)
        return [ghdl, "-r", "--std=08", wd, "fxpb_tb"]

    def run_args(self, vector_file: Path, max_steps: int | None) -> list[str]:
        return [f"-gVECTORS={Path(vector_file).resolve()}",
                f"-gMAX_STEPS={-1 if max_steps is None else max_steps}",
                "--ieee-asserts=disable-at-0"]


TARGET = VhdlTarget
