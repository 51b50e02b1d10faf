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
from typing import assert_never

from ..templating import render
from ..toolchain import find_tool
from . import rtl, rtl_build
from .base import GeneratedFile, Testbench, header_lines, run_tool
from .hdl import EventDrivenTestbench, HdlTarget, ascii_text, bits
from .hdl_ports import flag_ports, ports
from .rtl import Sig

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


def as_signed(src: str, word_signed: bool) -> str:
    """A raw vector as a signed value of its signed width (unsigned: one bit more)."""
    return f"signed({src})" if word_signed else f"signed('0' & {src})"


def sig_type(sig: Sig) -> str:
    if sig.width is None:
        return "std_logic"
    return sgn(sig.width) if sig.signed else slv(sig.width)


class VhdlDialect(rtl.Dialect):
    """VHDL-93 (numeric_std) spelling of the statement model (:mod:`.rtl`): arithmetic on
    ``signed``, raw words as ``std_logic_vector``, slices where a value is reinterpreted."""

    comment = "--"

    def expr(self, e: rtl.Expr) -> str:
        match e:
            case rtl.Extend():
                v = f"resize({as_signed(e.src, e.word_signed)}, {e.to})"
                return f"shift_left({v}, {e.shift})" if e.shift else v
            case rtl.AsSigned():
                return as_signed(e.src, e.word_signed)
            case rtl.Product():
                return f"resize({e.a} * {e.b}, {e.to})"
            case rtl.Literal():
                return slit(e.value, e.width)
            case rtl.Negate():
                return f"-{e.a}"
            case rtl.AddSub():
                return f"{e.a} {e.op} {e.b}"
            case rtl.Biased():
                terms = [f"resize({e.src}, {e.to})", slit(e.const, e.to)]
                if e.odd_bit is not None:
                    terms.append(f"signed'('0' & {e.src}({e.odd_bit}))")
                return " + ".join(terms)
            case rtl.Rounded():
                if e.n > 0:
                    return f"resize(shift_right({e.src}, {e.n}), {e.to})"
                if e.n < 0:
                    return f"shift_left(resize({e.src}, {e.to}), {-e.n})"
                return f"resize({e.src}, {e.to})"
            case rtl.Compare():
                return f"'1' when {e.a} {e.op} {slit(e.value, e.width)} else '0'"
            case rtl.Or():
                return f"{e.a} or {e.b}"
            case rtl.Low():
                return f"std_logic_vector({e.src}({e.to - 1} downto 0))"
            case rtl.SatSelect():
                return (f"{blit(e.hi_value, e.to)} when {e.hi} = '1' else {blit(e.lo_value, e.to)} "
                        f"when {e.lo} = '1' else std_logic_vector({e.src}({e.to - 1} downto 0))")
            case rtl.Choose():
                return f"{e.a} when {e.cond} = '1' else {e.b}"
            case rtl.PhaseMux():
                arms = [f"{self.expr(a)} when ph({st}) = '1'" for st, a in e.arms[:-1]]
                return " else ".join([*arms, self.expr(e.arms[-1][1])])
            case rtl.CompareSigs():
                op = {"==": "=", "!=": "/="}.get(e.op, e.op)
                return f'"1" when {e.a} {op} {e.b} else "0"'
            case rtl.Gate():
                return f"not {e.a}" if e.b is None else f"{e.a} {e.op} {e.b}"
            case rtl.Pick():
                return f"{e.a} when {e.cond}(0) = '1' else {e.b}"
            case rtl.PickIf():
                op = {"==": "=", "!=": "/="}.get(e.op, e.op)
                return f"{e.a} when {e.x} {op} {e.y} else {e.b}"
            case rtl.RomRead():
                return f"{e.rom.upper()}(to_integer(unsigned({e.index})))"
            case rtl.MemRead():
                word = f"{e.mem}(to_integer(unsigned({e.index})))"
                return word if e.valid is None else f"{word} when {e.valid} = '1' else " \
                    "(others => '0')"
            case rtl.BitAt():
                return f"{e.src}(to_integer(unsigned({e.index})))"
            case rtl.Cat():
                return f"{e.hi} & {e.lo}"
            case rtl.IsAxis():
                if e.below:
                    return f"'1' when unsigned({e.index}) < {e.value} else '0'"
                return f"'1' when {e.index} = {blit(e.value, e.width)} else '0'"
            case rtl.AxisPick():
                last = e.arms if e.zero else e.arms[:-1]
                arms = [f"{arm} when {e.index} = {blit(a, e.width)}"
                        for a, arm in enumerate(last)]
                return " else ".join([*arms, "(others => '0')" if e.zero else e.arms[-1]])
            case rtl.Slice():
                if e.to <= e.width:
                    return f"{e.src}({e.to - 1} downto 0)"
                return f"resize({e.src}, {e.to})"  # a signed word sign-extended
            case _:
                assert_never(e)

    def assign(self, a: rtl.Assign) -> tuple[str | None, str]:
        note = f"  -- {a.comment}" if a.comment else ""
        return (f"signal {a.sig.name} : {sig_type(a.sig)};{note}",
                f"{a.sig.name} <= {self.expr(a.expr)};")

    def reg(self, r: rtl.Reg) -> list[str]:
        zero = ZERO if r.sig.width is not None else " := '0'"
        return [f"signal {r.sig.name} : {sig_type(r.sig)}{zero};  -- {r.comment}"]

    def const(self, c: rtl.Const) -> str:
        return (f"constant {c.name} : {slv(c.width)} := {blit(c.raw, c.width)};  -- "
                f"{c.comment}")

    def rom(self, r: rtl.Rom) -> list[str]:
        """An array type and a constant of it: a combinational ROM (2^index_width words, at
        least 2: GHDL 2.0's --synth fails an assertion on a one-element array constant)."""
        words = r.words
        t, n = f"{r.name}_t", len(words)
        out = [f"-- {r.comment}", f"type {t} is array (0 to {n - 1}) of {sgn(r.width)};",
               f"constant {r.name.upper()} : {t} := ("]
        out += [f"{self.indent}{k} => {slit(v, r.width)}" + ("," if k < n - 1 else "")
                for k, v in enumerate(words)]
        return out + [");"]

    def clear(self, c: rtl.Clear) -> str:
        return f"{c.dst} <= '0';" if c.width is None else f"{c.dst} <= (others => '0');"

    def load(self, x: rtl.Load) -> str:
        dst = x.dst if x.bits is None else f"{x.dst}({x.bits - 1} downto 0)"
        return f"{dst} <= {x.src};" + (f"  -- {x.comment}" if x.comment else "")

    def sequence(self, x: rtl.Sequence) -> str:
        S = x.stages
        return f"ph(1) <= {x.src};" if S == 1 else f"ph <= ph({S - 1} downto 1) & {x.src};"

    def mem(self, m: rtl.Mem) -> list[str]:
        return [f"type {m.name}_t is array (0 to {m.depth - 1}) of {slv(m.width)};",
                f"signal {m.name} : {m.name}_t;  -- {m.comment}"]

    def store(self, x: rtl.Store) -> str:
        return f"{x.mem}(to_integer(unsigned({x.index}))) <= {x.src};"

    def set_bit_at(self, x: rtl.SetBitAt) -> str:
        return f"{x.dst}(to_integer(unsigned({x.index}))) <= '1';"

    def load_bit(self, x: rtl.LoadBit) -> str:
        return f"{x.dst} <= {x.src}({x.k});"

    def set_flag(self, x: rtl.SetFlag) -> str:
        return f"{x.vec}({x.j}) <= {x.vec}({x.j}) or {x.ov};"

    def set_one(self, x: rtl.SetOne) -> str:
        return f"{x.dst} <= '1';"

    def when(self, x: rtl.When) -> tuple[str, str]:
        cond = x.cond if x.strobe is None else f"{x.cond}({x.strobe})"
        return (f"if {cond} = '1' then" + (f"  -- {x.comment}" if x.comment else ""),
                "end if;")

    def process(self, reset: list[str], run: list[str]) -> list[str]:
        i = self.indent
        return ["if reset = '1' then", *(i + x for x in reset), "elsif enable = '1' then",
                *(i + x for x in run), "end if;"]


