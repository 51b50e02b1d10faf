"""The hardware report: Yosys ``synth_xilinx`` on the generated Verilog, for the Virtex-5 of
the paper's board or a current 7-series part.

``--family xc5v`` (the default): the PXI-7841R's Virtex-5 LX30, DSP48E slices. ``--family xc7``:
7-series (DSP48E1; NI's current R-series and FlexRIO boards, budget of the PXIe-7846R's
Kintex-7 160T). Both DSP slices multiply 25 × 18 signed, so the netlist's DSP estimate
(:mod:`fxp_bilateral.netlist.dsp`) is one function for both, held against Yosys's count.

Cell counts (DSP48, LUT — LUT1–LUT6 and INV together, and the inverters apart, which a vendor
tool absorbs into the LUTs they drive —, FF, CARRY4, SRL, MUXF7/8) against the part, the logic
depth of the longest register-to-register path, and the latency and control rate of the
datapath at the clock. This is a Yosys estimate, not an ISE or Vivado result: no placement, no
routing, no timing analysis (the routed figure of an ECP5 is ``hw-report --pnr``,
:mod:`.pnr`).

Logic depth is measured on the mapped netlist (Yosys's JSON) by this module, not by ``ltp``
(Yosys 0.23's ``ltp -noff`` walks straight through the mapped flip-flops): along every path
from a flip-flop, a constant or an input port to a flip-flop or an output port, it counts the
LUTs (LUT1–LUT6 and INV), the CARRY4 cells and the DSP slices (a slice whose A/B, M or P
register Yosys packed is a register), and reports the path with the most LUT levels (ties: the
most CARRY4), named by the controller's nodes (:mod:`.nodemap`), with the levels the stage
schedule's model counts for the same nodes (``netlist/schedule.py``). A rough delay of that
path is given with the figures it assumes; it is not a timing analysis.

Synthesis results are cached on disk (:mod:`.yosys`).

Register packing: Yosys (0.23 and 0.71 alike) maps each product to DSP48E slices for ``xc5v``
but packs none of the product registers into them (they are counted as FFs; a vendor flow
absorbs them into the DSP48E's M/P registers: ``product_register_ff`` says how many FFs that
is); for ``xc7`` its ``xilinx_dsp`` pass packs them (the M register, and an operand register
into B) into the DSP48E1: ``dsp_packed`` counts the slices with a packed register.
"""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

from ..config import MAX_AXES
from ..errors import ToolFailure, UserError
from ..netlist.dsp import dsp48e_total
from ..netlist.ir import products, roms
from ..netlist.netlist import Netlist
from .base import TargetOptions
from .hdl import HdlPlan
from .hdl_axes import axes_fit, axis_const_reads
from .nodemap import NodeMap, ordered_unique
from .verilog import VerilogTarget
from .yosys import (
    TOP_FILE,
    XILINX_ORDER,
    Yosys,
    cache_dir,
    cached,
    find_yosys,
    require_yosys,
    run_yosys,
)

if TYPE_CHECKING:
    from pathlib import Path

__all__ = ["FAMILIES", "HwReport", "Yosys", "cache_dir", "find_yosys", "hw_report",
           "require_yosys", "trade_off"]


@dataclass(frozen=True)
class Family:
    """A Xilinx family Yosys synthesizes for, and the part its report is held against."""

    name: str  #: synth_xilinx -family
    title: str
    dsp_cell: str  #: the DSP slice Yosys maps products to (25 x 18 signed for both)
    part: str
    board: str
    budget: dict[str, int]


FAMILIES = {
    "xc5v": Family("xc5v", "Virtex-5", "DSP48E", "XC5VLX30", "NI PXI-7841R",
                   {"dsp48e": 32, "lut": 19_200, "ff": 19_200}),
    "xc7": Family("xc7", "7-series", "DSP48E1", "XC7K160T", "NI PXIe-7846R (Kintex-7)",
                  {"dsp48e": 600, "lut": 101_400, "ff": 202_800}),
}
#: the PXI-7841R's Virtex-5 LX30 (XC5VLX30)
LX30 = dict(FAMILIES["xc5v"].budget)
#: the board's ADC conversion rate (samples per second): the fastest useful control rate
ADC_RATE_HZ = 200_000
#: rough delays behind ``est_path_ns`` (ns): LUT level with its routing, CARRY4, DSP48E
#: multiply without its internal registers, clock-to-out plus setup
DELAY_MODEL_NS = {"lut": 0.8, "carry4": 0.1, "dsp48e": 4.5, "ff": 1.0}

