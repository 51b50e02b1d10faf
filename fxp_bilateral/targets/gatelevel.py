"""Gate-level simulation: the synthesized netlist of the generated Verilog, simulated with
Yosys's own models of the primitives, on the golden vectors, integer by integer.

``verify verilog --netlist xc7|ecp5`` synthesizes ``fxpb_top.v`` as the hardware report and
place and route do (``synth_xilinx -family xc7 -noiopad``; ``synth_ecp5``), writes the mapped
netlist (``splitnets``, ``write_verilog -noattr``: every bit a net of its own) and builds it with
Verilator and the share folder's models of the primitives the netlist instantiates:
``xilinx/cells_sim.v`` (LUT1–LUT6, INV, CARRY4, FDRE/FDSE, DSP48E1 …) or ``ecp5/cells_sim.v``
(LUT4, CCU2C, PFUMX, L6MUX21, TRELLIS_FF …), driven by the same C++ testbench as the RTL
(``fxpb_tb_verilator.cpp``: the netlist keeps the ports), every step of every vector set. The
mapping, DSP inference, register packing into the DSP48E1 and carry chains included, is then
proven on the vectors, not assumed.

Why Verilator: on the default design's netlist (about 4,700 xc7 or 7,100 ECP5 primitive
instances, 26 cycles per step) it runs 2,500–3,400 steps/s; Icarus Verilog runs the same
netlist and testbench at about 12 steps/s, 10 hours for the committed vectors. Verilator's
2-state model loses little here: reset clears the state, every other register is loaded before
it is read, and a flip-flop without a reset value (Yosys writes INIT x) starts with random bits
(``--x-initial unique`` and the testbench's random reset), so a read before the load would
mismatch. The models' vector-wide carry signals
(CARRY4's ``CO``, the DSP48E1's internal carries) are split per bit (a Verilator config
``split_var``), else Verilator evaluates the chains as combinational loops, 10x slower.

ECP5's MULT18X18D: Yosys ships only a blackbox of it (``cells_bb.v``), no simulation model.
``synth_ecp5`` instantiates it in one configuration only (``dsp_map``: A, B; C, SOURCEA/B tied
0; every register bypassed, the parameters at their defaults, checked on the netlist before the
build), where the primitive is the product of A and B, each two's complement when its
SIGNEDA/SIGNEDB pin is high, else unsigned (Lattice TN1267): :data:`MULT18X18D_MODEL` is that
model, 8 lines, the only one not Yosys's own.

Virtex-5: Yosys has no simulation model of the DSP48E (``cells_xtra.v`` declares its ports
only), so an ``xc5v`` netlist cannot be simulated. The ``xc7`` run proves what the two
families' synthesis shares (``synth_xilinx`` maps the same LUT6, INV, CARRY4 and FD* cells, the
products tiled the same way into 25x18 slices), but not the xc5v DSP48E instances'
configuration (``xc5v_dsp_map.v``) nor the absence of packed registers there.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import ClassVar

from ..errors import UserError
from .base import Testbench, run_tool
from .yosys import ECP5_ORDER, TOP_FILE, XILINX_ORDER, Yosys, require_yosys, run_yosys

#: families the gate-level simulation supports, and the synthesis script of each
NETLIST_FAMILIES = {
    "xc7": f"read_verilog {TOP_FILE}; synth_xilinx -family xc7 -noiopad -top fxpb_top",
    "ecp5": f"read_verilog {TOP_FILE}; synth_ecp5 -top fxpb_top",
}
_WRITE = "; splitnets; write_verilog -noattr netlist.v"
#: per family: the model library in the share folder, Verilator split_var entries
_MODELS = {"xc7": ("xilinx/cells_sim.v", (("CARRY4", "CO"), ("DSP48E1", "int_carry_in"),
                                          ("DSP48E1", "int_carry_out"))),
           "ecp5": ("ecp5/cells_sim.v", ())}


def _mult18x18d_model() -> str:
    a = ", ".join(f"A{i}" for i in reversed(range(18)))
    b = ", ".join(f"B{i}" for i in reversed(range(18)))
    p = ", ".join(f"P{i}" for i in reversed(range(36)))
    ins = [*(f"{x}{i}" for x in "ABC" for i in range(18)), "SIGNEDA", "SIGNEDB", "SOURCEA",
           "SOURCEB", *(f"{x}{i}" for x in ("CLK", "CE", "RST") for i in range(4))]
    return "\n".join([
        "// MULT18X18D, unregistered (the one configuration synth_ecp5 instantiates): P = A*B,",
        "// each operand two's complement when its SIGNED pin is high, else unsigned.",
        "/* verilator lint_off UNUSEDSIGNAL */",
        f"module MULT18X18D(input {', '.join(ins)},",
        f"    output {p}, SIGNEDP);",
        f"    wire signed [18:0] sa = {{SIGNEDA & A17, {a}}};",
        f"    wire signed [18:0] sb = {{SIGNEDB & B17, {b}}};",
        "    wire signed [37:0] prod = sa * sb;",
        f"    assign {{{p}}} = prod[35:0];",
        "    assign SIGNEDP = SIGNEDA | SIGNEDB;",
        "endmodule",
        "/* verilator lint_on UNUSEDSIGNAL */",
        ""])


#: the ECP5 multiplier's model (module doc)
MULT18X18D_MODEL = _mult18x18d_model()


def synthesize_netlist(verilog: str, family: str, y: Yosys) -> str:
    """The mapped netlist of ``verilog`` (Verilog text of primitive instances)."""
    if family not in NETLIST_FAMILIES:
        raise UserError(f"--netlist {family}: choose {' or '.join(NETLIST_FAMILIES)} (Yosys "
                        "has no simulation model of the Virtex-5 DSP48E)")
    return run_yosys(y, verilog, NETLIST_FAMILIES[family] + _WRITE, ["netlist.v"],
                     what=f"synthesis for the {family} netlist")["netlist.v"]


def check_netlist(text: str, family: str) -> None:
    """The ECP5 netlist's MULT18X18D instances are in the configuration the model covers."""
    if family != "ecp5":
        return
    if re.search(r"\bMULT18X18D\s*#\s*\(", text):
        raise UserError("ecp5 netlist: a MULT18X18D with parameters (registers?); the "
                        "gate-level model covers the unregistered multiplier only")
    for pin in ("SOURCEA", "SOURCEB"):
        for m in re.finditer(rf"\.{pin}\(([^)]*)\)", text):
            if m.group(1).strip() not in ("1'h0", "1'b0"):
                raise UserError(f"ecp5 netlist: a MULT18X18D with {pin} = {m.group(1)}; the "
                                "gate-level model covers A x B only")