class VhdlTarget(HdlTarget):
    name = "vhdl"
    hash_file = "fxpb_top.vhd"
    hash_pattern = "design {hash}"
    language = "VHDL-93, numeric_std"

    def context(self) -> dict[str, object]:
        plan = self.plan
        r = VhdlDialect().render(rtl_build.build(plan))
        port_list = ports(plan)
        decl = []
        for i, p in enumerate(port_list):
            typ = "std_logic" if p.width is None else slv(p.width)
            d = f"{p.name:8s} : {'out' if p.out else 'in '} {typ}"
            decl.append((d + (";" if i < len(port_list) - 1 else ""), p.doc))
        fp = flag_ports(plan.nl)
        return {
            **self.common_context(),
            "ports": decl,
            "port_table": [(p, "std_logic" if p.width is None else slv(p.width))
                           for p in port_list],
            "consts": r.consts,
            "roms": r.roms,
            "flag_assigns": [f"{f.name} <= {'sticky' if plan.axes == 1 else 'y_flags'}"
                             f"({f.lo + f.width - 1} downto {f.lo});" for f in fp],
            "registers": r.registers,
            "signals": r.signals,
            "body": r.body,
            "clocked": r.clocked,
            "flag_concat": " & ".join(f.name for f in reversed(fp)),
            "rate_khz": f"{self.options.clock_hz / plan.latency / 1e3:.0f}",
            # several axes: start to done of all of them bounds the control rate
            "axes_rate_khz": f"{self.options.clock_hz / plan.axes_latency / 1e3:.0f}",
            "period_cycles": self.options.period_cycles,
            "latency_ns": f"{plan.latency * 1e9 / self.options.clock_hz:g}",
            "axes_latency_ns": f"{plan.axes_latency * 1e9 / self.options.clock_hz:g}",
            "axes_slack": self.options.period_cycles - plan.axes_latency - plan.axes - 1,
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