#: the Yosys script of the report (``{family}``: xc5v, xc7)
SYNTH_SCRIPT = (f"read_verilog {TOP_FILE}; synth_xilinx -family {{family}} -noiopad "
                "-top fxpb_top; write_json net.json")
_SEQUENTIAL = re.compile(r"^(FD|SRL|RAMB|BUFG)")
#: DSP48 parameters that, when non-zero, put a register in the slice
_DSP_REGS = ("AREG", "BREG", "MREG", "PREG")


@dataclass
class PathDepth:
    luts: int = 0
    carry4: int = 0
    dsp48e: int = 0
    cells: list[str] = field(default_factory=list)  #: the path's cells, start to end

    def key(self) -> tuple[int, int, int]:
        return (self.luts, self.carry4, self.dsp48e)


@dataclass
class HwReport:
    """What the hardware report prints and writes (JSON keys are these fields)."""

    tool: str
    design_hash: str
    dsp48e: int  #: DSP slices: DSP48E (xc5v) or DSP48E1 (xc7)
    lut: int  #: LUT1-LUT6 and INV
    ff: int
    carry4: int
    srl: int
    muxf: int
    logic_depth: int  #: LUT levels on the longest register-to-register path
    path_carry4: int  #: CARRY4 cells on that path
    path_dsp48e: int  #: DSP slices on that path
    est_path_ns: float  #: rough delay of that path (DELAY_MODEL_NS)
    latency_cycles: int
    stages: int
    max_levels: int
    clock_hz: int
    #: clock / (start to done of every axis): the fastest control rate the datapath allows
    control_rate_hz: float
    period_cycles: int  #: cycles per control period (Ts · clock)
    netlist_dsp48e: int  #: the netlist's own estimate (netlist.dsp; shared: its units)
    product_register_ff: int  #: FFs a vendor flow packs into the DSP48E M/P registers
    units: int = 0  #: shared multiplier units used (0: the fully parallel datapath)
    units_requested: int = 0  #: the units asked for (--dsp N); the schedule may use fewer
    budget: dict[str, int] = field(default_factory=lambda: dict(LX30))
    adc_rate_hz: int = ADC_RATE_HZ
    family: str = "xc5v"
    inv: int = 0  #: INV cells among ``lut`` (a vendor tool absorbs them into LUTs)
    dsp_packed: int = 0  #: DSP slices with a register Yosys packed into them (A/B, M, P)
    critical_path: list[str] = field(default_factory=list)  #: nodes on the longest path
    const_mult: str = "dsp"  #: ``[hardware] const_mult``: products by a constant
    shift_adds: int = 0  #: products computed as shift-adds (no DSP slice)
    shift_add_adders: int = 0  #: the adders of those shift-adds
    path_model_levels: int = 0  #: levels the stage schedule counts for the path's last node
    roms: list[dict[str, Any]] = field(default_factory=list)  #: the tables' ROMs (rom_rows)
    axes: int = 1  #: master-slave axis pairs time-multiplexed through the datapath
    axis_interval: int = 0  #: II: cycles between two axes entering (several axes)
    axes_latency_cycles: int = 0  #: L + (n - 1)·II: start to done of all axes
    lutram: int = 0  #: LUT RAM cells (RAM32M, RAM64M, RAMnnX1D, ...): the per-axis memories
    bram: int = 0  #: block RAM cells (RAMB*)
    #: the per-axis constants (axis_const_rows): a multiplexer of the axes' values per read
    axis_consts: list[dict[str, Any]] = field(default_factory=list)

    AXES_KEYS = ("axes", "axis_interval", "axes_latency_cycles", "lutram", "bram",
                 "axis_consts")

    @property
    def fam(self) -> Family:
        return FAMILIES[self.family]

    @property
    def lut_without_inv(self) -> int:
        return self.lut - self.inv

    @property
    def interval(self) -> int:
        """II, the cycles between two axes entering; one axis: its latency L."""
        return self.axis_interval if self.axes > 1 else self.latency_cycles

    @property
    def cycles_per_start(self) -> int:
        """Start to done of every axis: L, or L + (n − 1)·II for several axes."""
        return self.axes_latency_cycles if self.axes > 1 else self.latency_cycles

    @property
    def axes_per_datapath(self) -> int:
        """The axes one datapath serves within one period, time-multiplexed (each with its
        own state): one after another (period // L), or on several axes one every II
        cycles, (period − L) // II + 1, at most the MAX_AXES a config can ask for (as the
        refusal of too many axes counts them)."""
        fit = axes_fit(self.period_cycles, self.latency_cycles, self.interval)
        return fit if self.axes == 1 else min(MAX_AXES, fit)

    @property
    def copies_in_budget(self) -> int:
        """Datapaths that fit the part side by side (the scarcest of DSP, LUT, FF)."""
        return min(self.budget[k] // max(1, getattr(self, k)) for k in ("dsp48e", "lut", "ff"))

    @property
    def copies_in_lx30(self) -> int:
        """Datapaths that fit the LX30 side by side (the scarcest of DSP48E, LUT, FF)."""
        return min(LX30[k] // max(1, getattr(self, k)) for k in ("dsp48e", "lut", "ff"))

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        f = self.fam
        d["note"] = (f"Yosys estimate (synth_xilinx -family {f.name} -noiopad), not an ISE or "
                     "Vivado result: no placement, routing or timing analysis")
        d["dsp_cell"] = f.dsp_cell
        d["part"] = f.part
        d["board"] = f.board
        d["lut_without_inv"] = self.lut_without_inv
        d["delay_model_ns"] = dict(DELAY_MODEL_NS)
        d["fits_budget"] = all(getattr(self, k) <= v for k, v in self.budget.items())
        d["copies_in_budget"] = self.copies_in_budget
        if f.name == "xc5v":
            d["fits_lx30"] = d["fits_budget"]
            d["copies_in_lx30"] = self.copies_in_lx30
        d["axes_per_datapath"] = self.axes_per_datapath
        if self.axes == 1:  # one axis: the report as it was
            for k in self.AXES_KEYS:
                d.pop(k)
        return d

    def format(self) -> str:
        """The text report (hw_report.txt)."""
        return format_hw_report(self)



def format_hw_report(rep: HwReport) -> str:
    """A report as text: the resources against the family's budget, DSP packing, constant
    products, ROMs, logic depth, latency, rates and the axes of one period."""
    b, f = rep.budget, rep.fam
    rate = rep.control_rate_hz
    arch = ("fully parallel datapath" if rep.units == 0 else
            f"resource-shared datapath, {rep.units} multiplier unit(s)")
    short = f.part
    lines = [
        f"hardware report of design {rep.design_hash} ({arch}): {rep.tool}, "
        f"synth_xilinx -family {f.name} (an estimate, not an ISE or Vivado result)",
        f"{'resource':22s} {'used':>8s} {short:>9s} {'share':>7s}",
    ]
    for key, label in (("dsp48e", f.dsp_cell), ("lut", "LUT (LUT1-6, incl. INV)"),
                       ("ff", "FF")):
        v = getattr(rep, key)
        lines.append(f"{label:22s} {v:8d} {b[key]:9d} {100 * v / b[key]:6.1f}%")
    lines += [
        f"{'  LUT without INV':22s} {rep.lut_without_inv:8d}",
        f"{'  INV':22s} {rep.inv:8d}   (a vendor tool absorbs them into the LUTs "
        "they drive)",
        f"{'CARRY4':22s} {rep.carry4:8d}",
        f"{'SRL':22s} {rep.srl:8d}",
        f"{'MUXF7/MUXF8':22s} {rep.muxf:8d}",
        f"{f.dsp_cell}: netlist estimate {rep.netlist_dsp48e}, Yosys {rep.dsp48e}; "
        + (f"Yosys packed a register into {rep.dsp_packed} of them; " if rep.dsp_packed
           else "Yosys packed no register into them; ")
        + f"the product registers are {rep.product_register_ff} FFs"
        + ("" if rep.dsp_packed else " (counted above; a vendor flow packs them into "
           f"the {f.dsp_cell})"),
        f"products by a constant: const_mult = {rep.const_mult}"
        + (f", {rep.shift_adds} shift-add(s) with {rep.shift_add_adders} adders in the "
           "LUTs and carry chains, no DSP slice" if rep.shift_adds else ""),
        *(f"ROM {r['table']}: {r['entries']} entries of {r['width']} bits; ROMs "
          + ", ".join(f"{cs[0]} {r['words_per_read']} x {r['rom_bits'][cs[0]]} bits"
                      + (f" (shared with {', '.join(cs[1:])})" if len(cs) > 1 else "")
                      for cs in r["roms"].values())
          + ": combinational LUT ROMs (distributed; no block RAM)" for r in rep.roms),
        f"logic depth: {rep.logic_depth} LUT levels (+{rep.path_carry4} CARRY4, "
        f"{rep.path_dsp48e} {f.dsp_cell}) on the longest register-to-register path; "
        f"rough delay {rep.est_path_ns:.1f} ns of a {1e9 / rep.clock_hz:.0f} ns clock "
        "period (a model, not a timing analysis: routed figures with --pnr)",
        f"  nodes: {' -> '.join(rep.critical_path) or '(none named)'}; the stage "
        f"schedule's model counts {rep.path_model_levels} levels there (max_levels "
        f"{rep.max_levels})",
        f"latency {rep.latency_cycles} cycles ({rep.stages} stages, at most "
        f"{rep.max_levels} logic levels chained per stage; a cell of more levels, such as a "
        "table read's 7, takes a stage alone): "
        f"{rep.latency_cycles * 1e9 / rep.clock_hz:.0f} ns at {rep.clock_hz / 1e6:g} MHz",
        f"control rate limit {rate / 1e3:.0f} kHz (clock / "
        f"{'latency' if rep.axes == 1 else 'all axes'}) against "
        f"{rep.clock_hz / rep.period_cycles / 1e3:g} kHz used ({rep.period_cycles} cycles "
        f"per period, {rep.period_cycles / rep.cycles_per_start:.0f}x headroom) and the "
        f"board's ADC rate {rep.adc_rate_hz / 1e3:g} kS/s",
        f"axes in one period: {rep.axes_per_datapath} per datapath (time-multiplexed, "
        f"state per axis), {rep.copies_in_budget} datapath(s) side by side in the {short}",
    ]
    if rep.axes > 1:
        lines[-1:] = [
            f"axes in one period: at most {rep.axes_per_datapath} through this datapath "
            f"(one every II), {rep.copies_in_budget} datapath(s) side by side in the {short}",
            f"{rep.axes} axis pairs through this one datapath: a new axis every "
            f"II = {rep.axis_interval} cycles, L + (n-1)*II = {rep.latency_cycles} + "
            f"{rep.axes - 1}*{rep.axis_interval} = {rep.axes_latency_cycles} cycles "
            f"({rep.axes_latency_cycles * 1e9 / rep.clock_hz:.0f} ns) of the "
            f"{rep.period_cycles}-cycle period",
            f"per-axis memories: {rep.lutram} LUT RAM cell(s), {rep.bram} block RAM(s) "
            "(state registers, output codes); the sticky flags and one run-since-reset "
            "bit per axis in FFs",
            *(f"per-axis constant {c['name']}: {len(c['raws'])} values of {c['width']} bits, "
              f"read in stage(s) {', '.join(map(str, c['stages']))} through a multiplexer "
              "of the axes (a LUT ROM indexed by the stage's axis)" for c in rep.axis_consts),
        ]
    return "\n".join(lines)


def axis_const_rows(plan: HdlPlan) -> list[dict[str, Any]]:
    """Each per-axis constant: its word, its raw integer on every axis and the stages that
    read it — at each a multiplexer of the axes' values (a small ROM indexed by the stage's
    axis: LUTs)."""
    reads = axis_const_reads(plan)
    return [{"name": k.name, "width": k.word.width, "raws": list(k.axis_raws),
             "stages": reads[k.name], "kind": "LUT ROM"} for k in plan.nl.per_axis]


def rom_rows(nl: Netlist) -> list[dict[str, Any]]:
    """Each look-up table's ROMs: its entries and their word width, and the ROMs the HDL
    builds for the cells that read it (the entry and the step to the next one, each N − 1
    words at the reading cell's exact width). The HDL spells a ROM as a combinational case
    function (Verilog) or a constant array (VHDL): LUTs, no block RAM (which would need a
    registered read, one more stage)."""
    rows = []
    for t in nl.tables:
        reads = [r for r in roms(nl) if r.table == t.name]
        rows.append({"table": t.name, "entries": t.n, "width": t.word.width,
                     "reads": [c for r in reads for c in r.readers], "words_per_read": t.n - 1,
                     "rom_bits": {c: r.word.width for r in reads for c in r.readers},
                     "roms": {r.name: list(r.readers) for r in reads}, "kind": "LUT ROM"})
    return rows


def _connections(cell: dict[str, Any]) -> tuple[list[Any], list[Any]]:
    ins: list[Any] = []
    outs: list[Any] = []
    for port, bits in cell["connections"].items():
        (outs if cell["port_directions"].get(port) == "output" else ins).extend(bits)
    return ins, outs


def _param(cell: dict[str, Any], name: str) -> int:
    v = cell.get("parameters", {}).get(name, 0)
    try:
        return int(str(v), 2) if isinstance(v, str) and set(v) <= {"0", "1"} else int(v)
    except (TypeError, ValueError):
        return 0


def dsp_registered(cell: dict[str, Any]) -> bool:
    """A DSP48 slice with a register packed into it (A/B, M or P)."""
    return cell["type"].startswith("DSP48") and any(_param(cell, p) for p in _DSP_REGS)


def _is_sequential(cell: dict[str, Any]) -> bool:
    return bool(_SEQUENTIAL.match(cell["type"])) or dsp_registered(cell)


def longest_path(module: dict[str, Any]) -> PathDepth:
    """The path with the most LUT levels between sequential cells/ports (module doc)."""
    driver: dict[int, str] = {}
    cells = module["cells"]
    for name, c in cells.items():
        if _is_sequential(c):
            continue
        _, outs = _connections(c)
        for b in outs:
            if isinstance(b, int):
                driver[b] = name
    memo: dict[str, PathDepth] = {}
    pred: dict[str, str | None] = {}

    def weight(t: str) -> PathDepth:
        if t.startswith("LUT") or t == "INV":
            return PathDepth(1, 0, 0)
        if t == "CARRY4":
            return PathDepth(0, 1, 0)
        if t.startswith("DSP48"):
            return PathDepth(0, 0, 1)
        return PathDepth()

    def depth_of_cell(root: str) -> PathDepth:
        stack = [root]
        while stack:
            name = stack[-1]
            if name in memo:
                stack.pop()
                continue
            ins, _ = _connections(cells[name])
            pending = [driver[b] for b in ins if isinstance(b, int) and b in driver
                       and driver[b] not in memo]
            if pending:
                stack.extend(pending)
                continue
            best, via = PathDepth(), None
            for b in ins:
                if isinstance(b, int) and b in driver:
                    d = memo[driver[b]]
                    if d.key() > best.key():
                        best, via = d, driver[b]
            w = weight(cells[name]["type"])
            memo[name] = PathDepth(best.luts + w.luts, best.carry4 + w.carry4,
                                   best.dsp48e + w.dsp48e)
            pred[name] = via
            stack.pop()
        return memo[root]

    best, end = PathDepth(), None
    ends: list[int] = []
    for c in cells.values():
        if _is_sequential(c) and not c["type"].startswith("BUFG"):
            ins, _ = _connections(c)
            ends += [b for b in ins if isinstance(b, int)]
    for p in module["ports"].values():
        if p["direction"] == "output":
            ends += [b for b in p["bits"] if isinstance(b, int)]
    for b in ends:
        if b in driver:
            d = depth_of_cell(driver[b])
            if d.key() > best.key():
                best, end = d, driver[b]
    chain: list[str] = []
    while end is not None:
        chain.append(end)
        end = pred.get(end)
    best.cells = chain[::-1]
    return best


def path_nodes(module: dict[str, Any], cells: list[str], nm: NodeMap) -> list[str]:
    """The nodes a path of mapped cells computes: each cell's source positions and the
    generated signal names on its output nets."""
    bit_names: dict[int, list[str]] = {}
    for name, net in module["netnames"].items():
        if name.startswith("$"):
            continue
        for b in net["bits"]:
            if isinstance(b, int):
                bit_names.setdefault(b, []).append(name)
    out: list[str] = []
    for cname in cells:
        c = module["cells"][cname]
        out += nm.nodes_at(c.get("attributes", {}).get("src", ""))
        _, outs = _connections(c)
        for b in outs:
            for n in bit_names.get(b, []) if isinstance(b, int) else []:
                node = nm.node_of_signal(n)
                if node is not None:
                    out.append(node)
    return ordered_unique(out)


def synthesize(verilog: str, top: str, yosys: Yosys, timeout: float = 3600,
               family: str = "xc5v") -> dict[str, Any]:
    """Yosys on one Verilog text; returns the mapped module (JSON netlist)."""
    out = run_yosys(yosys, verilog, SYNTH_SCRIPT.format(family=family).replace(
        "-top fxpb_top", f"-top {top}"), ["net.json"], timeout=timeout)
    return dict(json.loads(out["net.json"])["modules"][top])


def count_cells(module: dict[str, Any]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for c in module["cells"].values():
        counts[c["type"]] = counts.get(c["type"], 0) + 1
    return counts


def synthesis_figures(text: str, y: Yosys, cache: bool = True, family: str = "xc5v",
                      nm: NodeMap | None = None) -> dict[str, Any]:
    """Cell counts, the longest path (with its nodes) and the DSP slices with a packed
    register of one Verilog text. Yosys is deterministic, so the figures are kept on disk keyed
    by the text, the Yosys version and the script."""
    script = SYNTH_SCRIPT.format(family=family)

    def compute() -> dict[str, Any]:
        mod = synthesize(text, "fxpb_top", y, family=family)
        path = longest_path(mod)
        nodes = path_nodes(mod, path.cells, nm) if nm is not None else []
        packed = sum(1 for c in mod["cells"].values() if dsp_registered(c))
        d = asdict(path)
        d.pop("cells")
        return {"cells": count_cells(mod), "path": d, "nodes": nodes, "dsp_packed": packed}

    return cached("yosys", [text, y.version, script, "figures-2"], compute, use=cache)


def hw_report(nl: Netlist, opts: TargetOptions, yosys: Yosys | None = None,
              log: Callable[[str], None] = lambda s: None, cache: bool = True,
              family: str = "xc5v") -> HwReport:
    """Synthesize the netlist's Verilog with Yosys and read the figures off the result."""
    if family not in FAMILIES:
        raise UserError(f"--family {family}: unknown; choose {', '.join(FAMILIES)}")
    y = yosys or require_yosys(order=XILINX_ORDER)
    target = VerilogTarget(nl, opts)
    text = next(f.text for f in target.files() if f.path == TOP_FILE)
    log(f"  yosys synth_xilinx -family {family} on {TOP_FILE} ({y.version}) ...")
    plan: HdlPlan = target.plan
    fig = synthesis_figures(text, y, cache, family, NodeMap(nl, text))
    n: dict[str, int] = fig["cells"]
    path = PathDepth(**fig["path"])
    dm = DELAY_MODEL_NS
    est = (dm["ff"] + dm["lut"] * path.luts + dm["carry4"] * path.carry4
           + dm["dsp48e"] * path.dsp48e)
    if plan.shared:
        prod_ff = sum(u.p_width for u in plan.units)
        est_dsp = plan.sched.dsp48e or 0
    else:  # a shift-add's product register stays in the fabric
        prod_ff = sum(c.exact.width for c in products(nl) if c.name not in plan.shift_adds)
        est_dsp = dsp48e_total(nl, opts.const_mult)
    nodes = list(fig["nodes"])
    cell_nodes = [x for x in nodes if x in plan.sched.slots]
    model = plan.sched.slots[cell_nodes[-1]].level if cell_nodes else 0
    lat = plan.latency
    return HwReport(
        tool=y.version, design_hash=nl.design_hash,
        dsp48e=sum(v for k, v in n.items() if k.startswith("DSP48")),
        lut=sum(v for k, v in n.items() if k.startswith("LUT") or k == "INV"),
        ff=sum(v for k, v in n.items() if k.startswith("FD")),
        carry4=n.get("CARRY4", 0),
        srl=sum(v for k, v in n.items() if k.startswith("SRL")),
        muxf=n.get("MUXF7", 0) + n.get("MUXF8", 0),
        logic_depth=path.luts, path_carry4=path.carry4, path_dsp48e=path.dsp48e,
        est_path_ns=round(est, 2), latency_cycles=lat, stages=plan.S,
        max_levels=plan.sched.max_levels, clock_hz=opts.clock_hz,
        control_rate_hz=opts.clock_hz / plan.axes_latency,  # L for one axis
        period_cycles=opts.period_cycles,
        netlist_dsp48e=est_dsp, product_register_ff=prod_ff,
        units=len(plan.units) if plan.shared else 0, units_requested=opts.dsp,
        budget=dict(FAMILIES[family].budget), family=family, inv=n.get("INV", 0),
        dsp_packed=int(fig["dsp_packed"]), critical_path=nodes, path_model_levels=model,
        const_mult=opts.const_mult, shift_adds=len(plan.shift_adds),
        shift_add_adders=sum(s.adders for s in plan.shift_adds.values()),
        roms=rom_rows(nl), axis_consts=axis_const_rows(plan),
        axes=plan.axes, axis_interval=plan.ii if plan.axes > 1 else 0,
        axes_latency_cycles=plan.axes_latency,
        lutram=sum(v for k, v in n.items() if k.startswith("RAM") and not k.startswith("RAMB")),
        bram=sum(v for k, v in n.items() if k.startswith("RAMB")))


#: the unit counts of the trade-off (and the parallel datapath)
TRADE_OFF_UNITS = (1, 2, 4, 8)


def trade_off(nl: Netlist, opts: TargetOptions, yosys: Yosys | None = None,
              units: tuple[int, ...] = TRADE_OFF_UNITS,
              log: Callable[[str], None] = lambda s: None,
              family: str = "xc5v") -> list[HwReport]:
    """The hardware report of the shared datapath for each unit count, then the parallel
    one: DSP48E and LUT against latency."""
    y = yosys or require_yosys(order=XILINX_ORDER)
    return [hw_report(nl, dataclasses.replace(opts, dsp=n), y, log, family=family)
            for n in (*units, 0)]


#: the axis counts of ``hw-report --axes-trade-off``
AXES_TRADE_OFF = (1, 2, 3, 6, 12)


def axes_trade_off(nl: Netlist, opts: TargetOptions, yosys: Yosys | None = None,
                   axes: tuple[int, ...] = AXES_TRADE_OFF, units: tuple[int, ...] = (0, 1),
                   log: Callable[[str], None] = lambda s: None, family: str = "xc5v"
                   ) -> list[HwReport | str]:
    """The hardware report of the datapath serving each axis count, parallel (0) and with
    each shared unit count; a combination whose axes exceed the period is its refusal's
    line instead."""
    y = yosys or require_yosys(order=XILINX_ORDER)
    out: list[HwReport | str] = []
    for d in units:
        for n in axes:
            try:
                out.append(hw_report(nl, dataclasses.replace(opts, dsp=d, axes=n), y, log,
                                     family=family))
            except (UserError, ToolFailure) as e:  # that combination's line
                out.append(f"{n} axes, " + ("parallel" if d == 0 else f"--dsp {d}") + f": {e}")
    return out


def format_axes_trade_off(reps: list[HwReport | str]) -> str:
    ok = [r for r in reps if isinstance(r, HwReport)]
    r0 = ok[0]
    lines = [f"{'datapath':>14s} {'axes':>4s} {'II':>4s} {'latency':>8s} {r0.fam.dsp_cell:>7s} "
             f"{'LUT':>6s} {'FF':>6s} {'LUTRAM':>6s} {'BRAM':>4s}"]
    for r in reps:
        if isinstance(r, str):
            lines.append(f"  refused: {r}")
            continue
        name = "parallel" if r.units == 0 else f"{r.units} unit" + ("s" if r.units > 1 else "")
        ii = r.interval
        lines.append(f"{name:>14s} {r.axes:4d} {ii:4d} {r.axes_latency_cycles:8d} "
                     f"{r.dsp48e:7d} {r.lut:6d} {r.ff:6d} {r.lutram:6d} {r.bram:4d}")
    lines.append(f"(Yosys estimates, {r0.tool.split(' (')[0]}, -family {r0.family}; latency "
                 f"L + (n-1)*II in cycles of {r0.clock_hz / 1e6:g} MHz, of a "
                 f"{r0.period_cycles}-cycle period; II: cycles between two axes entering; LUT "
                 "includes INV; LUTRAM/BRAM: the per-axis memories' cells)")
    return "\n".join(lines)


def _row_name(r: HwReport) -> str:
    return "parallel" if r.units == 0 else f"N={r.units_requested} ({r.units} used)"


def format_trade_off(reps: list[HwReport]) -> str:
    """The datapaths side by side; several axes: L per axis, II and all axes' cycles too."""
    r0 = reps[0]
    short = r0.fam.part
    n = r0.axes
    axes_head = f" {'II':>4s} {'all axes':>8s}" if n > 1 else ""
    lines = [f"{'datapath':>14s} {r0.fam.dsp_cell:>7s} {'LUT':>6s} {'INV':>5s} {'FF':>6s} "
             f"{'latency':>8s}{axes_head} {'rate limit':>11s} {'axes/period':>12s} "
             f"{'copies':>7s}"]
    for r in reps:
        axes = f" {r.axis_interval:4d} {r.axes_latency_cycles:8d}" if n > 1 else ""
        lines.append(f"{_row_name(r):>14s} {r.dsp48e:7d} {r.lut:6d} {r.inv:5d} {r.ff:6d} "
                     f"{r.latency_cycles:8d}{axes} {r.control_rate_hz / 1e3:8.0f} kHz "
                     f"{r.axes_per_datapath:12d} {r.copies_in_budget:7d}")
    what = ("latency: one axis's L; II: cycles between two axes; all axes: L + (n-1)*II "
            f"for the {n} axes; rate limit: clock / all axes; axes/period: the axes one "
            "datapath serves in one period, one every II" if n > 1 else
            "axes/period: control periods one datapath computes in one period")
    lines.append(f"(Yosys estimates, {r0.tool.split(' (')[0]}, -family {r0.family}; LUT "
                 f"includes INV; cycles of {r0.clock_hz / 1e6:g} MHz; period "
                 f"{r0.period_cycles} cycles, the board's ADC allows "
                 f"{r0.clock_hz // r0.adc_rate_hz} cycles; {what}; copies: datapaths that "
                 f"fit the {short})")
    return "\n".join(lines)


def plot_trade_off(reps: list[HwReport], path: Path) -> None:
    """Three panels over the datapaths: DSP slices with the part's budget drawn, LUT and FF
    with theirs, and the latency in cycles; every bar labelled with its value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plot import save_png

    r0 = reps[0]
    f = r0.fam
    short = f.part
    names = [("parallel" if r.units == 0 else
              f"N={r.units_requested}" + ("" if r.units == r.units_requested else
                                          f"\n({r.units} used)")) for r in reps]
    x = list(range(len(reps)))
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(11.0, 3.9), dpi=110,
                                     gridspec_kw={"width_ratios": [1, 1.5, 1]})

    def labels(ax: Any, xs: list[float], ys: list[int], fmt: str = "{:d}") -> None:
        for xi, yi in zip(xs, ys, strict=True):
            ax.annotate(fmt.format(yi), (xi, yi), textcoords="offset points", xytext=(0, 2),
                        ha="center", va="bottom", fontsize=7.5)

    def budget_label(ax: Any, y: float, text: str) -> None:
        ax.annotate(text, (0, y), xycoords=("axes fraction", "data"), xytext=(4, 3),
                    textcoords="offset points", va="bottom", fontsize=8)

    dsp = [r.dsp48e for r in reps]
    a1.bar(x, dsp, color="C0", width=0.6)
    labels(a1, [float(v) for v in x], dsp)
    a1.axhline(r0.budget["dsp48e"], color="k", lw=1, ls="--")
    budget_label(a1, r0.budget["dsp48e"], f"{short}: {r0.budget['dsp48e']}")
    a1.set_ylim(0, r0.budget["dsp48e"] * 1.25)
    a1.set_title(f"{f.dsp_cell} slices", fontsize=9)

    w = 0.38
    lut = [r.lut for r in reps]
    ff = [r.ff for r in reps]
    xl = [v - w / 2 for v in x]
    xf = [v + w / 2 for v in x]
    a2.bar(xl, lut, width=w, color="C1", label="LUT (incl. INV)")
    a2.bar(xf, ff, width=w, color="C2", label="FF")
    labels(a2, xl, lut)
    labels(a2, xf, ff)
    top = max(r0.budget["lut"], r0.budget["ff"])
    a2.axhline(r0.budget["lut"], color="k", lw=1, ls="--")
    budget_label(a2, r0.budget["lut"], f"{short}: {r0.budget['lut']:,} LUT"
                 + (f", {r0.budget['ff']:,} FF" if r0.budget["ff"] == r0.budget["lut"] else ""))
    a2.set_ylim(0, top * 1.2)
    a2.legend(fontsize=7.5, loc="center right")
    a2.set_title("LUT and FF", fontsize=9)

    lat = [r.cycles_per_start for r in reps]
    a3.bar(x, lat, color="C3", width=0.6)
    labels(a3, [float(v) for v in x], lat)
    a3.set_ylim(0, max(lat) * 1.25)
    what = "latency" if r0.axes == 1 else f"all {r0.axes} axes, L + (n-1)·II"
    a3.set_title(f"{what} [cycles of {r0.clock_hz / 1e6:g} MHz]\n(period: "
                 f"{r0.period_cycles}; ADC-limited: {r0.clock_hz // r0.adc_rate_hz})",
                 fontsize=9)
    for ax in (a1, a2, a3):
        ax.set_xticks(x, names, fontsize=7.5)
        ax.tick_params(axis="y", labelsize=7.5)
        ax.grid(True, axis="y", lw=0.4, alpha=0.6)
        ax.set_axisbelow(True)
    fig.suptitle(f"design {r0.design_hash}: N shared multipliers vs the parallel datapath "
                 f"({r0.tool.split(' (')[0]}, synth_xilinx -family {r0.family})", fontsize=9)
    save_png(fig, path)