def model_library(y: Yosys, family: str) -> Path:
    lib, _ = _MODELS[family]
    if y.share is None or not (y.share / lib).is_file():
        raise UserError(f"{y.short}: its simulation models ({lib}) not found in its share "
                        "folder; reinstall Yosys (apt-get install yosys, or pip install "
                        "'fxp-bilateral[fpga]')")
    return y.share / lib


def build_netlist_sim(netlist: str, family: str, y: Yosys, src: Path, work: Path,
                      tools: dict[str, str]) -> list[str]:
    """Verilator on a mapped netlist with the primitives' models and the RTL's C++
    testbench (``src/fxpb_tb_verilator.cpp``); returns the command that runs it."""
    check_netlist(netlist, family)
    lib = model_library(y, family)
    _, splits = _MODELS[family]
    (work / "netlist.v").write_text(netlist, encoding="utf-8")
    vlt = work / "gate.vlt"
    vlt.write_text("`verilator_config\n" + "".join(
        f'split_var -module "{m}" -var "{v}"\n' for m, v in splits), encoding="utf-8")
    files = [str(vlt), str(work / "netlist.v"), str(lib)]
    if family == "ecp5":
        (work / "mult18x18d.v").write_text(MULT18X18D_MODEL, encoding="utf-8")
        files.append(str(work / "mult18x18d.v"))
    obj = work / "obj_dir"
    run_tool([tools["verilator"], "--cc", "--exe", "--build", "-j", "2", "-O2", "-Wno-fatal",
              "-Wno-lint", "-Wno-style", "--x-assign", "unique", "--x-initial", "unique",
              "--Mdir", str(obj), "-o", "fxpb_tb", "--top-module", "fxpb_top",
              f"-I{lib.parent}", *files, str((src / "fxpb_tb_verilator.cpp").resolve()),
              "-CFLAGS", "-O1"], f"verilog {family} netlist (verilator)", timeout=3600)
    return [str(obj / "fxpb_tb")]


class NetlistTestbench(Testbench):
    """The synthesized netlist of ``fxpb_top.v`` under Verilator (module doc), every step."""

    family: ClassVar[str] = ""
    tools = ("verilator", "g++", "make")
    timeout_s = 7200.0

    def __init__(self, yosys: Yosys) -> None:
        self.yosys = yosys

    def build(self, src: Path, work: Path, tools: dict[str, str]) -> list[str]:
        text = (src / TOP_FILE).read_text(encoding="utf-8")
        net = synthesize_netlist(text, self.family, self.yosys)
        return build_netlist_sim(net, self.family, self.yosys, src, work, tools)

    def run_args(self, vector_file: Path, max_steps: int | None) -> list[str]:
        return [str(vector_file)] + ([str(max_steps)] if max_steps else [])


class Xc7NetlistTestbench(NetlistTestbench):
    name = "verilator-xc7"
    family = "xc7"


class Ecp5NetlistTestbench(NetlistTestbench):
    name = "verilator-ecp5"
    family = "ecp5"


def netlist_testbench(family: str, yosys_choice: str | None = None) -> NetlistTestbench:
    """The gate-level testbench of a family, with its Yosys (``--yosys``, else the family's
    order: ECP5 as for place and route)."""
    if family not in NETLIST_FAMILIES:
        raise UserError(f"--netlist {family}: choose {' or '.join(NETLIST_FAMILIES)} (Yosys "
                        "has no simulation model of the Virtex-5 DSP48E)")
    y = require_yosys(yosys_choice, ECP5_ORDER if family == "ecp5" else XILINX_ORDER)
    model_library(y, family)
    cls = Xc7NetlistTestbench if family == "xc7" else Ecp5NetlistTestbench
    return cls(y)
